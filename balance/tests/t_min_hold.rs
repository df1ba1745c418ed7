//! The lateral ZMP hold (`Params::t_min_hold`, `lateral::hold`): when
//! the CoM would reach the exchange point s before the step may end, the
//! pivot that makes it arrive then instead, checked against the pendulum (2).

use capstep_balance::lateral::{self, LateralPlan, Mirrored};
use capstep_balance::{Balance, BalanceInput, Params};
use capstep_model::lip;

fn params() -> Params {
    Params {
        c: 4.4,
        alpha: 0.065,
        t_min: 0.25,
        t_max: 0.35,
        ..Params::default()
    }
}

/// Just past the apex, drifting slowly towards s: the law reaches s early.
fn early() -> Mirrored {
    Mirrored {
        y: 0.066,
        yd: 0.02,
        s: 0.08,
        sd: 0.2,
    }
}

fn law(p: &Params, m: &Mirrored) -> LateralPlan {
    lateral::capstep(p, m, p.t_max)
}

#[test]
fn the_held_pivot_brings_the_com_to_s_at_the_hold_time() {
    let (p, m) = (params(), early());
    let free = law(&p, &m);
    let t_hold = 0.15;
    assert!(free.t.is_some_and(|t| t < t_hold), "precondition: {free:?}");
    let held = lateral::hold(&p, &m, free, t_hold);
    assert!(held.z > free.z && held.z < p.zmp_y[1], "{held:?}");
    let t = held.t.expect("reaches s");
    assert!((t - t_hold).abs() < 1e-9, "{t}");
    let (y, yd) = lip::propagate(p.c, m.y - held.z, m.yd, t_hold);
    assert!((y + held.z - m.s).abs() < 1e-12);
    assert!(yd > 0.0, "moving away from the support foot");
}

#[test]
fn beyond_the_inner_edge_the_hold_stops_there_and_arrives_early() {
    let (p, m) = (params(), early());
    let free = law(&p, &m);
    let held = lateral::hold(&p, &m, free, 0.3);
    assert_eq!(held.z, p.zmp_y[1]);
    let t = held.t.expect("reaches s");
    assert!(t > free.t.unwrap() && t < 0.3, "{t}");
}

#[test]
fn a_plan_that_is_not_early_is_kept() {
    let (p, m) = (params(), early());
    let free = law(&p, &m);
    let t = free.t.unwrap();
    assert_eq!(lateral::hold(&p, &m, free, t - 0.01), free);
    assert_eq!(lateral::hold(&p, &m, free, 0.0), free);
}

#[test]
fn a_plan_early_by_less_than_the_margin_is_kept() {
    let (p, m) = (params(), early());
    let free = law(&p, &m);
    let t = free.t.unwrap();
    let early_by = 0.04;
    let with = |margin| Params {
        t_min_hold_margin: margin,
        ..params()
    };
    // Early by 0.04 s: a margin of 0.05 keeps the plan, 0.03 holds it.
    assert_eq!(lateral::hold(&with(0.05), &m, free, t + early_by), free);
    let held = lateral::hold(&with(0.03), &m, free, t + early_by);
    assert!(held.z > free.z, "{held:?}");
    assert!((held.t.unwrap() - (t + early_by)).abs() < 1e-9, "{held:?}");
    // The margin gates the hold; it does not move the hold time.
    assert_eq!(held, lateral::hold(&p, &m, free, t + early_by));
}

#[test]
fn the_balance_cycle_holds_until_t_min_less_the_lead() {
    let m = early();
    // Right-foot support (λ = +1): the mirrored frame is S.
    let input = BalanceInput {
        c: [0.0, 0.0, m.y, m.yd],
        lambda: 1,
        v: [0.0; 3],
        elapsed: Some(0.05),
    };
    let off = Balance::new(params()).unwrap().step(input);
    let lead = 0.05;
    let on = Balance::new(Params {
        t_min_hold: true,
        t_min_hold_lead: lead,
        ..params()
    })
    .unwrap()
    .step(input);
    let t_hold = 0.25 - 0.05 - lead;
    assert!(off.t.is_some_and(|t| t < t_hold), "precondition: {off:?}");
    assert!((on.t.unwrap() - t_hold).abs() < 1e-9, "{on:?}");
    assert!(on.z[1] > off.z[1]);
    // The step time used and the sagittal plan are the t_min ones either way.
    assert_eq!(on.t_used, off.t_used);
}

#[test]
fn the_lead_and_the_margin_must_be_finite_and_not_negative() {
    for bad in [-0.01, f64::NAN] {
        let p = Params {
            t_min_hold: true,
            t_min_hold_lead: bad,
            ..params()
        };
        assert_eq!(p.validate().unwrap_err().key, "t_min_hold_lead");
        let p = Params {
            t_min_hold: true,
            t_min_hold_margin: bad,
            ..params()
        };
        assert_eq!(p.validate().unwrap_err().key, "t_min_hold_margin");
    }
    Params {
        t_min_hold: true,
        ..params()
    }
    .validate()
    .unwrap();
}

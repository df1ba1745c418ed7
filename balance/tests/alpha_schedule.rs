//! α scheduled with V_y (`Params::alpha_sideways`): on the spot the plan is
//! the plan for `alpha`, from |V_y| = `vy_sideways` on it is the plan for
//! `alpha_sideways`, and between them α is linear in |V_y|.

use capstep_balance::pendulum_world::nominal_start;
use capstep_balance::{Balance, BalanceInput, Law, Params};

fn scheduled() -> Params {
    Params {
        alpha: 0.065,
        alpha_sideways: Some(0.05),
        vy_sideways: 0.05,
        ..Params::default()
    }
}

/// The same parameters with a fixed α.
fn fixed(alpha: f64) -> Params {
    Params {
        alpha,
        alpha_sideways: None,
        ..scheduled()
    }
}

fn input(p: &Params, v: [f64; 3], lambda: i8) -> BalanceInput {
    let mut c = nominal_start(p, lambda, v);
    c[3] *= 0.8; // off the limit cycle: z and T depend on α
    BalanceInput {
        c,
        lambda,
        v,
        elapsed: Some(0.05),
    }
}

#[test]
fn alpha_is_linear_in_vy_between_its_two_values() {
    let p = scheduled();
    assert_eq!(p.alpha_at(0.0), 0.065);
    assert!((p.alpha_at(0.025) - 0.0575).abs() < 1e-15);
    assert!((p.alpha_at(-0.025) - 0.0575).abs() < 1e-15);
    assert_eq!(p.alpha_at(0.05), 0.05);
    assert_eq!(p.alpha_at(0.15), 0.05);
    // unset, or the paper's law: α throughout
    assert_eq!(fixed(0.065).alpha_at(0.1), 0.065);
    let paper = Params {
        law: Law::Paper,
        ..scheduled()
    };
    assert_eq!(paper.alpha_at(0.1), 0.065);
}

#[test]
fn the_plan_is_the_plan_of_the_scheduled_alpha() {
    let p = scheduled();
    for (vy, alpha) in [(0.0, 0.065), (0.025, 0.0575), (0.1, 0.05)] {
        let v = [0.1, vy, 0.0];
        for lambda in [-1, 1] {
            let x = input(&fixed(alpha), v, lambda);
            let got = Balance::new(p).unwrap().step(x);
            let want = Balance::new(fixed(alpha)).unwrap().step(x);
            assert!(got.valid);
            assert_eq!(got, want, "V_y {vy}, λ {lambda}");
        }
    }
    // and it differs from the unscheduled one sideways (the test can fail)
    let x = input(&fixed(0.05), [0.1, 0.1, 0.0], 1);
    let a = Balance::new(p).unwrap().step(x);
    let b = Balance::new(fixed(0.065)).unwrap().step(x);
    assert_ne!(a.s, b.s);
}

#[test]
fn alpha_sideways_must_be_positive_and_below_delta() {
    for (a, key) in [(0.0, "alpha_sideways"), (0.08, "alpha_sideways")] {
        let p = Params {
            alpha_sideways: Some(a),
            ..scheduled()
        };
        assert_eq!(p.validate().unwrap_err().key, key, "{a}");
    }
    let p = Params {
        vy_sideways: 0.0,
        ..scheduled()
    };
    assert_eq!(p.validate().unwrap_err().key, "vy_sideways");
    scheduled().validate().unwrap();
}

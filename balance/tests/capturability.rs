//! The capturability bound against the pendulum world: no law absorbs a
//! lateral push the bound calls uncapturable, and capstep's comes near it.

use capstep_balance::capturability::{lateral_limit, Side, MAX_STEPS};
use capstep_balance::nominal::nominal;
use capstep_balance::push::{largest_absorbed, pushed_world, Trial};
use capstep_balance::Params;
use std::f64::consts::FRAC_PI_2;

#[test]
fn neither_law_absorbs_a_lateral_push_beyond_the_bound_and_capsteps_comes_near_it() {
    use capstep_balance::Law;
    let p = Params::default();
    let t_step = nominal(&p, 1.0, [0.0; 3]).t_step;
    assert!((0.25..0.35).contains(&t_step));
    for phase in [0.1, 0.3, 0.5, 0.7, 0.9] {
        for (side, dir) in [(Side::Inward, -FRAC_PI_2), (Side::Outward, FRAC_PI_2)] {
            let trial = Trial {
                v: [0.0; 3],
                lambda: 1,
                phase,
                dir,
                dv: 0.0,
            };
            // The world pushes at its first tick at or after phase × T; the
            // bound is taken at that time since the exchange.
            let t = pushed_world(&p, &trial).unwrap().0.elapsed;
            assert!((t - phase * t_step).abs() < 0.011, "pushed at {t}");
            let bound = lateral_limit(&p, t, side, MAX_STEPS, 1.5, 1e-4);
            for law in [Law::Capstep, Law::Paper] {
                let absorbed = largest_absorbed(&Params { law, ..p }, trial, 1.5, 0.005);
                assert!(
                    absorbed <= bound + 0.01,
                    "{law:?}, {side:?} at {phase}: absorbed {absorbed} beyond the bound {bound}"
                );
                // capstep's law comes within 10 % of what any law could
                // capture (72–86 % before it placed a falling CoM's foot closest).
                assert!(
                    law == Law::Paper || absorbed >= 0.9 * bound,
                    "{side:?} at {phase}: absorbed {absorbed} of the bound {bound}"
                );
            }
        }
    }
}

#[test]
fn a_com_falling_over_the_support_foot_gets_the_closest_foot() {
    use capstep_balance::controller::{cycle, BalanceInput};
    use capstep_balance::Law;
    use capstep_model::lip;
    // Right-foot support; the CoM 0.06 m towards the swing foot, moving over
    // the support foot at 0.6 m/s: its capture point (−0.083 m) lies beyond
    // the outer edge (−0.035 m), so no pivot turns it back.
    let input = BalanceInput {
        c: [0.0, 0.0, 0.06, -0.6],
        lambda: 1,
        v: [0.0; 3],
        elapsed: Some(0.05),
    };
    let p = Params::default();
    assert!(lip::capture_point(p.c, 0.06, -0.6) < p.zmp_y[0]);
    let separation = |p: &Params| {
        let out = cycle(p, &input).unwrap();
        assert_eq!(out.t, None, "no exchange (17)");
        let (y_t, _) = lip::propagate(p.c, 0.06 - out.z[1], -0.6, out.t_used);
        (out, y_t + out.z[1] + out.f[1])
    };
    let (out, s) = separation(&p);
    assert_eq!(out.z[1], p.zmp_y[0], "the pivot on the outer edge");
    assert!((s - p.step_y[0]).abs() < 1e-12, "{s}");
    // The step keeps its nominal time.
    let t_nominal = nominal(&p, 1.0, [0.0; 3]).t_step;
    assert!(
        (out.t_used - (t_nominal - 0.05)).abs() < 1e-12,
        "T {}",
        out.t_used
    );
    // The paper's law places the foot by (21), for the nominal orbit.
    let paper = Params {
        law: Law::Paper,
        ..p
    };
    let (out, s) = separation(&paper);
    let y_t = s - out.f[1];
    let (_, yd_t) = lip::propagate(p.c, 0.06 - out.z[1], -0.6, out.t_used);
    let eq21 = (yd_t * yd_t / (p.c * p.c) + p.alpha * p.alpha).sqrt();
    assert!((out.f[1] - eq21.min(p.step_y[1] - y_t)).abs() < 1e-12);
    assert!(s > p.step_y[0] + 0.01, "{s}");
}

//! Velocity tracking: started walking on the spot and then commanded V, the
//! mean CoM velocity over the steady-state steps equals V.

use capstep_balance::pendulum_world::{nominal_start, PendulumWorld, Tick};
use capstep_balance::{Balance, Law, Params};

fn mean_velocity(p: &Params, v: [f64; 3]) -> [f64; 2] {
    let b = Balance::new(*p).unwrap();
    let mut w = PendulumWorld::new(b, 0.01, 1, nominal_start(p, 1, [0.0; 3]));
    assert_eq!(w.run_steps([0.0; 3], 4), Tick::Walking);
    assert_eq!(w.run_steps(v, 60), Tick::Walking);
    // the last 20 steps (an even number: one gait period is two steps)
    w.mean_velocity(20).unwrap()
}

#[test]
fn capstep_reaches_the_commanded_velocity() {
    let p = Params::default();
    for v in [
        [0.2, 0.0, 0.0],
        [0.3, 0.0, 0.0],
        [-0.1, 0.0, 0.0],
        [0.0, 0.05, 0.0],
        [0.0, -0.08, 0.0],
        [0.15, 0.04, 0.0],
    ] {
        let m = mean_velocity(&p, v);
        assert!((m[0] - v[0]).abs() < 0.005, "V {v:?}: mean {m:?}");
        assert!((m[1] - v[1]).abs() < 0.005, "V {v:?}: mean {m:?}");
    }
}

#[test]
fn paper_law_tracks_sagittal_velocity_but_not_lateral() {
    let p = Params {
        law: Law::Paper,
        ..Params::default()
    };
    let m = mean_velocity(&p, [0.25, 0.0, 0.0]);
    assert!((m[0] - 0.25).abs() < 0.005 && m[1].abs() < 0.005, "{m:?}");
    // (14) maps V_y^max = 0.15 m/s to ξ = ω = 0.11 m: the gait moves
    // (ω − δ)/(τ_δ + τ_ω) ≈ 0.051 m/s sideways.
    let m = mean_velocity(&p, [0.0, 0.15, 0.0]);
    let tau = |y: f64| (y / p.alpha).acosh() / p.c;
    let expected = (p.omega - p.delta) / (tau(p.delta) + tau(p.omega));
    assert!((m[1] - expected).abs() < 0.005, "{m:?} vs {expected}");
}

//! Odometry trim (`Params::trim_gain`): a plant that places its footsteps
//! short walks slower than V; the trim, measured from the CoM's jump at the
//! support exchanges, restores V.

use capstep_balance::pendulum_world::{nominal_start, PendulumWorld, Tick};
use capstep_balance::{Balance, Params};

/// Mean (V_x, V_y) of the last 20 of 80 steps walked at `v` by a plant whose
/// footsteps land `error` (forward, outward) off the plan.
fn walked(p: &Params, v: [f64; 3], error: [f64; 2]) -> [f64; 2] {
    let mut w = PendulumWorld::new(
        Balance::new(*p).unwrap(),
        0.01,
        1,
        nominal_start(p, 1, [0.0; 3]),
    );
    w.footstep_error = error;
    assert_eq!(w.run_steps([0.0; 3], 4), Tick::Walking);
    assert_eq!(w.run_steps(v, 80), Tick::Walking, "V {v:?}");
    w.mean_velocity(20).unwrap()
}

#[test]
fn footsteps_placed_short_are_trimmed_back_to_v() {
    let off = Params::default();
    let on = Params {
        trim_gain: 0.5,
        ..Params::default()
    };
    for (v, error) in [
        ([0.2, 0.0, 0.0], [-0.01, 0.0]),
        ([-0.15, 0.0, 0.0], [0.008, 0.0]),
        ([0.1, 0.05, 0.0], [-0.01, -0.005]),
    ] {
        let slow = walked(&off, v, error);
        let trimmed = walked(&on, v, error);
        // Without the trim the error shows: about error / step time.
        assert!((slow[0] - v[0]).abs() > 0.01, "V {v:?}: untrimmed {slow:?}");
        for i in 0..2 {
            assert!(
                (trimmed[i] - v[i]).abs() < 0.004,
                "V {v:?}: trimmed {trimmed:?}, untrimmed {slow:?}"
            );
        }
    }
}

#[test]
fn the_ideal_plant_is_not_changed_and_the_spot_is_not_trimmed() {
    let on = Params {
        trim_gain: 0.5,
        ..Params::default()
    };
    let v = [0.2, 0.0, 0.0];
    let ideal = walked(&on, v, [0.0; 2]);
    assert!((ideal[0] - v[0]).abs() < 0.005, "{ideal:?}");
    // On the spot a placement error is left alone.
    let spot = walked(&on, [0.0; 3], [-0.01, 0.0]);
    let spot_off = walked(&Params::default(), [0.0; 3], [-0.01, 0.0]);
    assert_eq!(spot, spot_off);
}

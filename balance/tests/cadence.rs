//! Cadence (`Params::cadence_steps`): the nominal stride follows the
//! duration of the steps actually taken, and changes nothing when the steps
//! take their nominal time.

use capstep_balance::nominal::nominal;
use capstep_balance::pendulum_world::{nominal_start, PendulumWorld, Tick};
use capstep_balance::{Balance, BalanceInput, Params};

/// Steps of `duration` s at 100 Hz, the CoM state held at the nominal
/// exchange; returns the last plan's nominal s.
fn steps_of(p: &Params, v: [f64; 3], duration: f64, n: usize) -> [f64; 4] {
    let mut b = Balance::new(*p).unwrap();
    let cycles = (duration / 0.01).round() as usize;
    let mut s = [0.0; 4];
    for k in 0..n * cycles {
        let lambda = if (k / cycles).is_multiple_of(2) {
            1
        } else {
            -1
        };
        let out = b.step(BalanceInput {
            c: nominal_start(p, lambda, v),
            lambda,
            v,
            elapsed: Some((k % cycles) as f64 * 0.01),
        });
        s = out.s;
    }
    s
}

#[test]
fn early_steps_shorten_the_stride_by_the_cadence_ratio() {
    let p = Params {
        cadence_steps: 2,
        ..Params::default()
    };
    let v = [0.2, 0.0, 0.0];
    let t_step = nominal(&p, 1.0, v).t_step;
    let duration = 0.25;
    let s = steps_of(&p, v, duration, 6);
    // The recorded duration is the elapsed time plus the T planned in the
    // last cycle of each step; the mean over two steps sets the ratio.
    let r = s[0] / nominal(&p, s[2].signum(), v).s[0];
    let expected = duration / t_step;
    assert!(
        (r - expected).abs() < 0.01,
        "stride ratio {r}, cadence ratio {expected}"
    );
    // off: the nominal stride
    let off = steps_of(&Params::default(), v, duration, 6);
    assert_eq!(off[0], nominal(&p, off[2].signum(), v).s[0]);
}

#[test]
fn nominal_steps_keep_the_commanded_velocity() {
    // In the ideal pendulum the steps take their nominal time (to one
    // cycle): the mean velocity stays V.
    let p = Params {
        cadence_steps: 2,
        ..Params::default()
    };
    for v in [[0.2, 0.0, 0.0], [0.0, 0.05, 0.0], [0.15, 0.04, 0.0]] {
        let mut w = PendulumWorld::new(
            Balance::new(p).unwrap(),
            0.01,
            1,
            nominal_start(&p, 1, [0.0; 3]),
        );
        assert_eq!(w.run_steps([0.0; 3], 4), Tick::Walking);
        assert_eq!(w.run_steps(v, 60), Tick::Walking);
        let m = w.mean_velocity(20).unwrap();
        for i in 0..2 {
            assert!((m[i] - v[i]).abs() < 0.005, "V {v:?}: mean {m:?}");
        }
    }
}

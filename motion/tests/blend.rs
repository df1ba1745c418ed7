//! The blend (25) with a robot that does exactly what it is told: the
//! measured state of cycle k is the pendulum state the motion commanded for
//! that instant. The paper's form blends it into the pendulum one cycle
//! later, so every cycle pulls the commanded CoM back by ξ ċ Δt (and ċ by
//! ξ c̈ Δt): the transition is (1 − ξ) A + ξ I, whose rate is ≈ (1 − ξ) C.
//! Blended at its own instant, the measurement changes nothing and the
//! motion is the pendulum of C. Measured on the simulated robot: BENCHMARKS.md,
//! "The blend's instant".

use capstep_balance::controller::Balance;
use capstep_balance::params::Params;
use capstep_interfaces::messages::{Header, State};
use capstep_model::robot::Robot;
use capstep_motion::generator::blend_per_cycle;
use capstep_motion::{MotionCore, MotionInput, MotionParams};

const DT: f64 = 0.005;

/// Least-squares C² of the lateral motion pendulum, c̈_y = C² (c_y − z_y),
/// from second differences in mid-stance, walking on the spot for 4 s.
fn executed_c2(params: MotionParams) -> f64 {
    let balance = Balance::new(Params::default()).unwrap();
    let mut core = MotionCore::new(params, balance, DT, Robot::builtin());
    let mut last: Option<State> = None;
    let mut hist: Vec<(i8, f64, [f64; 4], [f64; 2])> = vec![];
    for k in 0..800u64 {
        let t = k as f64 * DT;
        let header = Header { k, t, stamp_ns: 0 };
        let out = core.step(&MotionInput {
            header,
            measured: last.map(|s| State { header, ..s }),
            ..MotionInput::default()
        });
        let s = out.state;
        hist.push((s.lambda, s.t_remaining.min(s.phase), s.c, s.z));
        last = Some(State {
            header,
            c: s.c,
            lambda: s.lambda,
            valid: true,
            ..State::default()
        });
    }
    let exchanges = hist.windows(2).filter(|w| w[0].0 != w[1].0).count();
    assert!(exchanges >= 10, "it walks: {exchanges} exchanges in 4 s");
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for w in hist[200..].windows(3) {
        let same = w.iter().all(|h| h.0 == w[0].0);
        if !same || w[1].1 < 0.05 {
            continue;
        }
        let a = (w[2].2[2] - 2.0 * w[1].2[2] + w[0].2[2]) / (DT * DT);
        let x = w[1].2[2] - w[1].3[1];
        sxy += a * x;
        sxx += x * x;
    }
    sxy / sxx
}

#[test]
fn the_papers_blend_slows_the_executed_pendulum_and_the_aligned_one_does_not() {
    let c = Params::default().c;
    let p = MotionParams::default();
    let xi = blend_per_cycle(p.xi, DT);
    let aligned = executed_c2(MotionParams {
        blend_at_measurement: true,
        ..p
    });
    let literal = executed_c2(p);
    assert!(
        (aligned / (c * c) - 1.0).abs() < 0.01,
        "aligned: C² {aligned} vs {}",
        c * c
    );
    let expected = ((1.0 - xi) * c).powi(2);
    assert!(
        (literal / expected - 1.0).abs() < 0.02,
        "paper's: C² {literal} vs (1 − ξ)² C² = {expected}"
    );
}

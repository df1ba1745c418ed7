//! The blend (25) with a steady measurement offset (servo sag, foot tilt):
//! the measured CoM is the motion pendulum's own state shifted by e. Without
//! the bias estimate the blend drags the pendulum by ξ·e every cycle and the
//! inner-loop balance law holds it there with the ZMP; with `bias_time` the
//! offset is learnt and left out, and the pendulum walks as in open loop.
//! With `bias_clamp` a push's short, large offset hardly moves the estimate.

use capstep_balance::controller::Balance;
use capstep_balance::params::Params;
use capstep_interfaces::messages::{Header, State};
use capstep_model::robot::Robot;
use capstep_motion::{MotionCore, MotionInput, MotionOutput, MotionParams};

const DT: f64 = 0.01;

/// Mean |z_x| and mean λ·z_y (mirrored: positive towards the inner edge) of
/// the motion pendulum over the last 3 s of 8 s walking on the spot, the
/// measurement offset by `e` = (x, y·λ) m.
fn walk_with_offset(bias_time: f64, e: [f64; 2]) -> (f64, f64) {
    walk_with_offsets([bias_time, bias_time], e)
}

/// [`walk_with_offset`] with the sagittal and lateral time constants apart.
fn walk_with_offsets(bias: [f64; 2], e: [f64; 2]) -> (f64, f64) {
    let params = MotionParams {
        bias_time: bias[0],
        bias_time_y: Some(bias[1]),
        ..MotionParams::default()
    };
    let (mut zx, mut zy, mut n) = (0.0, 0.0, 0.0);
    drive(params, e, 800, |t, out| {
        if t >= 5.0 {
            zx += out.state.z[0].abs();
            zy += f64::from(out.state.lambda) * out.state.z[1];
            n += 1.0;
        }
    });
    (zx / n, zy / n)
}

/// Runs the motion core alone (the inner loop: no plan given) for `cycles`,
/// its measurement its own state offset by `e` = (x, y·λ) m, and hands each
/// cycle's time and output to `each`. Returns the last output.
fn drive(
    params: MotionParams,
    e: [f64; 2],
    cycles: u64,
    mut each: impl FnMut(f64, &MotionOutput),
) -> MotionOutput {
    let balance = Balance::new(Params::default()).unwrap();
    let mut core = MotionCore::new(params, balance, DT, Robot::builtin());
    let mut last = core.state(Header::default());
    let mut out = None;
    for k in 0..cycles {
        let t = k as f64 * DT;
        let l = f64::from(last.lambda);
        let measured = State {
            c: [last.c[0] + e[0], last.c[1], last.c[2] + l * e[1], last.c[3]],
            lambda: last.lambda,
            valid: true,
            ..State::default()
        };
        let o = core.step(&MotionInput {
            header: Header { k, t, stamp_ns: 0 },
            measured: Some(measured),
            ..MotionInput::default()
        });
        assert!(o.inner_loop, "no plan given: the inner loop runs");
        last = o.state;
        each(t, &o);
        out = Some(o);
    }
    out.expect("at least one cycle")
}

#[test]
fn a_steady_offset_is_learnt_and_left_out_of_the_blend() {
    let (z_open, zy_open) = walk_with_offset(0.0, [0.0, 0.0]);
    let (z_dragged, _) = walk_with_offset(0.0, [0.01, 0.0]);
    let (z_learnt, _) = walk_with_offset(1.0, [0.01, 0.0]);
    // Dragged by ξ·e = 1 mm per cycle, the pendulum needs a ZMP offset to
    // stay; with the bias learnt it needs none.
    assert!(z_dragged > z_open + 0.01, "{z_dragged} vs {z_open}");
    assert!(z_learnt < z_open + 0.002, "{z_learnt} vs {z_open}");
    // Lateral offsets (mirrored by λ, as foot tilt is) likewise.
    let (_, zy_dragged) = walk_with_offset(0.0, [0.0, 0.01]);
    let (_, zy_learnt) = walk_with_offset(1.0, [0.0, 0.01]);
    assert!(
        (zy_dragged - zy_open).abs() > 0.005,
        "{zy_dragged} vs {zy_open}"
    );
    assert!(
        (zy_learnt - zy_open).abs() < 0.002,
        "{zy_learnt} vs {zy_open}"
    );
}

#[test]
fn the_sagittal_and_lateral_offsets_have_their_own_time_constants() {
    let (z_open, zy_open) = walk_with_offset(0.0, [0.0, 0.0]);
    let e = [0.01, 0.01];
    // lateral off: the lateral offset drags, the sagittal one is learnt
    let (zx, zy) = walk_with_offsets([1.0, 0.0], e);
    assert!(zx < z_open + 0.002, "{zx} vs {z_open}");
    assert!((zy - zy_open).abs() > 0.005, "{zy} vs {zy_open}");
    // sagittal off: the other way round
    let (zx, zy) = walk_with_offsets([0.0, 0.6], e);
    assert!(zx > z_open + 0.01, "{zx} vs {z_open}");
    assert!((zy - zy_open).abs() < 0.002, "{zy} vs {zy_open}");
    // unset, the lateral one follows `bias_time`
    let p = MotionParams {
        bias_time: 0.7,
        ..MotionParams::default()
    };
    assert_eq!(p.bias_times(), [0.7, 0.7]);
}

/// The sagittal offset estimate after `cycles` of a measurement offset by
/// `e` m along x.
fn bias_after(params: MotionParams, e: f64, cycles: u64) -> f64 {
    drive(params, [e, 0.0], cycles, |_, _| {}).state.bias[0]
}

#[test]
fn a_clamped_innovation_bounds_what_a_push_teaches_the_offset() {
    let bias_time = 1.0;
    let beta = DT / bias_time;
    let free = MotionParams {
        bias_time,
        ..MotionParams::default()
    };
    let clamp = 0.005;
    let clamped = MotionParams {
        bias_clamp: clamp,
        ..free
    };
    // A push: the measurement 5 cm off for 0.2 s (20 cycles).
    let n = 20;
    let b_free = bias_after(free, 0.05, n);
    let b_clamped = bias_after(clamped, 0.05, n);
    // Unclamped: e (1 − (1 − β)^n) = 9.1 mm; clamped: at most n β clamp = 1 mm.
    let expected = 0.05 * (1.0 - (1.0 - beta).powi(n as i32));
    assert!((b_free - expected).abs() < 1e-3, "{b_free} vs {expected}");
    assert!(b_clamped > 0.0, "{b_clamped}");
    assert!(b_clamped <= n as f64 * beta * clamp + 1e-12, "{b_clamped}");
    // A small offset, within the clamp, is learnt as without it.
    let small_free = bias_after(free, 0.004, n);
    let small_clamped = bias_after(clamped, 0.004, n);
    assert!((small_free - small_clamped).abs() < 1e-12);
}

#[test]
fn a_steady_offset_beyond_the_clamp_is_still_learnt() {
    let params = MotionParams {
        bias_time: 1.0,
        bias_clamp: 0.005,
        ..MotionParams::default()
    };
    // 1 cm for 8 s: the estimate converges to it.
    let b = bias_after(params, 0.01, 800);
    assert!((b - 0.01).abs() < 0.001, "{b}");
    let bad = MotionParams {
        bias_clamp: -0.001,
        ..params
    };
    assert!(bad.validate().unwrap_err().contains("bias_clamp"));
}

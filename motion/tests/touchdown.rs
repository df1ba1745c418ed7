//! An early touch-down: the support exchange moves neither leg's target
//! (the swing sole's height at the contact becomes the new support frame's),
//! and the trunk is back at the pendulum height by the swing's apex.

use capstep_balance::controller::Balance;
use capstep_balance::params::Params;
use capstep_interfaces::messages::{Header, LAMBDA_LEFT_SUPPORT};
use capstep_model::robot::Robot;
use capstep_motion::{MotionCore, MotionInput, MotionOutput, MotionParams};

const DT: f64 = 0.005;

fn max_change(a: &MotionOutput, b: &MotionOutput) -> f64 {
    let (a, b) = (a.targets.q.to_array(), b.targets.q.to_array());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn an_early_touch_down_moves_neither_leg_and_the_trunk_returns_to_its_height() {
    let params = MotionParams {
        open_loop: true,
        ..MotionParams::default()
    };
    let balance = Balance::new(Params::default()).unwrap();
    let mut core = MotionCore::new(params, balance, DT, Robot::builtin());
    let input = |k: u64, foot_force| MotionInput {
        header: Header {
            k,
            t: k as f64 * DT,
            stamp_ns: 0,
        },
        foot_force,
        ..MotionInput::default()
    };
    let mut k = 0;
    let mut last = core.step(&input(k, [0.0; 2]));
    // Walk on the spot until the third step's swing sole comes down
    // through 4 mm.
    let (contact_height, before) = loop {
        k += 1;
        let out = core.step(&input(k, [0.0; 2]));
        let s = out.state;
        if s.steps >= 2 && s.swing_vel[2] < 0.0 && (0.003..0.005).contains(&s.swing[2]) {
            break (s.swing[2], out);
        }
        last = out;
        assert!(k < 2000, "no descent through 4 mm");
    };
    // Between two ordinary cycles the targets move this much.
    let ordinary = max_change(&last, &before);
    let swing = if before.state.lambda == LAMBDA_LEFT_SUPPORT {
        1
    } else {
        0
    };
    let mut load = [0.0; 2];
    load[swing] = 200.0;
    k += 1;
    let exchange = core.step(&input(k, load));
    assert_eq!(
        exchange.state.steps,
        before.state.steps + 1,
        "early contact"
    );
    let jump = max_change(&before, &exchange);
    assert!(
        jump < ordinary + 0.005,
        "targets jumped {jump} rad at the exchange (ordinary {ordinary})"
    );
    // The trunk starts the step the contact height lower above the new sole.
    let h0 = exchange.state.height_offset;
    assert!(
        (h0 + contact_height).abs() < 0.2 * contact_height,
        "{h0} vs -{contact_height}"
    );
    // ... and is back at the pendulum height by the swing's apex τ (the
    // nominal half step, eq. (15)).
    let lambda = f64::from(exchange.state.lambda);
    let tau = capstep_balance::nominal::nominal(&Params::default(), lambda, [0.0; 3]).tau;
    let mut prev = h0;
    let start = k;
    loop {
        k += 1;
        let out = core.step(&input(k, [0.0; 2]));
        let h = out.state.height_offset;
        assert!(h.abs() <= prev.abs() + 1e-15 && h <= 0.0, "{prev} -> {h}");
        prev = h;
        if out.state.phase >= tau + DT {
            assert!(h.abs() < 1e-12, "height offset {h} at the apex");
            break;
        }
        assert!(k < start + 400, "no apex");
    }
}

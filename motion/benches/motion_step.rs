//! Cost of one motion cycle (paper §VIII): LIP CoM increments, swing-foot
//! spline and the IK of both legs, walking on the spot.
//!
//! - `motion_step_inner_loop`: no StepPlan, no measured state (the paper's
//!   inner loop, open loop): the core also runs the balance law on its own
//!   pendulum state every cycle — the most work a cycle can do.
//! - `motion_step_with_plan`: the same walk, but with the StepPlan the inner
//!   loop produced handed in (as the balance process would), so the balance
//!   law is not run.
//!
//! `cargo bench -p capstep-motion --bench motion_step`

use capstep_balance::controller::Balance;
use capstep_balance::layer::BalanceLayer;
use capstep_balance::params::Params as BalanceParams;
use capstep_interfaces::{Header, State};
use capstep_model::robot::Robot;
use capstep_motion::{MotionCore, MotionInput, MotionParams};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

const DT: f64 = 0.01;

fn core() -> MotionCore {
    let params = MotionParams {
        open_loop: true,
        ..MotionParams::default()
    };
    let balance = Balance::new(BalanceParams::default()).expect("default balance params");
    MotionCore::new(params, balance, DT, Robot::builtin())
}

fn input(k: u64) -> MotionInput {
    MotionInput {
        header: Header {
            k,
            t: k as f64 * DT,
            stamp_ns: 0,
        },
        ..MotionInput::default()
    }
}

fn inner_loop(c: &mut Criterion) {
    let mut m = core();
    let mut k = 0u64;
    c.bench_function("motion_step_inner_loop", |b| {
        b.iter(|| {
            k += 1;
            black_box(m.step(black_box(&input(k))))
        })
    });
}

fn with_plan(c: &mut Criterion) {
    // One open-loop walk; a balance layer on its published CoM state gives
    // each cycle's StepPlan (as the balance process would, from State[k]).
    let mut source = core();
    let mut layer =
        BalanceLayer::new(Balance::new(BalanceParams::default()).expect("default params"));
    let inputs: Vec<MotionInput> = (0..2000u64)
        .map(|k| {
            let ms = source.step(&input(k)).state;
            let state = State {
                header: ms.header,
                c: ms.c,
                lambda: ms.lambda,
                valid: true,
                steps: ms.steps,
                ..State::default()
            };
            MotionInput {
                plan: Some(layer.step(&state, None)),
                ..input(k)
            }
        })
        .collect();
    let mut m = core();
    let mut i = 0usize;
    c.bench_function("motion_step_with_plan", |b| {
        b.iter(|| {
            let inp = &inputs[i % inputs.len()];
            i += 1;
            black_box(m.step(black_box(inp)))
        })
    });
}

criterion_group!(benches, inner_loop, with_plan);
criterion_main!(benches);

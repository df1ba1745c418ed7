//! Cost of one estimator cycle (FK with attitude, support tracking, velocity fit).

use capstep_estimator::{Estimator, Params};
use capstep_interfaces::{Header, Sensors};
use capstep_model::robot::Robot;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn step(c: &mut Criterion) {
    let robot = Robot::builtin();
    let mut est = Estimator::new(robot.clone(), Params::default()).expect("default params");
    let mut s = Sensors {
        q: robot.standing_pose(),
        imu_orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let mut k = 0u64;
    c.bench_function("estimator_step", |b| {
        b.iter(|| {
            k += 1;
            s.header = Header {
                k,
                t: k as f64 * 0.01,
                stamp_ns: 0,
            };
            black_box(est.step(black_box(&s)))
        })
    });
}

criterion_group!(benches, step);
criterion_main!(benches);

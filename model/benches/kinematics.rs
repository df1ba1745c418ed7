//! Kinematics cost per control cycle: FK of both legs with the whole-body
//! CoM, and IK of both legs.

use capstep_model::robot::{Robot, Side};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::hint::black_box;

fn kinematics(c: &mut Criterion) {
    let robot = Robot::builtin();
    let mut q = robot.standing_pose();
    q.left.hip_yaw = 0.1;
    q.left.hip_roll = 0.05;
    q.right.knee = 0.9;
    q.right.ankle_roll = -0.05;
    c.bench_function("fk_both_legs_and_com", |b| {
        b.iter(|| {
            let fk = robot.fk(black_box(&q));
            black_box(fk.com)
        })
    });
    let fk = robot.fk(&q);
    let left = *fk.sole(Side::Left);
    let right = fk.sole(Side::Right)
        * Isometry3::from_parts(
            Translation3::new(0.01, 0.0, 0.02),
            UnitQuaternion::from_euler_angles(0.02, -0.05, 0.1),
        );
    c.bench_function("ik_both_legs", |b| {
        b.iter(|| robot.ik(black_box(&left), black_box(&right)))
    });
    c.bench_function("ik_clamped_both_legs", |b| {
        b.iter(|| robot.ik_clamped(black_box(&left), black_box(&right)))
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);

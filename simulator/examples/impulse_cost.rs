//! Diagnostic (the speed issue's ablation): the robot built from impulse
//! joints instead of one multibody, held straight by its motors. Prints the
//! per-step cost and how well the joints hold (trunk drift, joint error).
//! `cargo run --release -p capstep-simulator --example impulse_cost -- SUBSTEPS PGS`

use std::time::Instant;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("a number"))
        .collect();
    let (substeps, pgs) = (
        a.first().copied().unwrap_or(4),
        a.get(1).copied().unwrap_or(4),
    );
    let mut w = PhysicsWorld::new();
    w.gravity = Vector::new(0.0, 0.0, -9.81);
    let p = &mut w.integration_parameters;
    p.dt = 0.001;
    p.num_solver_iterations = substeps;
    p.num_internal_pgs_iterations = pgs;
    p.friction_model = FrictionModel::Coulomb;
    p.static_contact_softness.natural_frequency = 500.0;
    let options = UrdfLoaderOptions {
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        collider_blueprint: ColliderBuilder::default().density(0.0).friction(1.0),
        ..Default::default()
    };
    let path = capstep_simulator::config::capstep_model_urdf();
    let (robot, _) = UrdfRobot::from_file(&path, options, None).expect("urdf");
    let h =
        robot.insert_using_impulse_joints(&mut w.bodies, &mut w.colliders, &mut w.impulse_joints);
    let mut zmin = f32::INFINITY;
    for (_, c) in w.colliders.iter() {
        zmin = zmin.min(c.compute_aabb().mins.z);
    }
    for l in &h.links {
        let rb = &mut w.bodies[l.body];
        let mut pose = *rb.position();
        pose.translation.z -= zmin;
        rb.set_position(pose, true);
    }
    for j in &h.joints {
        if let Some(joint) = w.impulse_joints.get_mut(j.joint, true) {
            joint
                .data
                .set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            joint
                .data
                .set_motor(JointAxis::AngX, 0.0, 0.0, 1500.0, 10.0);
            joint.data.set_motor_max_force(JointAxis::AngX, 40.0);
        }
    }
    w.colliders.insert(
        ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::Z))
            .friction(1.0)
            .build(),
    );
    let trunk = h.links[0].body;
    let p0 = w.bodies[trunk].translation();
    for _ in 0..1000 {
        w.step();
    }
    let mut t: Vec<f64> = (0..3000)
        .map(|_| {
            let s = Instant::now();
            w.step();
            s.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(f64::total_cmp);
    let p1 = w.bodies[trunk].translation();
    // Joint error: relative rotation of each joint's bodies from the
    // loaded (zero-angle) pose, as the angle of the relative rotation.
    let mut worst_gap = 0.0f32;
    for j in &h.joints {
        let joint = w.impulse_joints.get(j.joint).expect("joint");
        let (b1, b2) = (&w.bodies[j.link1], &w.bodies[j.link2]);
        let a1 = b1.position() * joint.data.local_frame1.translation;
        let a2 = b2.position() * joint.data.local_frame2.translation;
        worst_gap = worst_gap.max((a1 - a2).length());
    }
    println!(
        "impulse joints, {substeps} substeps, {pgs} PGS: step p50 {:.1} µs; trunk moved ({:.2}, {:.2}, {:.2}) mm in 4 s; worst joint gap {:.3} mm",
        t[t.len() / 2],
        (p1.x - p0.x) * 1e3,
        (p1.y - p0.y) * 1e3,
        (p1.z - p0.z) * 1e3,
        worst_gap * 1e3
    );
}

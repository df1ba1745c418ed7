//! The robot model against the rapier simulation of the same URDF: forward
//! kinematics and CoM agree with the simulator's ground truth, and the
//! estimator's c and ċ follow the true motion after a push.

use capstep_estimator::{Estimator, Params};
use capstep_interfaces::LAMBDA_LEFT_SUPPORT;
use capstep_model::robot::{Robot, Side};
use capstep_simulator::{sim::default_standing, CycleInput, Observation, Sim, SimConfig};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// Standing held for `cycles`, with a trunk push at cycle 20.
fn run(cycles: u64, push: [f64; 3]) -> (Sim, Vec<Observation>) {
    let mut sim = Sim::new(SimConfig::default(), default_standing()).expect("robot loads");
    let mut out = vec![sim.observe()];
    for _ in 0..cycles {
        let input = CycleInput {
            q: sim.standing(),
            push: (sim.k() == 20).then_some(push),
            ..Default::default()
        };
        out.push(sim.step(&input).expect("finite targets"));
    }
    (sim, out)
}

#[test]
fn model_kinematics_and_com_match_the_simulated_robot() {
    let robot = Robot::builtin();
    let (sim, obs) = run(60, [0.0, 1.5, 0.0]);
    assert!((sim.mass() - robot.total_mass()).abs() < 1e-4);
    let (mut worst_pos, mut worst_rot, mut worst_com) = (0.0f64, 0.0f64, 0.0f64);
    for o in &obs {
        let r = quat(o.truth.trunk_quat);
        let p = Vector3::from(o.truth.trunk_pos);
        let fk = robot.fk(&o.sensors.q);
        for side in Side::BOTH {
            let i = side.index();
            let sole = fk.sole(side);
            let pos = p + r * sole.translation.vector;
            worst_pos = worst_pos.max((pos - Vector3::from(o.truth.foot_pos[i])).norm());
            let rot = r * sole.rotation;
            worst_rot = worst_rot.max(rot.angle_to(&quat(o.truth.foot_quat[i])));
        }
        let com = p + r * fk.com;
        worst_com = worst_com.max((com - Vector3::from(o.truth.com)).norm());
    }
    // rapier computes in f32: agreement to its precision, not to 1e-9.
    assert!(worst_pos < 1e-4, "sole position differs by {worst_pos} m");
    assert!(worst_rot < 1e-4, "sole attitude differs by {worst_rot} rad");
    assert!(worst_com < 1e-4, "CoM differs by {worst_com} m");
}

#[test]
fn estimated_com_state_follows_the_true_motion_after_a_push() {
    let robot = Robot::builtin();
    let params = Params::default();
    let mut est = Estimator::new(robot, params).expect("params");
    let (sim, obs) = run(100, [0.0, -1.5, 0.0]);
    let dt = sim.period();
    // True c: the trunk reference point in the left sole's S.
    let truth: Vec<Vector3<f64>> = obs
        .iter()
        .map(|o| {
            let x = quat(o.truth.foot_quat[0]) * Vector3::x();
            let heading = UnitQuaternion::from_euler_angles(0.0, 0.0, x.y.atan2(x.x));
            let d = Vector3::from(o.truth.trunk_pos) - Vector3::from(o.truth.foot_pos[0]);
            heading.inverse() * d
        })
        .collect();
    let lag = (params.velocity_window - 1) / 2;
    let mut peak = 0.0f64;
    for (k, o) in obs.iter().enumerate() {
        let st = est.step(&o.sensors);
        assert_eq!(st.lambda, LAMBDA_LEFT_SUPPORT, "standing never exchanges");
        assert!(!st.support_exchange);
        let c = truth[k];
        assert!(
            (st.c[0] - c.x).abs() < 1e-4 && (st.c[2] - c.y).abs() < 1e-4,
            "cycle {k}"
        );
        // Away from the push transient (a velocity step is smeared over the
        // window, not delayed), the estimate is the true velocity `lag`
        // cycles ago.
        let transient = (20..20 + params.velocity_window + 1).contains(&k);
        // The first 10 cycles the robot settles onto the ground.
        if k >= 10 && k + 1 < obs.len() && !transient {
            // Velocity `lag` cycles ago by a central difference of the truth.
            let j = k - lag;
            let v = (truth[j + 1] - truth[j - 1]) / (2.0 * dt);
            peak = peak.max(v.y.abs());
            assert!(
                (st.c[1] - v.x).abs() < 0.01 && (st.c[3] - v.y).abs() < 0.01,
                "cycle {k}: estimated ({}, {}) true ({}, {})",
                st.c[1],
                st.c[3],
                v.x,
                v.y
            );
        }
    }
    // The push did move the trunk: the comparison above is not of zeros.
    assert!(peak > 0.05, "peak lateral velocity {peak}");
}

//! Physics checks of the simulator core against the task's thresholds and
//! physical laws. Run in release (`cargo test --release -p capstep-simulator`).

use capstep_simulator::{sim::default_standing, CycleInput, Observation, Sim, SimConfig};

fn held(sim: &Sim, push: Option<[f64; 3]>) -> CycleInput {
    CycleInput {
        q: sim.standing(),
        push,
        ..Default::default()
    }
}

fn new_sim(cfg: SimConfig) -> Sim {
    Sim::new(cfg, default_standing()).expect("the shared robot loads")
}

/// Runs `seconds` of held standing, with optional pushes at given cycle numbers.
fn run(sim: &mut Sim, seconds: f64, pushes: &[(u64, [f64; 3])]) -> Vec<Observation> {
    let cycles = (seconds / sim.period()).round() as u64;
    let mut out = vec![sim.observe()];
    for _ in 0..cycles {
        let push = pushes.iter().find(|(k, _)| *k == sim.k()).map(|(_, j)| *j);
        out.push(sim.step(&held(sim, push)).expect("finite targets"));
    }
    out
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn horizontal_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn stands_30_s_held_without_falling_or_drifting() {
    let mut sim = new_sim(SimConfig::default());
    let obs = run(&mut sim, 30.0, &[]);
    let first = obs[0].truth;
    let last = obs.last().unwrap().truth;
    assert!(!last.fallen, "fell while held");
    let drift = obs
        .iter()
        .map(|o| horizontal_distance(o.truth.trunk_pos, first.trunk_pos))
        .fold(0.0, f64::max);
    assert!(drift < 0.01, "trunk drifted {drift} m horizontally");
    // Standing still: CoM height within 1 cm of nominal, both feet loaded and
    // carrying the weight m g (within 2 %), accelerometer reads +g along z.
    assert!((last.com[2] - sim.nominal_com_height()).abs() < 0.01);
    assert_eq!(last.contact, [true, true]);
    let s = obs.last().unwrap().sensors;
    let weight = sim.mass() * 9.81;
    let load = s.foot_force[0] + s.foot_force[1];
    assert!(
        (load - weight).abs() < 0.02 * weight,
        "feet carry {load} N of {weight} N"
    );
    assert!((s.accel[2] - 9.81).abs() < 0.05, "accel {:?}", s.accel);
    assert!(s.gyro.iter().all(|w| w.abs() < 1e-2), "gyro {:?}", s.gyro);
    assert!(
        (sim.mass() - 13.5).abs() < 1e-3,
        "URDF mass is 13.5 kg, got {}",
        sim.mass()
    );
}

#[test]
fn one_newton_second_pushes_from_six_directions_are_survived_and_delivered() {
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let directions = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [r, r, 0.0],
        [-r, r, 0.0],
    ];
    for j in directions {
        let mut sim = new_sim(SimConfig::default());
        let obs = run(&mut sim, 3.0, &[(50, j)]);
        let last = obs.last().unwrap().truth;
        assert!(!last.fallen, "fell after push {j:?}");
        let pushes = sim.pushes();
        assert_eq!(pushes.len(), 1);
        let p = pushes[0];
        assert!((p.at - 0.5).abs() < 1e-12);
        let err = distance(p.momentum_change, j);
        assert!(
            err < 0.01,
            "push {j:?}: momentum change {:?}",
            p.momentum_change
        );
        // Over the push's physics step, with gravity and the ground's reported
        // contact impulses removed: rapier's contact impulses close this
        // balance only to a few percent (see `PushMeasurement`).
        let err = distance(p.momentum_change_step, j);
        assert!(
            err < 0.05,
            "push {j:?}: step momentum change {:?}",
            p.momentum_change_step
        );
        // The push moved the robot: the CoM velocity right after it points along J.
        let v = obs[51].truth.com_vel;
        assert!(
            v[0] * j[0] + v[1] * j[1] > 0.0,
            "CoM velocity {v:?} after push {j:?}"
        );
    }
}

#[test]
fn in_the_air_a_push_changes_the_momentum_by_exactly_the_impulse() {
    // Dropped from 0.5 m: no contact during the push step, so over that step
    // Δp = J − m g dt ẑ by Newton's second law, measured from the link velocities.
    for j in [
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.3, 0.4, 1.2],
        [-2.0, 1.0, -0.5],
    ] {
        let cfg = SimConfig {
            drop_height: 0.5,
            ..SimConfig::default()
        };
        let mut sim = new_sim(cfg);
        run(&mut sim, 0.05, &[(2, j)]);
        let p = sim.pushes()[0];
        let norm = distance(j, [0.0; 3]);
        assert!(
            distance(p.momentum_change_step, j) < 1e-3 * norm,
            "{j:?}: {p:?}"
        );
        assert!(distance(p.momentum_change, j) < 1e-3 * norm, "{j:?}: {p:?}");
    }
}

#[test]
fn momentum_balance_holds_without_a_push() {
    // Validates the contact-impulse bookkeeping the push measurement relies on:
    // over a physics step Δp = −m g dt ẑ + Σ contact impulses.
    let mut sim = new_sim(SimConfig::default());
    run(&mut sim, 0.5, &[]);
    let before = capstep_simulator::measure::com_and_momentum(sim.world()).1;
    sim.physics_step();
    let after = capstep_simulator::measure::com_and_momentum(sim.world()).1;
    let contact = capstep_simulator::measure::robot_contact_impulse(sim.world());
    let g = -sim.mass() * 9.81 * sim.config().dt();
    let residual = [
        after[0] - before[0] - contact[0],
        after[1] - before[1] - contact[1],
        after[2] - before[2] - g - contact[2],
    ];
    assert!(
        contact[2] > 0.9 * -g,
        "ground holds the robot up: {contact:?} vs {g}"
    );
    assert!(
        residual.iter().all(|r| r.abs() < 1e-3),
        "residual {residual:?}"
    );
}

#[test]
fn same_inputs_give_bit_identical_sensor_streams() {
    let mut cfg = SimConfig::default();
    cfg.noise.q_std = 1e-3;
    cfg.noise.gyro_std = 1e-2;
    cfg.noise.q_quantum = 1e-4;
    cfg.noise.seed = 11;
    let streams: Vec<Vec<_>> = (0..2)
        .map(|_| {
            let mut sim = new_sim(cfg.clone());
            run(&mut sim, 2.0, &[(30, [0.0, 0.8, 0.0])])
                .iter()
                .map(|o| o.sensors)
                .collect()
        })
        .collect();
    assert_eq!(streams[0].len(), 201);
    for (a, b) in streams[0].iter().zip(&streams[1]) {
        // Compare bits, not values: -0.0 == 0.0 and NaN != NaN would hide differences.
        let bits = |s: &capstep_interfaces::Sensors| {
            let mut v: Vec<u64> =
                s.q.to_array()
                    .iter()
                    .chain(s.qd.to_array().iter())
                    .map(|x| x.to_bits())
                    .collect();
            v.extend(
                s.imu_orientation
                    .iter()
                    .chain(&s.gyro)
                    .chain(&s.accel)
                    .chain(&s.foot_force)
                    .map(|x| x.to_bits()),
            );
            v
        };
        assert_eq!(bits(a), bits(b), "cycle {}", a.header.k);
    }
    // And the noise is really on: a different seed gives a different stream.
    cfg.noise.seed = 12;
    let mut sim = new_sim(cfg);
    let other: Vec<_> = run(&mut sim, 0.1, &[])
        .iter()
        .map(|o| o.sensors.q)
        .collect();
    assert_ne!(other[1], streams[0][1].q);
}

#[test]
fn limp_robot_falls_and_fall_detection_fires() {
    let cfg = SimConfig {
        kp: 0.0,
        kd: 0.0,
        ..SimConfig::default()
    };
    let mut sim = new_sim(cfg);
    let obs = run(&mut sim, 3.0, &[]);
    let first_fallen = obs
        .iter()
        .position(|o| o.truth.fallen)
        .expect("limp robot falls");
    let o = obs[first_fallen].truth;
    let up_z = 1.0 - 2.0 * (o.trunk_quat[1].powi(2) + o.trunk_quat[2].powi(2));
    let tilted = up_z < std::f64::consts::FRAC_PI_4.cos();
    let low = o.com[2] < 0.5 * sim.nominal_com_height();
    assert!(tilted || low, "fallen flag without tilt or low CoM: {o:?}");
    assert!(obs[..first_fallen].iter().all(|o| !o.truth.fallen));
    assert!(obs.last().unwrap().truth.fallen, "fallen flag is latched");
}

#[test]
fn bad_rates_are_config_errors() {
    let cfg = SimConfig {
        physics_hz: 1000.0,
        control_hz: 300.0,
        ..SimConfig::default()
    };
    assert!(matches!(
        Sim::new(cfg, default_standing()),
        Err(capstep_simulator::SimError::Config(_))
    ));
}

#[test]
fn non_finite_targets_are_rejected_and_held() {
    let mut sim = new_sim(SimConfig::default());
    let mut input = held(&sim, None);
    input.q.left.knee = f64::NAN;
    assert!(matches!(
        sim.step(&input),
        Err(capstep_simulator::SimError::BadTargets(0))
    ));
    assert_eq!(sim.k(), 0, "a rejected input does not step");
    let o = sim.step(&held(&sim, None)).unwrap();
    assert!(!o.truth.fallen);
    assert!(o.sensors.q.is_finite());
}

#[test]
fn joint_angles_and_sole_poses_agree_with_the_shared_kinematics() {
    // Weightless and in the air, the motors move the legs to an asymmetric
    // pose; the measured angles fed to capstep_model's forward kinematics
    // must place the soles where rapier has them (relative to the trunk).
    use capstep_interfaces::{LegJoints, Legs};
    use capstep_model::robot::Robot;
    let cfg = SimConfig {
        gravity: 0.0,
        drop_height: 0.3,
        ..SimConfig::default()
    };
    let mut sim = new_sim(cfg);
    let left = LegJoints {
        hip_yaw: 0.2,
        hip_roll: 0.15,
        hip_pitch: -0.6,
        knee: 0.9,
        ankle_pitch: -0.1,
        ankle_roll: 0.1,
    };
    let right = LegJoints {
        hip_yaw: -0.1,
        hip_roll: -0.2,
        hip_pitch: -0.1,
        knee: 0.3,
        ankle_pitch: -0.4,
        ankle_roll: -0.15,
    };
    let target = Legs { left, right };
    let mut o = sim.observe();
    for _ in 0..100 {
        o = sim
            .step(&CycleInput {
                q: target,
                ..Default::default()
            })
            .unwrap();
    }
    let q = o.sensors.q;
    for (m, t) in q.to_array().iter().zip(target.to_array()) {
        assert!((m - t).abs() < 0.02, "joint at {m} rad, target {t} rad");
    }
    let fk = Robot::builtin().fk(&q);
    let tq = o.truth.trunk_quat;
    let trunk = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::from(nalgebra::Vector3::from(o.truth.trunk_pos)),
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            tq[0], tq[1], tq[2], tq[3],
        )),
    );
    for (i, sole) in [fk.left.sole, fk.right.sole].iter().enumerate() {
        let sim_sole_in_b = trunk.inverse_transform_point(&nalgebra::Point3::from(
            nalgebra::Vector3::from(o.truth.foot_pos[i]),
        ));
        let err = (sim_sole_in_b.coords - (fk.trunk.inverse() * sole).translation.vector).norm();
        assert!(
            err < 1e-4,
            "sole {i}: rapier {sim_sole_in_b:?} vs model FK {:?}",
            sole.translation.vector
        );
        let fq = o.truth.foot_quat[i];
        let sim_rot = trunk.rotation.inverse()
            * nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                fq[0], fq[1], fq[2], fq[3],
            ));
        let fk_rot = (fk.trunk.inverse() * sole).rotation;
        assert!(
            sim_rot.angle_to(&fk_rot) < 1e-4,
            "sole {i} attitude differs by {} rad",
            sim_rot.angle_to(&fk_rot)
        );
    }
}

#[test]
fn sensor_noise_has_the_configured_spread_and_quantization() {
    // Held, the noise does not change the physics, so the difference between a
    // noisy and a noise-free run is the noise itself.
    let clean = {
        let mut sim = new_sim(SimConfig::default());
        run(&mut sim, 2.0, &[])
    };
    let mut cfg = SimConfig::default();
    cfg.noise.q_std = 0.01;
    cfg.noise.gyro_std = 0.05;
    cfg.noise.cop_std = 0.003;
    cfg.noise.seed = 3;
    let noisy = {
        let mut sim = new_sim(cfg.clone());
        run(&mut sim, 2.0, &[])
    };
    let (mut dq, mut dg, mut dc) = (Vec::new(), Vec::new(), Vec::new());
    for (c, n) in clean.iter().zip(&noisy) {
        assert_eq!(c.truth, n.truth, "noise must not touch the physics");
        dq.extend(
            n.sensors
                .q
                .to_array()
                .iter()
                .zip(c.sensors.q.to_array())
                .map(|(a, b)| a - b),
        );
        let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a - b).collect::<Vec<_>>();
        dg.extend(diff(&n.sensors.gyro, &c.sensors.gyro));
        // Each loaded sole's centre of pressure (both carry from cycle 1 on).
        if c.sensors.foot_force.iter().all(|&f| f > 0.0) {
            dc.extend(diff(&n.sensors.foot_cop, &c.sensors.foot_cop));
        }
    }
    let std = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    // 201 cycles × 12 joints = 2412 samples: the sample σ is within ~5 % of the true one.
    assert!(
        (std(&dq) / 0.01 - 1.0).abs() < 0.08,
        "q noise σ = {}",
        std(&dq)
    );
    assert!(
        (std(&dg) / 0.05 - 1.0).abs() < 0.15,
        "gyro noise σ = {}",
        std(&dg)
    );
    assert!(dc.len() >= 4 * 199, "{} CoP samples", dc.len());
    assert!(
        (std(&dc) / 0.003 - 1.0).abs() < 0.1,
        "CoP noise σ = {}",
        std(&dc)
    );

    cfg.noise = capstep_simulator::SensorNoise {
        q_quantum: 0.001,
        ..Default::default()
    };
    let mut sim = new_sim(cfg);
    for o in run(&mut sim, 0.2, &[]) {
        for q in o.sensors.q.to_array() {
            let steps = q / 0.001;
            assert!(
                (steps - steps.round()).abs() < 1e-6,
                "{q} is not a multiple of 1 mrad"
            );
        }
    }
}

#[test]
fn a_sole_within_the_contact_prediction_distance_is_not_touching() {
    // Dropped from 1 cm, inside rapier's 2 cm prediction distance: the soles
    // have speculative contacts but no load until they land.
    let cfg = SimConfig {
        drop_height: 0.01,
        ..SimConfig::default()
    };
    let mut sim = new_sim(cfg);
    let obs = run(&mut sim, 0.5, &[]);
    let first = obs.iter().position(|o| o.truth.contact.iter().any(|&c| c));
    let first = first.expect("the robot lands");
    // Free fall of 1 cm takes sqrt(2 h / g) = 45 ms.
    let t_land = (2.0 * 0.01 / 9.81f64).sqrt();
    assert!(
        obs[first].sensors.header.t >= t_land - sim.period(),
        "touching at {} s, before the soles could land",
        obs[first].sensors.header.t
    );
    for o in &obs[..first] {
        assert_eq!(o.sensors.foot_force, [0.0, 0.0]);
    }
    let last = obs.last().unwrap();
    assert_eq!(last.truth.contact, [true, true], "standing on both soles");
    assert!(last.sensors.foot_force.iter().all(|&f| f > 20.0));
}

#[test]
fn a_loaded_sole_neither_sinks_nor_slides_nor_turns() {
    // Standing on the left foot alone, held: it carries the whole weight.
    let mut sim = new_sim(SimConfig {
        kp: 1500.0,
        kd: 10.0,
        control_hz: 200.0,
        ..SimConfig::default()
    });
    // Onto the left sole and settled (4 s), then 4 s measured.
    let end = capstep_simulator::stance::onto_left_sole(&mut sim).expect("finite");
    assert_eq!(
        sim.observe().truth.contact,
        [true, false],
        "on the left foot alone"
    );
    let d = capstep_simulator::stance::hold_left_sole(&mut sim, end, 800).expect("finite");
    assert!(!d.fell);
    let w = sim.mass() * 9.81;
    let load = sim.observe().sensors.foot_force[0];
    assert!(
        (load - w).abs() < 0.02 * w,
        "left sole carries {load} N of {w} N"
    );
    // 4 s under the whole weight: below 0.1 mm of sliding, 1 mrad of turn and
    // 0.1 mm of sinking.
    assert!(d.slide < 1e-4, "slid {} m", d.slide);
    assert!(d.turn < 1e-3, "turned {} rad", d.turn);
    assert!(d.sink < 1e-4, "sank {} m", d.sink);
}

#[test]
fn standing_still_the_soles_centre_of_pressure_is_under_the_whole_body_com() {
    // Statics: with no acceleration the ground's resultant passes through
    // the CoM, so the load-weighted CoP of the two soles (each measured in
    // its own frame) lies under it, and the loads sum to m g. After 3 s the
    // start's sway (0.01 m/s at 1 s) has died out.
    let mut sim = new_sim(SimConfig::default());
    let obs = run(&mut sim, 3.0, &[]);
    let o = obs.last().expect("cycles");
    let (s, g) = (&o.sensors, &o.truth);
    let weight = sim.mass() * sim.config().gravity;
    let load: f64 = s.foot_force.iter().sum();
    assert!((load / weight - 1.0).abs() < 0.02, "{load} N of {weight} N");
    let mut cop = [0.0; 2];
    for side in 0..2 {
        let [w, x, y, z] = g.foot_quat[side];
        let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let local = nalgebra::Vector3::new(s.foot_cop[2 * side], s.foot_cop[2 * side + 1], 0.0);
        let p = rot * local;
        let share = s.foot_force[side] / load;
        for a in 0..2 {
            cop[a] += share * (g.foot_pos[side][a] + p[a]);
        }
    }
    let off = horizontal_distance([cop[0], cop[1], 0.0], g.com);
    assert!(off < 0.002, "CoP {cop:?} vs CoM {:?}: {off} m", g.com);
    // Each sole's own CoP is on that sole (the 0.20 × 0.10 m box).
    for v in s.foot_cop.chunks(2) {
        assert!(v[0].abs() < 0.1 && v[1].abs() < 0.05, "{v:?}");
    }
}

//! The estimator on synthetic sensor data made with the robot's own
//! kinematics: a known trunk motion over known foot placements must give the
//! known c, ċ and λ.

use capstep_estimator::{Estimator, Params};
use capstep_interfaces::{Header, Sensors, State, LAMBDA_LEFT_SUPPORT, LAMBDA_RIGHT_SUPPORT};
use capstep_model::robot::Robot;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const DT: f64 = 0.01;
const HIP_Y: f64 = 0.055;

/// A world scene: trunk pose (origin of B) and both sole poses in W.
struct Scene {
    trunk: Isometry3<f64>,
    left: Isometry3<f64>,
    right: Isometry3<f64>,
    force: [f64; 2],
}

fn sole(x: f64, y: f64, z: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

fn trunk_at(p: Vector3<f64>, rot: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p), rot)
}

fn standing(r: &Robot) -> Scene {
    let h = r.standing_com_reference_height();
    Scene {
        trunk: trunk_at(Vector3::new(-0.02, 0.0, h), UnitQuaternion::identity()),
        left: sole(0.0, HIP_Y, 0.0, 0.0),
        right: sole(0.0, -HIP_Y, 0.0, 0.0),
        force: [0.0, 0.0],
    }
}

/// Sensors of cycle `k`: joint angles by exact IK, IMU attitude of the trunk.
fn sensors(r: &Robot, k: u64, sc: &Scene) -> Sensors {
    let inv = sc.trunk.inverse();
    let q = r
        .ik(&(inv * sc.left), &(inv * sc.right))
        .expect("scene reachable");
    let a = sc.trunk.rotation;
    Sensors {
        header: Header {
            k,
            t: k as f64 * DT,
            stamp_ns: 0,
        },
        q,
        imu_orientation: [a.w, a.i, a.j, a.k],
        foot_force: sc.force,
        ..Default::default()
    }
}

/// Expected c position (x, y) of the trunk in the frame of sole `s` (flat).
fn in_sole(s: &Isometry3<f64>, p: Vector3<f64>) -> Vector3<f64> {
    s.inverse_transform_point(&p.into()).coords
}

fn estimator(r: &Robot) -> Estimator {
    Estimator::new(r.clone(), Params::default()).expect("default params")
}

#[test]
fn constant_trunk_velocity_gives_exact_c_and_cdot() {
    let r = Robot::builtin();
    let mut est = estimator(&r);
    let mut sc = standing(&r);
    let p0 = sc.trunk.translation.vector;
    let v = Vector3::new(0.1, -0.05, 0.0);
    for k in 0..30u64 {
        let p = p0 + v * (k as f64 * DT);
        sc.trunk = trunk_at(p, UnitQuaternion::identity());
        let st = est.step(&sensors(&r, k, &sc));
        let want = in_sole(&sc.left, p);
        assert_eq!(st.lambda, LAMBDA_LEFT_SUPPORT);
        assert_eq!(st.header.k, k);
        assert!((st.c[0] - want.x).abs() < 1e-9 && (st.c[2] - want.y).abs() < 1e-9);
        if k == 0 {
            assert!(!st.valid, "no velocity from one sample");
        } else {
            assert!(st.valid);
            assert!(
                (st.c[1] - v.x).abs() < 1e-9 && (st.c[3] - v.y).abs() < 1e-9,
                "{st:?}"
            );
        }
        // Swing foot: the right sole, 2·HIP_Y to the right of the left one.
        let sw = st.swing_foot;
        assert!(sw[0].abs() < 1e-9 && (sw[1] + 2.0 * HIP_Y).abs() < 1e-9);
        assert!(sw[2].abs() < 1e-9 && sw[3].abs() < 1e-9);
    }
}

#[test]
fn attitude_and_foot_heading_enter_but_the_imu_yaw_cancels() {
    let r = Robot::builtin();
    let h = r.standing_com_reference_height();
    let heading = 0.4;
    let tilt = UnitQuaternion::from_euler_angles(0.05, 0.1, 0.0);
    let base = Scene {
        trunk: trunk_at(
            Vector3::new(0.01, 0.02, h - 0.01),
            UnitQuaternion::from_euler_angles(0.0, 0.0, heading) * tilt,
        ),
        left: sole(0.0, HIP_Y, 0.0, heading),
        right: sole(0.0, -HIP_Y, 0.0, heading),
        force: [0.0; 2],
    };
    let want = in_sole(&base.left, base.trunk.translation.vector);
    // The same scene seen with three different IMU yaw offsets.
    for yaw in [0.0, 1.0, -2.5] {
        let w = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        );
        let sc = Scene {
            trunk: w * base.trunk,
            left: w * base.left,
            right: w * base.right,
            force: [0.0; 2],
        };
        let mut est = estimator(&r);
        let st = est.step(&sensors(&r, 0, &sc));
        assert!(
            (st.c[0] - want.x).abs() < 1e-9 && (st.c[2] - want.y).abs() < 1e-9,
            "{st:?}"
        );
        let [roll, pitch, ryaw] = st.trunk_rpy;
        assert!((roll - 0.05).abs() < 1e-9 && (pitch - 0.1).abs() < 1e-9 && ryaw.abs() < 1e-9);
    }
}

#[test]
fn accelerating_com_velocity_lags_half_the_window() {
    let r = Robot::builtin();
    let params = Params::default();
    let mut est = Estimator::new(r.clone(), params).expect("params");
    let mut sc = standing(&r);
    let p0 = sc.trunk.translation.vector;
    let (v0, a) = (Vector3::new(0.05, 0.02, 0.0), Vector3::new(0.8, -0.6, 0.0));
    let n = params.velocity_window;
    let lag = (n as f64 - 1.0) / 2.0 * DT;
    for k in 0..25u64 {
        let t = k as f64 * DT;
        sc.trunk = trunk_at(p0 + v0 * t + a * (t * t / 2.0), UnitQuaternion::identity());
        let st = est.step(&sensors(&r, k, &sc));
        if k as usize >= n - 1 {
            // The slope of a least-squares line through a parabola is the
            // velocity at the window's mean time.
            let want = v0 + a * (t - lag);
            assert!((st.c[1] - want.x).abs() < 1e-9 && (st.c[3] - want.y).abs() < 1e-9);
        }
    }
}

/// Walks one step: left support while the right foot lifts, moves to
/// (0.1, -HIP_Y) with heading 0.3 and lands; the trunk moves at `v` in W.
#[test]
fn support_exchange_at_touch_down_with_continuous_velocity() {
    let r = Robot::builtin();
    let mut est = estimator(&r);
    let mut sc = standing(&r);
    let p0 = sc.trunk.translation.vector;
    let v = Vector3::new(0.08, -0.04, 0.0);
    let lift = [
        0.0, 0.0, 0.01, 0.02, 0.03, 0.03, 0.03, 0.02, 0.012, 0.0, 0.0, 0.0,
    ];
    let (x_end, yaw_end) = (0.1, 0.3);
    let land = 9;
    let mut exchanges = vec![];
    for (k, z) in lift.iter().enumerate() {
        let s = (k as f64 / land as f64).min(1.0);
        sc.right = sole(x_end * s, -HIP_Y, *z, yaw_end * s);
        // The landed foot carries the robot.
        sc.force = if k >= land {
            [0.0, 130.0]
        } else {
            [130.0, 0.0]
        };
        let p = p0 + v * (k as f64 * DT);
        sc.trunk = trunk_at(p, UnitQuaternion::identity());
        let st = est.step(&sensors(&r, k as u64, &sc));
        assert!(st.valid || k == 0);
        if st.support_exchange {
            exchanges.push(k);
        }
        if k < land {
            assert_eq!(st.lambda, LAMBDA_LEFT_SUPPORT, "cycle {k}");
        } else {
            assert_eq!(st.lambda, LAMBDA_RIGHT_SUPPORT, "cycle {k}");
            assert_eq!(st.steps, 1);
            let want = in_sole(&sc.right, p);
            assert!((st.c[0] - want.x).abs() < 1e-9 && (st.c[2] - want.y).abs() < 1e-9);
            // ċ is the same world velocity seen in the new heading.
            let vs = UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw_end) * v;
            assert!(
                (st.c[1] - vs.x).abs() < 1e-9 && (st.c[3] - vs.y).abs() < 1e-9,
                "{st:?}"
            );
            // The swing foot is now the left one, level, heading -0.3.
            assert!(st.swing_foot[2].abs() < 1e-9 && (st.swing_foot[3] + yaw_end).abs() < 1e-9);
        }
    }
    assert_eq!(exchanges, vec![land]);
}

/// A support sole that slips in yaw (turning about its centre at 1 rad/s)
/// turns S. The pendulum (1) moves in W, so ċ must be the trunk's world
/// velocity seen in the turned S, without the frame's turn ω × c (here
/// about 0.06 m/s, which differences of c in S would add).
#[test]
fn a_support_sole_slipping_in_yaw_adds_nothing_to_cdot() {
    let r = Robot::builtin();
    let mut est = estimator(&r);
    let mut sc = standing(&r);
    let p0 = sc.trunk.translation.vector;
    let (v, omega) = (Vector3::new(0.05, -0.08, 0.0), 1.0);
    for k in 0..20u64 {
        let t = k as f64 * DT;
        let yaw = omega * t;
        sc.left = sole(0.0, HIP_Y, 0.0, yaw);
        let p = p0 + v * t;
        sc.trunk = trunk_at(p, UnitQuaternion::identity());
        let st = est.step(&sensors(&r, k, &sc));
        assert_eq!(st.lambda, LAMBDA_LEFT_SUPPORT);
        let want = in_sole(&sc.left, p);
        assert!((st.c[0] - want.x).abs() < 1e-9 && (st.c[2] - want.y).abs() < 1e-9);
        if k > 0 {
            let vs = UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw) * v;
            assert!(
                (st.c[1] - vs.x).abs() < 1e-9 && (st.c[3] - vs.y).abs() < 1e-9,
                "cycle {k}: {st:?}, want {vs:?}"
            );
        }
    }
}

/// With foot force sensing the load decides the touch-down, the cycle the
/// motion layer sees it too: a lifted sole back at the ground's height but
/// unloaded is still in the air, and a loaded one has landed at any height.
/// Without it (`contact_force` 0) the height decides.
#[test]
fn the_load_decides_the_touch_down_when_the_feet_sense_it() {
    let r = Robot::builtin();
    let heights = [0.0, 0.02, 0.03, 0.008, 0.0, 0.0];
    let load = |k: usize, at: usize| if k >= at { [90.0, 60.0] } else { [130.0, 0.0] };
    let kinematic = Params {
        contact_force: 0.0,
        ..Params::default()
    };
    for (params, loaded_at, want) in [
        (Params::default(), 3, Some(3)),
        (Params::default(), 5, Some(5)),
        (Params::default(), 99, None),
        (kinematic, 99, Some(4)),
    ] {
        let mut est = Estimator::new(r.clone(), params).expect("params");
        let mut sc = standing(&r);
        let mut got = None;
        for (k, z) in heights.iter().enumerate() {
            sc.right = sole(0.0, -HIP_Y, *z, 0.0);
            sc.force = load(k, loaded_at);
            let st = est.step(&sensors(&r, k as u64, &sc));
            if st.support_exchange {
                got.get_or_insert(k);
            }
        }
        assert_eq!(got, want, "{params:?}, loaded from cycle {loaded_at}");
    }
    // A NaN force reading is no load.
    let mut est = estimator(&r);
    let mut sc = standing(&r);
    for (k, z) in heights.iter().enumerate() {
        sc.right = sole(0.0, -HIP_Y, *z, 0.0);
        sc.force = [130.0, f64::NAN];
        assert!(!est.step(&sensors(&r, k as u64, &sc)).support_exchange);
    }
}

#[test]
fn the_foot_in_the_air_is_never_the_support() {
    let r = Robot::builtin();
    let mut est = estimator(&r);
    let mut sc = standing(&r);
    // Level at first: the configured initial support, the left foot.
    assert_eq!(est.step(&sensors(&r, 0, &sc)).lambda, LAMBDA_LEFT_SUPPORT);
    // The left foot rises without the right one ever having been lifted.
    for (k, z) in [0.005, 0.009, 0.015].iter().enumerate() {
        sc.left = sole(0.0, HIP_Y, *z, 0.0);
        let st = est.step(&sensors(&r, k as u64 + 1, &sc));
        assert_eq!(st.support_exchange, k == 2, "cycle {k}");
        let want = if k == 2 {
            LAMBDA_RIGHT_SUPPORT
        } else {
            LAMBDA_LEFT_SUPPORT
        };
        assert_eq!(st.lambda, want);
    }
    // Started with the left foot in the air: the right is the support at once.
    let mut est = estimator(&r);
    assert_eq!(est.step(&sensors(&r, 0, &sc)).lambda, LAMBDA_RIGHT_SUPPORT);
}

#[test]
fn standing_with_jittering_feet_never_exchanges() {
    let r = Robot::builtin();
    let mut est = estimator(&r);
    let mut sc = standing(&r);
    for k in 0..300u64 {
        // ±3 mm height jitter, below touch_height relative to each other.
        let j = 0.0015 * ((k as f64) * 1.7).sin();
        sc.left = sole(0.0, HIP_Y, j, 0.0);
        sc.right = sole(0.0, -HIP_Y, -j, 0.0);
        let st = est.step(&sensors(&r, k, &sc));
        assert!(!st.support_exchange && st.steps == 0);
    }
}

#[test]
fn invalid_input_holds_the_last_valid_state() {
    let r = Robot::builtin();
    let mut est = estimator(&r);
    let sc = standing(&r);
    let mut last: Option<State> = None;
    for k in 0..4u64 {
        last = Some(est.step(&sensors(&r, k, &sc)));
    }
    let last = last.expect("ran");
    assert!(last.valid);
    let mut bad = vec![];
    let mut s = sensors(&r, 4, &sc);
    s.q.left.knee = f64::NAN;
    bad.push(s);
    let mut s = sensors(&r, 5, &sc);
    s.imu_orientation = [f64::INFINITY, 0.0, 0.0, 0.0];
    bad.push(s);
    let mut s = sensors(&r, 6, &sc);
    s.imu_orientation = [0.0; 4];
    bad.push(s);
    let mut s = sensors(&r, 7, &sc);
    s.header.t = last.header.t; // time does not advance
    bad.push(s);
    for s in &bad {
        let st = est.step(s);
        assert!(!st.valid);
        assert_eq!(st.header, s.header);
        assert_eq!(
            (st.c, st.lambda, st.steps),
            (last.c, last.lambda, last.steps)
        );
        assert!(st.c.iter().all(|v| v.is_finite()));
    }
    // Recovers with the next good sample.
    let st = est.step(&sensors(&r, 8, &sc));
    assert!(st.valid && st.c[1].abs() < 1e-9);
    // Before any valid sample: a default state flagged invalid.
    let mut fresh = estimator(&r);
    let st = fresh.step(&bad[0]);
    assert!(!st.valid && st.lambda == LAMBDA_LEFT_SUPPORT && st.c == [0.0; 4]);
}

#[test]
fn params_reject_unknown_keys_and_bad_values() {
    let p: Params = serde_json::from_str(r#"{"velocity_window": 7}"#).expect("partial params");
    assert_eq!(p.velocity_window, 7);
    assert_eq!(p.touch_height, Params::default().touch_height);
    let e = serde_json::from_str::<Params>(r#"{"velocity_windw": 7}"#).expect_err("typo");
    assert!(e.to_string().contains("velocity_windw"));
    let bad = Params {
        velocity_window: 1,
        ..Params::default()
    };
    let e = Estimator::new(Robot::builtin(), bad).expect_err("window 1");
    assert!(e.contains("velocity_window"));
    let bad = Params {
        lift_height: 0.002,
        ..Params::default()
    };
    assert!(Params::validate(&bad)
        .expect_err("lift")
        .contains("lift_height"));
}

#[test]
fn every_non_finite_reading_is_held_or_ignored_and_counted() {
    let r = Robot::builtin();
    let specials = [
        f64::NAN,
        -f64::NAN,
        f64::from_bits(0x7ff8_0000_0000_0001),
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let sc = standing(&r);
    for x in specials {
        let mut est = estimator(&r);
        let mut last = est.step(&sensors(&r, 0, &sc));
        for k in 1..4u64 {
            last = est.step(&sensors(&r, k, &sc));
        }
        assert!(last.valid);
        // Joint angles or attitude: the last state, bit for bit, invalid.
        let mut k = 4;
        for corrupt in [
            (|s: &mut Sensors, x| s.q.right.hip_pitch = x) as fn(&mut Sensors, f64),
            |s, x| s.imu_orientation[2] = x,
            |s, x| s.q = capstep_interfaces::Legs::from_array([x; 12]),
        ] {
            let mut s = sensors(&r, k, &sc);
            corrupt(&mut s, x);
            let st = est.step(&s);
            assert!(!st.valid, "{x}");
            assert_eq!(st.header, s.header);
            assert_eq!(
                State {
                    header: last.header,
                    valid: true,
                    ..st
                },
                last
            );
            k += 1;
        }
        assert_eq!(est.rejected_inputs(), 3);
        // Readings the estimator does not need: a valid, finite state.
        let mut s = sensors(&r, k, &sc);
        s.qd = capstep_interfaces::Legs::from_array([x; 12]);
        s.gyro = [x; 3];
        s.accel = [x; 3];
        s.foot_force = [x; 2];
        let st = est.step(&s);
        assert!(st.valid, "{x}");
        assert!(st.c.iter().chain(&st.swing_foot).all(|v| v.is_finite()));
        assert_eq!(est.rejected_inputs(), 3);
    }
}

#[test]
fn the_imu_acceleration_enters_the_velocity_through_the_complementary_filter() {
    // Standing still (the line fit's ċ is 0) while the IMU reports 1 m/s²
    // forward: each cycle predicts v + a dt and pulls it towards the fit by
    // β = dt / accel_time, so v settles at a dt (1 − β) / β. Off (0), ċ is
    // the fit's.
    let r = Robot::builtin();
    let sc = standing(&r);
    let tc = 0.05;
    let run = |accel_time: f64| {
        let mut est = Estimator::new(
            r.clone(),
            Params {
                accel_time,
                ..Params::default()
            },
        )
        .unwrap();
        let mut last = State::default();
        for k in 0..200 {
            let mut s = sensors(&r, k, &sc);
            s.accel = [1.0, 0.0, 9.81];
            last = est.step(&s);
        }
        last
    };
    let beta = DT / tc;
    let steady = DT * (1.0 - beta) / beta;
    let on = run(tc);
    assert!((on.c[1] - steady).abs() < 1e-9, "{} vs {steady}", on.c[1]);
    assert!(on.c[3].abs() < 1e-12);
    let off = run(0.0);
    assert!(
        off.c[1].abs() < 1e-12 && off.c[3].abs() < 1e-12,
        "{:?}",
        off.c
    );
}

#[test]
fn the_pendulum_filter_follows_a_pendulum_swing_that_the_line_fit_lags() {
    // The trunk swings as the pendulum (2) about the left sole centre, with
    // C = sqrt(g / h) of the robot's standing CoM: the pendulum filter
    // tracks ċ without the line fit's lag of (N − 1)/2 cycles.
    let r = Robot::builtin();
    let h = r.standing_com_over_left_sole().z;
    let c = (capstep_model::lip::GRAVITY / h).sqrt();
    let run = |lip_accel_std: f64| {
        let mut est = Estimator::new(
            r.clone(),
            Params {
                lip_accel_std,
                ..Params::default()
            },
        )
        .unwrap();
        let mut sc = standing(&r);
        let h0 = sc.trunk.translation.vector.z;
        let mut worst = 0.0f64;
        for k in 0..40u64 {
            let t = k as f64 * DT;
            // a lateral swing through its apex, a slow forward drift
            let (ch, sh) = ((c * t).cosh(), (c * t).sinh());
            let (x, xd) = (-0.03 * ch + 0.05 / c * sh, -0.03 * c * sh + 0.05 * ch);
            let (y, yd) = (-0.09 * ch + 0.3 / c * sh, -0.09 * c * sh + 0.3 * ch);
            sc.trunk = trunk_at(Vector3::new(x, HIP_Y + y, h0), UnitQuaternion::identity());
            let st = est.step(&sensors(&r, k, &sc));
            assert_eq!(st.lambda, LAMBDA_LEFT_SUPPORT);
            if k >= 20 {
                worst = worst.max((st.c[1] - xd).abs()).max((st.c[3] - yd).abs());
            }
        }
        worst
    };
    let (filter, fit) = (run(1.0), run(0.0));
    assert!(filter < 3e-3, "filter error {filter} m/s");
    // the fit: 2 cycles (20 ms) of lag on ÿ = C² y, 0.7–1.6 m/s²
    assert!(fit > 1e-2, "fit error {fit} m/s");
}

#[test]
fn the_two_filters_of_the_velocity_exclude_each_other() {
    let p = Params {
        accel_time: 0.1,
        lip_accel_std: 1.0,
        ..Params::default()
    };
    let e = Estimator::new(Robot::builtin(), p).unwrap_err();
    assert!(
        e.contains("accel_time") && e.contains("lip_accel_std"),
        "{e}"
    );
    for (accel, pos) in [(-1.0, 3e-4), (f64::NAN, 3e-4), (1.0, 0.0)] {
        let p = Params {
            lip_accel_std: accel,
            lip_position_std: pos,
            ..Params::default()
        };
        let e = Estimator::new(Robot::builtin(), p).unwrap_err();
        assert!(e.contains("lip_"), "{e}");
    }
}

#[test]
fn the_pendulum_filter_takes_the_measured_lateral_cop_as_its_pivot() {
    // The trunk swings laterally on the LIP (1) about a CoP 25 mm inside the
    // left sole, the whole body's CoM offset by the model's d from the trunk
    // point: the sole's load cell reports CoP = pivot + d. The filter given
    // it tracks ċ_y; given a CoP at the sole centre (the old model) it is
    // biased by the C² z it leaves out.
    let r = Robot::builtin();
    let params = Params {
        lip_accel_std: 1.0,
        ..Params::default()
    };
    let h = r.standing_com_over_left_sole().z;
    let c = (9.81 / h).sqrt();
    let z = -0.025; // inside the left sole: towards the right foot
    let run = |measured: bool| -> f64 {
        let mut est = Estimator::new(r.clone(), params).expect("params");
        let mut sc = standing(&r);
        sc.force = [132.0, 0.0];
        sc.right = sole(0.0, -HIP_Y, 0.03, 0.0);
        let p0 = sc.trunk.translation.vector;
        let (y0, v0) = (p0.y - HIP_Y - z, 0.1);
        let mut worst = 0.0f64;
        for k in 0..60u64 {
            let t = k as f64 * DT;
            let (ch, sh) = ((c * t).cosh(), (c * t).sinh());
            let (y, yd) = (y0 * ch + v0 / c * sh, y0 * c * sh + v0 * ch);
            let p = Vector3::new(p0.x, HIP_Y + z + y, p0.z);
            sc.trunk = trunk_at(p, UnitQuaternion::identity());
            let mut s = sensors(&r, k, &sc);
            let fk = r.fk_with_attitude(&s.q, &UnitQuaternion::identity());
            let d = fk.com - fk.com_reference();
            let sole_y = fk.sole(capstep_model::robot::Side::Left).translation.y;
            let trunk_y = fk.com_reference().y;
            assert!((trunk_y - sole_y - (y + z)).abs() < 1e-9);
            if measured {
                s.foot_cop = [d.x, z + d.y, 0.0, 0.0];
            } else {
                s.foot_cop = [0.0; 4];
            }
            let st = est.step(&s);
            if k >= 30 {
                worst = worst.max((st.c[3] - yd).abs());
            }
        }
        worst
    };
    let (with, without) = (run(true), run(false));
    assert!(with < 3e-3, "with the CoP: {with} m/s");
    assert!(
        without > 3.0 * with && without > 5e-3,
        "without: {without} m/s"
    );
}

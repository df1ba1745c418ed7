//! Forward and inverse kinematics: known poses, the IK∘FK round trip over the
//! leg's workspace, unreachable poses, and the whole-body CoM.

use capstep_interfaces::{LegJoints, Legs};
use capstep_model::robot::{IkError, Robot, Side, Unreachable};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

fn robot() -> Robot {
    Robot::builtin()
}

/// Largest difference between two poses: translation (m) and rotation (rad).
fn pose_err(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

#[test]
fn straight_leg_hangs_below_the_hip() {
    let r = robot();
    for side in Side::BOTH {
        let fk = r.leg_fk(side, &LegJoints::default());
        let leg = r.leg(side);
        let f = r.foot();
        let expected =
            leg.hip + f.sole_offset - Vector3::z() * (r.thigh_length() + r.shank_length());
        assert!((fk.sole.translation.vector - expected).norm() < 1e-15);
        assert!(fk.sole.rotation.angle() < 1e-15);
    }
}

#[test]
fn joint_signs_follow_the_documented_conventions() {
    let r = robot();
    let at = |q: LegJoints| r.leg_fk(Side::Left, &q);
    let zero = at(LegJoints::default()).ankle();
    // hip_pitch < 0 swings the thigh (and the ankle) forward.
    let a = at(LegJoints {
        hip_pitch: -0.3,
        ..Default::default()
    })
    .ankle();
    let l = r.thigh_length() + r.shank_length();
    assert!((a.x - l * 0.3f64.sin()).abs() < 1e-12);
    // knee > 0 moves the ankle backward.
    let a = at(LegJoints {
        knee: 0.4,
        ..Default::default()
    })
    .ankle();
    assert!((a.x - zero.x + r.shank_length() * 0.4f64.sin()).abs() < 1e-12);
    // hip_roll > 0 moves the foot to the left.
    let a = at(LegJoints {
        hip_roll: 0.2,
        ..Default::default()
    })
    .ankle();
    assert!((a.y - zero.y - l * 0.2f64.sin()).abs() < 1e-12);
    // hip_yaw > 0 turns the foot to the left; ankle_pitch < 0 raises the toes.
    let s = at(LegJoints {
        hip_yaw: 0.3,
        ..Default::default()
    })
    .sole;
    assert!(((s.rotation * Vector3::x()).y - 0.3f64.sin()).abs() < 1e-12);
    let s = at(LegJoints {
        ankle_pitch: -0.2,
        ..Default::default()
    })
    .sole;
    assert!(((s.rotation * Vector3::x()).z - 0.2f64.sin()).abs() < 1e-12);
}

#[test]
fn mirrored_angles_give_mirrored_poses() {
    let r = robot();
    let left = LegJoints::from_array([0.2, 0.15, -0.5, 0.9, -0.3, -0.1]);
    let right = LegJoints::from_array([-0.2, -0.15, -0.5, 0.9, -0.3, 0.1]);
    let fk = r.fk(&Legs { left, right });
    let (pl, pr) = (
        fk.left.sole.translation.vector,
        fk.right.sole.translation.vector,
    );
    assert!((pl - Vector3::new(pr.x, -pr.y, pr.z)).norm() < 1e-14);
    // Symmetric legs put the CoM on the sagittal plane.
    assert!(fk.com.y.abs() < 1e-14);
}

#[test]
fn com_is_the_mass_weighted_mean_of_the_link_coms() {
    let r = robot();
    let q = Legs::from_array([
        0.1, 0.2, -0.6, 1.0, -0.2, 0.1, -0.3, -0.1, 0.2, 0.4, 0.3, -0.2,
    ]);
    let fk = r.fk(&q);
    let mut m = r.trunk().mass;
    let mut sum = r.trunk().com * m;
    for side in Side::BOTH {
        for (link, pose) in r.leg(side).links.iter().zip(fk.leg(side).links.iter()) {
            sum += (pose * nalgebra::Point3::from(link.com)).coords * link.mass;
            m += link.mass;
        }
    }
    assert!((fk.com - sum / m).norm() < 1e-15);
    // Bending the legs forward (feet ahead) moves the CoM forward of the trunk CoM.
    let mut lift = r.standing_pose();
    lift.left.hip_pitch = -1.2;
    lift.right.hip_pitch = -1.2;
    assert!(r.fk(&lift).com.x > r.fk(&r.standing_pose()).com.x + 0.01);
}

#[test]
fn attitude_rotates_the_world_view_but_not_the_relative_geometry() {
    let r = robot();
    let q = r.standing_pose();
    let att = UnitQuaternion::from_euler_angles(0.05, 0.2, -0.4);
    let b = r.fk(&q);
    let w = r.fk_with_attitude(&q, &att);
    for side in Side::BOTH {
        assert!((b.com_reference_in_sole(side) - w.com_reference_in_sole(side)).norm() < 1e-14);
        assert!((b.com_in_sole(side) - w.com_in_sole(side)).norm() < 1e-14);
        assert!(
            w.sole(side)
                .rotation
                .angle_to(&(att * b.sole(side).rotation))
                < 1e-14
        );
    }
    assert!((w.com - att * b.com).norm() < 1e-15);
    assert_eq!(w.com_reference(), Vector3::zeros());
}

/// Joint angles sampled inside the limits; the knee stays ≥ 0.05 rad because
/// at a straight knee the angle is ill-conditioned in the hip-ankle distance.
fn leg_angles(r: &Robot, side: Side) -> impl Strategy<Value = LegJoints> {
    let l = r.joint_limits(side);
    (
        l[0].lower..=l[0].upper,
        l[1].lower..=l[1].upper,
        l[2].lower..=l[2].upper,
        0.05f64.max(l[3].lower)..=l[3].upper,
        l[4].lower..=l[4].upper,
        l[5].lower..=l[5].upper,
    )
        .prop_map(|(a, b, c, d, e, f)| LegJoints::from_array([a, b, c, d, e, f]))
}

fn round_trip(r: &Robot, side: Side, q: &LegJoints) -> Result<(), TestCaseError> {
    let fk = r.leg_fk(side, q);
    let ik = r
        .leg_ik(side, &fk.sole)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    for (a, b) in q.to_array().iter().zip(ik.to_array()) {
        prop_assert!((a - b).abs() < 1e-9, "{q:?} -> {ik:?}");
    }
    let (dp, dr) = pose_err(&fk.sole, &r.leg_fk(side, &ik).sole);
    prop_assert!(dp < 1e-9 && dr < 1e-9, "pose error {dp} m, {dr} rad");
    let c = r
        .leg_ik_clamped(side, &fk.sole)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert!(!c.clamped && c.q == ik);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]
    #[test]
    fn ik_inverts_fk_left(q in leg_angles(&Robot::builtin(), Side::Left)) {
        round_trip(&robot(), Side::Left, &q)?;
    }
    #[test]
    fn ik_inverts_fk_right(q in leg_angles(&Robot::builtin(), Side::Right)) {
        round_trip(&robot(), Side::Right, &q)?;
    }
}

#[test]
fn ik_inverts_fk_on_a_grid_including_the_limits() {
    let r = robot();
    let mut n = 0;
    for side in Side::BOTH {
        let l = r.joint_limits(side);
        let grid = |i: usize, k: usize| {
            let lo = if i == 3 {
                l[3].lower.max(0.05)
            } else {
                l[i].lower
            };
            lo + (l[i].upper - lo) * k as f64 / 3.0
        };
        for k in 0..4usize.pow(6) {
            let d = |i: u32| (k / 4usize.pow(i)) % 4;
            let q = LegJoints::from_array(std::array::from_fn(|i| grid(i, d(i as u32))));
            round_trip(&r, side, &q).unwrap_or_else(|e| panic!("{side:?} {q:?}: {e}"));
            n += 1;
        }
    }
    assert_eq!(n, 2 * 4096);
}

#[test]
fn ik_is_exact_even_at_a_straight_knee_for_the_pose() {
    let r = robot();
    let q = LegJoints::from_array([0.3, -0.2, -0.4, 0.0, 0.2, 0.1]);
    let fk = r.leg_fk(Side::Left, &q);
    let ik = r.leg_ik(Side::Left, &fk.sole).expect("reachable");
    let (dp, dr) = pose_err(&fk.sole, &r.leg_fk(Side::Left, &ik).sole);
    assert!(dp < 1e-7 && dr < 1e-7, "{dp} {dr}");
}

/// `sole` rotated by `rot` (in B) about its ankle joint centre.
fn about_ankle(r: &Robot, sole: &Isometry3<f64>, rot: UnitQuaternion<f64>) -> Isometry3<f64> {
    let ankle = sole.translation.vector - sole.rotation * r.foot().sole_offset;
    Translation3::from(ankle) * rot * Translation3::from(-ankle) * sole
}

#[test]
fn unreachable_poses_are_reported() {
    let r = robot();
    let stand = r.fk(&r.standing_pose());
    let sole = *stand.sole(Side::Left);
    let shifted = |x: f64, y: f64, z: f64| Translation3::new(x, y, z) * sole;
    let full = r.thigh_length() + r.shank_length();
    // Too far below the hip.
    match r.leg_ik(Side::Left, &shifted(0.0, 0.0, -0.2)) {
        Err(IkError::Unreachable {
            side: Side::Left,
            cause: Unreachable::TooFar { distance, max },
        }) => {
            assert!(distance > max && (max - full).abs() < 1e-12);
        }
        other => panic!("expected TooFar, got {other:?}"),
    }
    // Ankle at the hip.
    match r.leg_ik(
        Side::Left,
        &shifted(0.0, 0.0, r.standing_com_reference_height() - 0.05),
    ) {
        Err(IkError::Unreachable {
            cause: Unreachable::TooClose { distance, min },
            ..
        }) => {
            assert!(distance < min);
        }
        other => panic!("expected TooClose, got {other:?}"),
    }
    // Foot rolled about the ankle beyond what hip and ankle roll absorb together.
    let rolled = about_ankle(&r, &sole, UnitQuaternion::from_euler_angles(1.4, 0.0, 0.0));
    let res = r.leg_ik(Side::Left, &rolled);
    assert!(
        matches!(
            res,
            Err(IkError::Unreachable {
                cause: Unreachable::JointLimit { .. },
                ..
            })
        ),
        "{res:?}"
    );
    // Yaw beyond the hip yaw limit.
    let yawed = sole * UnitQuaternion::from_euler_angles(0.0, 0.0, 1.2);
    match r.leg_ik(Side::Left, &yawed) {
        Err(IkError::Unreachable {
            cause: Unreachable::JointLimit { joint, .. },
            ..
        }) => {
            assert_eq!(joint, "hip_yaw")
        }
        other => panic!("expected hip_yaw limit, got {other:?}"),
    }
    // Non-finite input.
    let nan = Translation3::new(f64::NAN, 0.0, 0.0) * sole;
    assert_eq!(
        r.leg_ik(Side::Right, &nan),
        Err(IkError::NonFinite { side: Side::Right })
    );
    assert!(r.leg_ik_clamped(Side::Right, &nan).is_err());
}

#[test]
fn clamped_ik_gives_the_nearest_solution_within_limits() {
    let r = robot();
    let sole = *r.fk(&r.standing_pose()).sole(Side::Left);
    let hip = r.leg(Side::Left).hip;
    let cases = [
        Translation3::new(0.0, 0.0, -0.2) * sole,
        Translation3::new(0.3, 0.1, -0.1) * sole,
        Translation3::new(0.0, 0.0, 0.45) * sole,
        about_ankle(&r, &sole, UnitQuaternion::from_euler_angles(1.4, 0.0, 0.0)),
        sole * UnitQuaternion::from_euler_angles(0.0, 0.0, 1.2),
    ];
    for target in cases {
        let c = r.leg_ik_clamped(Side::Left, &target).expect("finite");
        assert!(c.clamped, "{target:?}");
        assert!(c.q.is_finite() && r.leg(Side::Left).within_limits(&c.q, 0.0));
    }
    // Too far straight down: a straight leg with the sole orientation kept,
    // the ankle on the hip-ankle line.
    let target = Translation3::new(0.0, 0.0, -0.2) * sole;
    let c = r.leg_ik_clamped(Side::Left, &target).expect("finite");
    let fk = r.leg_fk(Side::Left, &c.q);
    let want_ankle = target.translation.vector - target.rotation * r.foot().sole_offset;
    let dir = (want_ankle - hip).normalize();
    let got = fk.ankle() - hip;
    assert!((got.normalize() - dir).norm() < 1e-9);
    assert!((got.norm() - (r.thigh_length() + r.shank_length())).abs() < 1e-9);
    assert!(fk.sole.rotation.angle_to(&target.rotation) < 1e-9);
}

#[test]
fn link_poses_name_every_link_once() {
    let r = robot();
    let fk = r.fk(&r.standing_pose());
    let poses: Vec<_> = r.link_poses(&fk).collect();
    assert_eq!(poses.len(), 13);
    assert_eq!(poses[0], ("trunk", Isometry3::identity()));
    let foot = poses
        .iter()
        .find(|(n, _)| *n == "right_foot")
        .expect("right foot");
    assert_eq!(foot.1, *fk.right.foot());
    let mut names: Vec<_> = poses.iter().map(|p| p.0).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), 13);
}

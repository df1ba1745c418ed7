//! The robot description: masses, dimensions, standing pose, and the errors
//! a bad URDF gives.

use capstep_model::robot::{Robot, RobotError, Side, DEFAULT_URDF, LEG_LINKS};
use nalgebra::Vector3;
use proptest::prelude::*;

#[test]
fn total_mass_is_that_of_the_papers_robot() {
    let r = Robot::builtin();
    let sum: f64 = r.links().map(|l| l.mass).sum();
    assert_eq!(r.links().count(), 13);
    assert!((sum - 13.5).abs() < 1e-12, "sum of link masses {sum}");
    assert!((r.total_mass() - 13.5).abs() < 1e-12);
    // Human-like distribution: the trunk with head and arms carries 55-60 %.
    let share = r.trunk().mass / r.total_mass();
    assert!((0.55..=0.60).contains(&share), "trunk share {share}");
    // Every joint link in between carries real mass.
    for side in Side::BOTH {
        for l in &r.leg(side).links {
            assert!(l.mass >= 0.05, "{} mass {}", l.name, l.mass);
        }
    }
}

#[test]
fn inertias_are_physical_and_match_the_drawn_primitives() {
    let r = Robot::builtin();
    for l in r.links() {
        let i = l.inertia;
        assert!(
            (i - i.transpose()).norm() < 1e-15,
            "{} not symmetric",
            l.name
        );
        let (a, b, c) = (i[(0, 0)], i[(1, 1)], i[(2, 2)]);
        // Principal moments of a real body satisfy the triangle inequality.
        assert!(a + b >= c && b + c >= a && a + c >= b, "{}", l.name);
        assert!(i.cholesky().is_some(), "{} not positive definite", l.name);
    }
    // Foot: a solid box m (b²+c²)/12 ...
    let f = r.foot();
    let foot = r.link("left_foot").expect("left foot");
    let m = foot.mass;
    let box_i = Vector3::new(
        m * (f.width.powi(2) + f.thickness.powi(2)) / 12.0,
        m * (f.length.powi(2) + f.thickness.powi(2)) / 12.0,
        m * (f.length.powi(2) + f.width.powi(2)) / 12.0,
    );
    assert!((foot.inertia.diagonal() - box_i).norm() < 1e-9);
    // ... and the foot's CoM is the box centre above the sole centre.
    let sole_to_com = foot.com - f.sole_offset;
    assert!((sole_to_com - Vector3::new(0.0, 0.0, f.thickness / 2.0)).norm() < 1e-12);
}

#[test]
fn dimensions_fit_the_task() {
    let r = Robot::builtin();
    let f = r.foot();
    // ZMP offsets x in [-0.05, 0.07], y within ±0.035 of the sole centre
    // stay on the sole with at least 1 cm to spare.
    assert!(f.length / 2.0 >= 0.07 + 0.01, "foot length {}", f.length);
    assert!(f.width / 2.0 >= 0.035 + 0.01, "foot width {}", f.width);
    assert!((0.02..=0.04).contains(&f.thickness));
    // Ankle above the sole centre or slightly behind it.
    assert!((0.0..=0.03).contains(&f.sole_offset.x));
    assert!(f.sole_offset.y.abs() < 1e-12);
    assert!(f.ankle_height() > f.thickness);
    let spacing = r.hip_spacing();
    assert!((0.09..=0.12).contains(&spacing), "hip spacing {spacing}");
    // Feet do not overlap at zero hip roll.
    assert!(spacing > f.width);
    for side in Side::BOTH {
        let hip = r.leg(side).hip;
        assert!(hip.x.abs() < 1e-12 && hip.z.abs() < 1e-12);
        assert!((hip.y - side.sign() * spacing / 2.0).abs() < 1e-12);
        let lim = r.joint_limits(side);
        for l in lim {
            assert!((20.0..=40.0).contains(&l.effort) && (4.0..=12.0).contains(&l.velocity));
        }
    }
}

#[test]
fn standing_pose_is_upright_with_flat_feet_and_the_com_over_them() {
    let r = Robot::builtin();
    let q = r.standing_pose();
    let fk = r.fk(&q);
    for side in Side::BOTH {
        let sole = fk.sole(side);
        assert!(sole.rotation.angle() < 1e-12, "sole not flat");
        // Ankle straight below the hip (hip -0.3, knee 0.6, ankle -0.3).
        let d = r.leg(side).hip - fk.leg(side).ankle();
        assert!(d.x.abs() < 1e-12 && d.y.abs() < 1e-12);
        assert!((d.z - (r.thigh_length() + r.shank_length()) * 0.3f64.cos()).abs() < 1e-12);
    }
    // CoM reference height: ankle height + both segments projected.
    let h = r.standing_com_reference_height();
    let expected = r.foot().ankle_height() + (r.thigh_length() + r.shank_length()) * 0.3f64.cos();
    assert!((h - expected).abs() < 1e-12, "{h} vs {expected}");
    // Whole-body CoM height 0.5-0.6 m above the soles.
    let com = fk.com_in_sole(Side::Left);
    assert!((0.5..=0.6).contains(&com.z), "CoM height {}", com.z);
    let over = r.standing_com_over_left_sole();
    assert!((over - com).norm() < 1e-15);
    // Over the feet: inside the rectangle of both soles, 2 cm from its edges.
    let f = r.foot();
    assert!(com.x.abs() <= f.length / 2.0 - 0.02, "CoM x {}", com.x);
    let y_left = fk.com_in_sole(Side::Left).y;
    let y_right = fk.com_in_sole(Side::Right).y;
    assert!(y_left < -0.02 && y_right > 0.02, "CoM between the feet");
    assert!((y_left + y_right).abs() < 1e-12, "symmetric");
}

#[test]
fn file_loading_and_clear_errors() {
    let dir = std::env::temp_dir().join(format!("capstep-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let good = dir.join("robot.urdf");
    std::fs::write(&good, DEFAULT_URDF).expect("write");
    let r = Robot::from_urdf_file(&good).expect("load");
    assert_eq!(r, Robot::builtin());

    let missing = dir.join("nope.urdf");
    match Robot::from_urdf_file(&missing) {
        Err(e @ RobotError::Io { .. }) => assert!(e.to_string().contains("nope.urdf")),
        other => panic!("expected Io error, got {other:?}"),
    }
    match Robot::from_urdf_str("<robot name=\"x\"><link", "broken.urdf") {
        Err(e @ RobotError::Parse { .. }) => assert!(e.to_string().contains("broken.urdf")),
        other => panic!("expected Parse error, got {other:?}"),
    }
    let cases = [
        (
            DEFAULT_URDF.replacen(
                "<joint name=\"left_knee\" type=\"revolute\">",
                "<joint name=\"left_knee\" type=\"fixed\">",
                1,
            ),
            "left_hip_yaw",
        ),
        (
            DEFAULT_URDF.replacen("<mass value=\"7.7\"/>", "<mass value=\"-1\"/>", 1),
            "mass",
        ),
        (
            DEFAULT_URDF.replacen(
                "<axis xyz=\"1 0 0\"/>\n    <limit lower=\"-0.6\" upper=\"0.6\" effort=\"40\"",
                "<axis xyz=\"0 1 0\"/>\n    <limit lower=\"-0.6\" upper=\"0.6\" effort=\"40\"",
                1,
            ),
            "axis",
        ),
        (
            DEFAULT_URDF.replacen(
                "lower=\"0\" upper=\"2.4\"",
                "lower=\"-0.5\" upper=\"2.4\"",
                1,
            ),
            "limit",
        ),
        (
            DEFAULT_URDF.replacen(
                "<box size=\"0.2 0.1 0.03\"/>",
                "<sphere radius=\"0.1\"/>",
                2,
            ),
            "box",
        ),
    ];
    for (text, key) in cases {
        assert_ne!(text, DEFAULT_URDF, "case {key} did not change the file");
        match Robot::from_urdf_str(&text, "edited.urdf") {
            Err(e @ RobotError::Invalid { .. }) => {
                let s = e.to_string();
                assert!(s.contains("edited.urdf") && s.contains(key), "{s}");
            }
            other => panic!("case {key}: expected Invalid, got {other:?}"),
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn link_names_follow_the_joint_names() {
    let r = Robot::builtin();
    for side in Side::BOTH {
        for (i, l) in r.leg(side).links.iter().enumerate() {
            assert_eq!(l.name, format!("{}{}", side.prefix(), LEG_LINKS[i]));
        }
        for (j, n) in r
            .leg(side)
            .joints
            .iter()
            .zip(capstep_interfaces::LegJoints::NAMES)
        {
            assert_eq!(j.name, format!("{}{n}", side.prefix()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Truncated or garbled files give an error, never a panic.
    #[test]
    fn garbled_urdf_never_panics(cut in 0usize..DEFAULT_URDF.len() - 9, junk in "[<>/= a-z\"0-9.]{0,20}") {
        // Cut inside or before the closing `</robot>`: never a valid file.
        let mut text = DEFAULT_URDF[..cut].to_owned();
        text.push_str(&junk);
        let r = Robot::from_urdf_str(&text, "garbled");
        if !junk.contains("</robot>") {
            prop_assert!(r.is_err());
        }
    }
}

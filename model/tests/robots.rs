//! The robots shipped beside the builtin one (`model/robot_small.urdf`,
//! `model/robot_large.urdf`, written by `scripts/robots/make_robots.py`):
//! found by their legs' axes whatever the names, the large one's offset hip
//! axes solved exactly by IK, and the loader's errors on unusable files.

use capstep_interfaces::LegJoints;
use capstep_model::robot::{Robot, RobotConfig, RobotError, Side, REFINED_EXACT};
use nalgebra::Isometry3;

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

fn load(name: &str) -> Robot {
    Robot::from_urdf_file(format!("{MODEL}/model/{name}")).unwrap()
}

fn text(name: &str) -> String {
    std::fs::read_to_string(format!("{MODEL}/model/{name}")).unwrap()
}

#[test]
fn the_small_and_the_large_robot_load_with_their_legs_found_by_axes() {
    let small = load("robot_small.urdf");
    assert!(
        (small.total_mass() - 4.0).abs() < 0.05,
        "{}",
        small.total_mass()
    );
    let h = small.standing_com_over_left_sole().z;
    assert!((h - 0.30).abs() < 0.005, "small CoM height {h}");
    assert!(small.leg(Side::Left).spherical_hip);
    let large = load("robot_large.urdf");
    assert!((large.total_mass() - 40.0).abs() < 0.5);
    let h = large.standing_com_over_left_sole().z;
    assert!((h - 0.90).abs() < 0.01, "large CoM height {h}");
    assert_eq!(large.trunk_name(), "base_link");
    let left = large.leg(Side::Left);
    assert!(!left.spherical_hip);
    let names: Vec<_> = left.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "l_hip_z",
            "l_hip_x",
            "l_hip_y",
            "l_knee_y",
            "l_ankle_y",
            "l_ankle_x"
        ]
    );
    assert_eq!(large.leg(Side::Right).joints[3].name, "r_knee_y");
    // The sole frame link lies on the foot box's bottom face.
    let f = large.foot();
    let want = nalgebra::Vector3::new(0.0333, 0.0, -0.0833);
    assert!((f.sole_offset - want).norm() < 1e-9, "{f:?}");
}

/// Sole poses over the workspace of the standing pose ± a step, turned and
/// tilted: IK then FK gives them back to 1e-9 on the offset-hip robot.
#[test]
fn ik_of_fk_is_exact_on_the_offset_hip_robot() {
    let r = load("robot_large.urdf");
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for side in Side::BOTH {
        for &(dp, dy, dr, dk) in &[
            (0.0, 0.0, 0.0, 0.0),
            (-0.3, 0.2, 0.1, 0.3),
            (0.25, -0.3, -0.1, 0.5),
            (-0.5, 0.4, 0.2, 0.9),
            (0.1, -0.5, -0.25, 1.2),
        ] {
            let mut q = LegJoints {
                hip_yaw: dy,
                hip_roll: dr,
                hip_pitch: -0.3 + dp,
                knee: 0.6 + dk,
                ankle_pitch: -0.3 - dp - dk,
                ankle_roll: -dr * 0.5,
            };
            q = r.leg(side).clamp(&q);
            let sole: Isometry3<f64> = r.leg_fk(side, &q).sole;
            let back = r
                .leg_ik(side, &sole)
                .unwrap_or_else(|e| panic!("{q:?}: {e}"));
            let again = r.leg_fk(side, &back).sole;
            let e = (again.translation.vector - sole.translation.vector)
                .amax()
                .max((again.rotation * sole.rotation.inverse()).angle());
            worst = worst.max(e);
            n += 1;
        }
    }
    assert_eq!(n, 10);
    assert!(worst <= REFINED_EXACT, "worst IK∘FK error {worst:e}");
}

#[test]
fn unusable_descriptions_are_refused_with_the_element_named() {
    let base = text("robot_large.urdf");
    let refuse = |edited: String, key: &str| match Robot::from_urdf_str(&edited, "e.urdf") {
        Err(e @ RobotError::Invalid { .. }) => {
            let s = e.to_string();
            assert!(s.contains("e.urdf") && s.contains(key), "{key}: {s}");
        }
        other => panic!("{key}: expected Invalid, got {other:?}"),
    };
    // One leg: the right leg's hip yaw made fixed leaves a 0-joint chain
    // there, so only one leg is found.
    let one_leg = base.replacen(
        "name=\"r_hip_z\" type=\"revolute\"",
        "name=\"r_hip_z\" type=\"fixed\"",
        1,
    );
    assert_ne!(one_leg, base);
    refuse(one_leg, "r_hip_x");
    // A 5-DoF leg: the left ankle roll fixed.
    let five = base.replacen(
        "name=\"l_ankle_x\" type=\"revolute\"",
        "name=\"l_ankle_x\" type=\"fixed\"",
        1,
    );
    assert_ne!(five, base);
    refuse(five, "l_hip_z");
    // No sole: the foot's collision box replaced by a mesh.
    let i = base.find("<link name=\"l_foot_link\"").unwrap();
    let j = i + base[i..].find("<collision>").unwrap();
    let j = j + base[j..].find("<box").unwrap();
    let k = j + base[j..].find("/>").unwrap() + 2;
    let mesh = format!("{}<mesh filename=\"foot.stl\"/>{}", &base[..j], &base[k..]);
    refuse(mesh.clone(), "l_foot_link");
    // Malformed XML.
    match Robot::from_urdf_str(&base[..base.len() / 2], "half.urdf") {
        Err(e @ RobotError::Parse { .. }) => assert!(e.to_string().contains("half.urdf")),
        other => panic!("expected Parse, got {other:?}"),
    }
    // The robot config's foot box stands in for the mesh: the same robot.
    let cfg = RobotConfig::parse(
        "r.toml",
        "[foot]\nsize = [0.333, 0.1665, 0.05]\ncentre = [0.0333, 0.0, -0.0583]\n",
    )
    .unwrap();
    let r = Robot::from_urdf_str_with(&mesh, "e.urdf", &cfg).unwrap();
    assert_eq!(r, load("robot_large.urdf"));
}

/// A link fixed to another is merged into it: masses add, the CoM is their
/// mean, and the inertia about it follows the parallel-axis theorem.
#[test]
fn a_fixed_link_is_merged_by_the_parallel_axis_theorem() {
    let base = capstep_model::robot::DEFAULT_URDF;
    let head = r#"<joint name="neck" type="fixed"><parent link="trunk"/><child link="head"/>
      <origin xyz="0 0 0.4" rpy="0 0 0"/></joint>
      <link name="head"><inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
    </robot>"#;
    let with_head = base.replacen("</robot>", head, 1);
    let r = Robot::from_urdf_str(&with_head, "head.urdf").unwrap();
    let t0 = Robot::builtin().trunk().clone();
    let t = r.trunk();
    assert!((t.mass - (t0.mass + 1.0)).abs() < 1e-12);
    // Trunk CoM 0.16 (7.7 kg), head CoM 0.45 (1 kg).
    let z = (7.7 * 0.16 + 0.45) / 8.7;
    assert!((t.com.z - z).abs() < 1e-12, "{}", t.com.z);
    let (d0, d1) = (0.16 - z, 0.45 - z);
    let ixx = t0.inertia[(0, 0)] + 7.7 * d0 * d0 + 0.001 + 1.0 * d1 * d1;
    assert!((t.inertia[(0, 0)] - ixx).abs() < 1e-12);
    assert!((t.inertia[(2, 2)] - (t0.inertia[(2, 2)] + 0.001)).abs() < 1e-12);
    // A moving joint outside the legs is refused by name.
    let arm = with_head.replacen(
        r#"name="neck" type="fixed""#,
        r#"name="neck" type="revolute""#,
        1,
    );
    match Robot::from_urdf_str(&arm, "arm.urdf") {
        Err(e) => assert!(e.to_string().contains("neck"), "{e}"),
        Ok(_) => panic!("a moving neck was accepted"),
    }
}

/// A continuous leg joint needs its limits from the robot config; a `[legs]`
/// mapping names the joints instead of the axis search, with the same result.
#[test]
fn the_robot_config_gives_continuous_limits_and_names_the_legs() {
    let base = text("robot_small.urdf");
    let cont = base.replacen(
        "name=\"left_hip_yaw\" type=\"revolute\"",
        "name=\"left_hip_yaw\" type=\"continuous\"",
        1,
    );
    assert_ne!(cont, base);
    match Robot::from_urdf_str(&cont, "c.urdf") {
        Err(e) => assert!(e.to_string().contains("[limits.left_hip_yaw]"), "{e}"),
        Ok(_) => panic!("a continuous joint without limits was accepted"),
    }
    let small = load("robot_small.urdf");
    let l = small.leg(Side::Left).joints[0].limit;
    let cfg = RobotConfig::parse(
        "r.toml",
        &format!(
            "[limits.left_hip_yaw]\nlower = {}\nupper = {}\neffort = {}\nvelocity = {}\n",
            l.lower, l.upper, l.effort, l.velocity
        ),
    )
    .unwrap();
    assert_eq!(
        Robot::from_urdf_str_with(&cont, "c.urdf", &cfg).unwrap(),
        small
    );
    let names = |s: Side| {
        small
            .leg(s)
            .joints
            .iter()
            .map(|j| format!("\"{}\"", j.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let legs = format!(
        "[legs]\nleft = [{}]\nright = [{}]\n",
        names(Side::Left),
        names(Side::Right)
    );
    let cfg = RobotConfig::parse("r.toml", &legs).unwrap();
    assert_eq!(
        Robot::from_urdf_str_with(&base, "s.urdf", &cfg).unwrap(),
        small
    );
    // A mapping naming a joint that is not there is refused by name.
    let bad = RobotConfig::parse("r.toml", &legs.replacen("left_knee", "left_kne", 1)).unwrap();
    match Robot::from_urdf_str_with(&base, "s.urdf", &bad) {
        Err(e) => assert!(e.to_string().contains("left_kne"), "{e}"),
        Ok(_) => panic!("a missing joint was accepted"),
    }
}

//! `capstep robot` on each shipped robot description: the derived figures
//! against hand-computed ones (the CoM height from the masses, the ZMP bounds
//! from the foot box), and exit 2 with the element named on unusable files.

mod common;

use std::process::Command;

use serde_json::Value;

use common::EXE;

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../model");

fn profile(urdf: &str) -> Value {
    let o = Command::new(EXE)
        .args(["robot", "--json", &format!("{MODEL}/{urdf}")])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// The standing CoM height of the builtin layout by hand: hip pitch −0.3,
/// knee 0.6, ankle pitch −0.3 put the thigh 0.3 rad forward of vertical and
/// the shank 0.3 rad back, so each hangs l·cos 0.3 and its CoM halfway down
/// it; the trunk's CoM is `trunk_z` above the hips, the four small joint
/// links sit at the hip and the ankle, the foot's CoM `foot_z` below the
/// ankle, and the sole `ankle` below it.
#[allow(clippy::too_many_arguments)]
fn com_height(
    l: f64,
    ankle: f64,
    trunk: (f64, f64),
    small_hip: f64,
    thigh: f64,
    shank: f64,
    small_ankle: f64,
    foot: (f64, f64),
) -> f64 {
    let c = 0.3f64.cos();
    let hip_z = 2.0 * l * c + ankle;
    let leg = [
        (small_hip, hip_z),
        (thigh, hip_z - 0.5 * l * c),
        (shank, hip_z - 1.5 * l * c),
        (small_ankle, ankle),
        (foot.0, ankle - foot.1),
    ];
    let m_leg: f64 = leg.iter().map(|p| p.0).sum();
    let moment: f64 =
        leg.iter().map(|p| p.0 * p.1).sum::<f64>() * 2.0 + trunk.0 * (hip_z + trunk.1);
    moment / (2.0 * m_leg + trunk.0)
}

#[test]
fn the_derived_figures_are_the_hand_computed_ones() {
    // model/robot.urdf's header: thigh = shank = 0.28, ankle 0.05 above the
    // sole, trunk 7.7 kg with its CoM 0.16 above the hips, per leg hip links
    // 0.1 + 0.1, thigh 1.3, shank 0.9, ankle link 0.1, foot 0.4 (CoM 0.035
    // below the ankle), foot box 0.20 × 0.10.
    let p = profile("robot.urdf");
    let h = com_height(0.28, 0.05, (7.7, 0.16), 0.2, 1.3, 0.9, 0.1, (0.4, 0.035));
    assert!(
        (f(&p["com_height"]) - h).abs() < 1e-9,
        "{} vs {h}",
        p["com_height"]
    );
    assert!((f(&p["C"]) - (9.81 / h).sqrt()).abs() < 1e-9);
    assert!((f(&p["zmp_y"][1]) - 0.7 * 0.05).abs() < 1e-12);
    assert!((f(&p["zmp_x"][0]) + 0.5 * 0.10).abs() < 1e-12);
    assert!((f(&p["mass"]) - 13.5).abs() < 1e-9);
    for (urdf, mass, h, foot) in [
        // The generator's own FK (scripts/robots/make_robots.py) found these.
        ("robot_small.urdf", 4.0, 0.3000, [0.1056, 0.0528]),
        ("robot_large.urdf", 40.0, 0.9001, [0.333, 0.1665]),
    ] {
        let p = profile(urdf);
        assert!((f(&p["mass"]) - mass).abs() < 1e-6, "{urdf}: {}", p["mass"]);
        assert!(
            (f(&p["com_height"]) - h).abs() < 1e-4,
            "{urdf}: {}",
            p["com_height"]
        );
        assert!((f(&p["foot"][0]) - foot[0]).abs() < 1e-12, "{urdf}");
        assert!(
            (f(&p["zmp_y"][0]) + 0.7 * foot[1] / 2.0).abs() < 1e-12,
            "{urdf}"
        );
        let rt = &p["ik_round_trip"];
        assert_eq!(rt["refused"], 0, "{urdf}: {rt}");
        assert!(f(&rt["worst"]) < 1e-9, "{urdf}: {rt}");
    }
    assert_eq!(profile("robot_large.urdf")["spherical_hip"], false);
}

#[test]
fn an_unusable_description_exits_2_naming_the_element() {
    let d = common::dir("robot");
    let large = std::fs::read_to_string(format!("{MODEL}/robot_large.urdf")).unwrap();
    let cases = [
        (
            "five.urdf",
            large.replacen(
                "name=\"l_ankle_x\" type=\"revolute\"",
                "name=\"l_ankle_x\" type=\"fixed\"",
                1,
            ),
            "l_hip_z",
        ),
        (
            "half.urdf",
            large[..large.len() / 2].to_owned(),
            "half.urdf",
        ),
    ];
    for (name, text, key) in cases {
        let path = d.join(name);
        std::fs::write(&path, text).unwrap();
        let o = Command::new(EXE).arg("robot").arg(&path).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(key) && err.contains(name), "{name}: {err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

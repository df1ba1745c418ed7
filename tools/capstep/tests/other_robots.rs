//! `capstep launch --robot URDF` walks the two other shipped robots in
//! lockstep with the launch file retargeted to them (tools/launch/src/robot.rs):
//! the 4 kg robot through a short walk with the scaled lateral push, the 40 kg
//! one (offset hips, sole links, other names) through the same walk without
//! it. Each is held to the gait issue's undisturbed targets and to velocity
//! tracking within 20 %, and the large robot's log replays bit for bit.

mod common;

use std::process::{Command, Stdio};

use serde_json::Value;

use common::EXE;

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// The run's report, and the verdicts of `replay --verify` of the estimator
/// and motion on its log (the log carries the robot's URDF).
fn run(robot: &str, scenario: &str) -> (Value, Vec<String>) {
    let d = common::dir(&format!("robot-{robot}"));
    let rep = d.join("report.json");
    let log = d.join("run.mcap");
    let o = Command::new(EXE)
        .current_dir(&d)
        .args(["launch", "--lockstep", "--robot"])
        .arg(format!("{REPO}/model/robot_{robot}.urdf"))
        .arg("--scenario")
        .arg(format!("{REPO}/scenarios/robots/{scenario}.toml"))
        .args([
            "--instance",
            &format!("robots-{robot}-{}", std::process::id()),
        ])
        .arg("--report")
        .arg(&rep)
        .arg("--log")
        .arg(&log)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{robot}: {err}");
    assert!(err.contains(&format!("robot capstep_{robot}")), "{err}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    let verdicts = ["estimator", "motion"]
        .map(|layer| {
            let o = Command::new(EXE)
                .arg("replay")
                .arg(&log)
                .args(["--verify", layer])
                .output()
                .unwrap();
            assert_eq!(
                o.status.code(),
                Some(0),
                "{layer}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
        })
        .to_vec();
    let _ = std::fs::remove_dir_all(&d);
    (r, verdicts)
}

/// The gait targets of the paper's-gait issue on every segment, and the
/// achieved velocity within 20 % of the command (or 0.02·√λ m/s of it when
/// it is zero).
fn assert_gait(r: &Value, zmp_bounds: [f64; 2], vx: f64) {
    assert_eq!(r["fell"], false, "{r}");
    for g in r["gait"].as_array().unwrap() {
        let z = &g["zmp_abs_mean"];
        assert!(z[0].as_f64().unwrap() <= 0.15 * zmp_bounds[0], "{g}");
        assert!(z[1].as_f64().unwrap() <= 0.15 * zmp_bounds[1], "{g}");
        assert!(g["zmp_at_bound"][1].as_f64().unwrap() <= 0.02, "{g}");
        assert!(
            g["touchdown_error_ms"]["p95"].as_f64().unwrap() <= 10.0,
            "{g}"
        );
        assert!(
            g["early_contacts"].as_u64().unwrap() * 20 <= g["exchanges"].as_u64().unwrap(),
            "{g}"
        );
    }
    let v = r["velocity"].as_array().unwrap();
    let fwd = v.last().unwrap();
    let got = fwd["achieved"][0].as_f64().unwrap();
    assert!(
        (got - vx).abs() <= 0.2 * vx,
        "forward {got} for {vx}: {fwd}"
    );
}

#[test]
fn the_small_robot_walks_and_recovers_from_the_scaled_push() {
    let (r, _) = run("small", "small-walk-push");
    // `capstep robot model/robot_small.urdf`: ZMP x [-0.0264, 0.0370], y ±0.0185.
    assert_gait(&r, [0.0370, 0.0185], 0.147);
    let pushes = r["pushes"].as_array().unwrap();
    assert_eq!(pushes.len(), 1);
    assert_eq!(pushes[0]["recovered"], true, "{}", pushes[0]);
}

#[test]
fn the_large_offset_hip_robot_walks() {
    let (r, verdicts) = run("large", "large-walk");
    // Replayed on the robot of the log's URDF, bit for bit.
    for v in verdicts {
        assert!(v.contains("identical"), "{v}");
    }
    // `capstep robot model/robot_large.urdf`: ZMP x [-0.0833, 0.1166], y ±0.0583.
    assert_gait(&r, [0.1166, 0.0583], 0.2546);
    assert!(r["footsteps"].as_array().unwrap().len() >= 12, "{r}");
}

/// `capstep launch --lockstep --robot URDF [--robot-config F]` of the large
/// robot's short walk, logged: the exit code, stderr and the report, and the
/// verdict of `replay --verify motion` on the log (when it ran).
fn launch_large(
    tag: &str,
    urdf: &std::path::Path,
    config: Option<&std::path::Path>,
) -> (i32, String, Value) {
    let d = common::dir(&format!("robot-{tag}"));
    let rep = d.join("report.json");
    let log = d.join("run.mcap");
    let mut c = Command::new(EXE);
    c.current_dir(&d)
        .args(["launch", "--lockstep", "--robot"])
        .arg(urdf)
        .arg("--scenario")
        .arg(format!("{REPO}/scenarios/robots/large-walk.toml"))
        .args([
            "--instance",
            &format!("robots-{tag}-{}", std::process::id()),
        ])
        .arg("--report")
        .arg(&rep)
        .arg("--log")
        .arg(&log)
        .stdin(Stdio::null());
    if let Some(f) = config {
        c.arg("--robot-config").arg(f);
    }
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let r = std::fs::read_to_string(&rep)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let verdict = if log.exists() && o.status.success() {
        let v = Command::new(EXE)
            .arg("replay")
            .arg(&log)
            .args(["--verify", "motion"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&v.stdout).into_owned() + &String::from_utf8_lossy(&v.stderr)
    } else {
        String::new()
    };
    let _ = std::fs::remove_dir_all(&d);
    (o.status.code().unwrap_or(-1), err + &verdict, r)
}

/// A URDF as published: every collision shape a mesh that capstep does not
/// read (a `package://` path), the feet's boxes given by a robot config. The
/// simulator warns and stands boxes in (the config's for the feet, boxes of
/// the links' inertia elsewhere), every process loads the robot with the
/// config, and the run is the shipped large robot's, footstep for footstep:
/// only the soles touch the ground. The log carries the config beside the
/// URDF, and replays bit for bit.
#[test]
fn a_robot_with_collision_meshes_and_a_foot_box_in_its_config_walks_as_with_boxes() {
    let d = common::dir("robot-meshes-files");
    let base = std::fs::read_to_string(format!("{REPO}/model/robot_large.urdf")).unwrap();
    let mut meshed = String::new();
    let mut rest = base.as_str();
    let mut n = 0;
    while let Some(c) = rest.find("<collision>") {
        let i = c + rest[c..].find("<geometry>").unwrap();
        let j = i + rest[i..].find("</geometry>").unwrap() + "</geometry>".len();
        meshed.push_str(&rest[..i]);
        meshed.push_str(&format!(
            "<geometry><mesh filename=\"package://large/meshes/part{n}.stl\"/></geometry>"
        ));
        rest = &rest[j..];
        n += 1;
    }
    meshed.push_str(rest);
    // The trunk, two thighs, two shanks and two feet.
    assert_eq!(n, 7, "{meshed}");
    let urdf = d.join("large_meshes.urdf");
    std::fs::write(&urdf, &meshed).unwrap();
    let config = d.join("large.toml");
    std::fs::write(
        &config,
        "[foot]\nsize = [0.333, 0.1665, 0.05]\ncentre = [0.0333, 0.0, -0.0583]\n",
    )
    .unwrap();
    // Without the config the feet have no sole: refused, the foot named.
    let (code, err, _) = launch_large("meshes-noconfig", &urdf, None);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("l_foot_link") || err.contains("r_foot_link"),
        "{err}"
    );
    let (code, err, r) = launch_large("meshes", &urdf, Some(&config));
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("collision mesh") && err.contains("fitted to the link's inertia"),
        "{err}"
    );
    assert!(err.contains("the robot config's [foot]"), "{err}");
    assert!(err.contains("identical"), "replay --verify motion: {err}");
    let (code, err, plain) = launch_large(
        "boxes",
        std::path::Path::new(&format!("{REPO}/model/robot_large.urdf")),
        None,
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(r["fell"], false, "{r}");
    assert!(r["footsteps"].as_array().unwrap().len() >= 12, "{r}");
    assert_eq!(r["footsteps"], plain["footsteps"]);
    let _ = std::fs::remove_dir_all(&d);
}

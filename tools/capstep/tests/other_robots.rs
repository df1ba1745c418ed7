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

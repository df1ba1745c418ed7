//! `capstep launch --robot URDF` walks the two other shipped robots in
//! lockstep with the launch file retargeted to them (tools/launch/src/robot.rs):
//! the 4 kg robot and the 40 kg one (offset hips, sole links, other names),
//! each through a short walk with paper-fig5's lateral push scaled to it.
//! Each is held to the gait issue's undisturbed targets, to velocity
//! tracking within 20 % and to the URDF issue's lateral recovery (≤ 2 steps
//! by the paper's criterion), and the large robot's log replays bit for bit.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};

use serde_json::Value;

use common::EXE;

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// `capstep launch --lockstep --robot URDF [--robot-config F]` on
/// `scenarios/robots/<scenario>.toml`, logged, in the scratch directory `d`:
/// the exit code, stderr, and the report (`Null` without one).
fn launch(
    d: &Path,
    tag: &str,
    urdf: &Path,
    config: Option<&Path>,
    scenario: &str,
) -> (Option<i32>, String, Value) {
    let rep = d.join("report.json");
    let mut c = Command::new(EXE);
    c.current_dir(d)
        .args(["launch", "--lockstep", "--robot"])
        .arg(urdf)
        .arg("--scenario")
        .arg(format!("{REPO}/scenarios/robots/{scenario}.toml"))
        .args([
            "--instance",
            &format!("robots-{tag}-{}", std::process::id()),
        ])
        .arg("--report")
        .arg(&rep)
        .arg("--log")
        .arg(d.join("run.mcap"))
        .stdin(Stdio::null());
    if let Some(f) = config {
        c.arg("--robot-config").arg(f);
    }
    let o = c.output().unwrap();
    let r = std::fs::read_to_string(&rep)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        r,
    )
}

/// `replay --verify layer` of the log `launch` wrote in `d`: asserts exit 0,
/// and returns its output.
fn verify(d: &Path, layer: &str) -> String {
    let o = Command::new(EXE)
        .arg("replay")
        .arg(d.join("run.mcap"))
        .args(["--verify", layer])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{layer}: {out}");
    out
}

/// The run's report, and the verdicts of `replay --verify` of the estimator
/// and motion on its log (the log carries the robot's URDF).
fn run(robot: &str, scenario: &str) -> (Value, Vec<String>) {
    let d = common::dir(&format!("robot-{robot}"));
    let urdf = format!("{REPO}/model/robot_{robot}.urdf");
    let (code, err, r) = launch(&d, robot, Path::new(&urdf), None, scenario);
    assert_eq!(code, Some(0), "{robot}: {err}");
    assert!(err.contains(&format!("robot capstep_{robot}")), "{err}");
    let verdicts = ["estimator", "motion"]
        .map(|layer| verify(&d, layer))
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
    assert_recovered_in_two(&r);
}

/// The one lateral push recovered (the report's grade), and in ≤ 2 steps by
/// the paper's criterion (the CoM's oscillation amplitude back).
fn assert_recovered_in_two(r: &Value) {
    let pushes = r["pushes"].as_array().unwrap();
    assert_eq!(pushes.len(), 1);
    assert_eq!(pushes[0]["recovered"], true, "{}", pushes[0]);
    let steps = pushes[0]["amplitude_steps_to_recover"].as_u64();
    assert!(steps.is_some_and(|n| n <= 2), "{}", pushes[0]);
}

#[test]
fn the_large_offset_hip_robot_walks_and_recovers_from_the_scaled_push() {
    let (r, verdicts) = run("large", "large-walk-push");
    // Replayed on the robot of the log's URDF, bit for bit.
    for v in verdicts {
        assert!(v.contains("identical"), "{v}");
    }
    // `capstep robot model/robot_large.urdf`: ZMP x [-0.0833, 0.1166], y ±0.0583.
    assert_gait(&r, [0.1166, 0.0583], 0.2546);
    assert_recovered_in_two(&r);
    assert!(r["footsteps"].as_array().unwrap().len() >= 12, "{r}");
}

/// The large robot's short walk (`launch`): the exit code, stderr, the
/// report, and the output of `replay --verify motion` when it ran.
fn launch_large(
    tag: &str,
    urdf: &Path,
    config: Option<&Path>,
) -> (Option<i32>, String, Value, String) {
    let d = common::dir(&format!("robot-{tag}"));
    let (code, err, r) = launch(&d, tag, urdf, config, "large-walk");
    let verdict = if code == Some(0) {
        verify(&d, "motion")
    } else {
        String::new()
    };
    let _ = std::fs::remove_dir_all(&d);
    (code, err, r, verdict)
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
    let (code, err, _, _) = launch_large("meshes-noconfig", &urdf, None);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("l_foot_link") || err.contains("r_foot_link"),
        "{err}"
    );
    let (code, err, r, verdict) = launch_large("meshes", &urdf, Some(&config));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("collision mesh") && err.contains("fitted to the link's inertia"),
        "{err}"
    );
    assert!(err.contains("the robot config's [foot]"), "{err}");
    assert!(
        verdict.contains("identical"),
        "replay --verify motion: {verdict}"
    );
    let plain_urdf = format!("{REPO}/model/robot_large.urdf");
    let (code, err, plain, _) = launch_large("boxes", Path::new(&plain_urdf), None);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(r["fell"], false, "{r}");
    assert!(r["footsteps"].as_array().unwrap().len() >= 12, "{r}");
    assert_eq!(r["footsteps"], plain["footsteps"]);
    let _ = std::fs::remove_dir_all(&d);
}

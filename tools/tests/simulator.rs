//! `capstep node simulator` as a real process: a held run with pushes and its
//! JSON report, and bad scenario files rejected with exit code 2 naming
//! file:line:key.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_capstep");

/// A fresh directory for one test.
fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("capstep-sim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn simulator(args: &[&str]) -> Output {
    Command::new(EXE)
        .args(["node", "simulator"])
        .args(args)
        .output()
        .expect("run capstep node simulator")
}

#[test]
fn held_run_with_pushes_writes_a_truthful_report() {
    let d = dir("hold");
    let scenario = d.join("pushes.toml");
    std::fs::write(
        &scenario,
        "duration = 20.0\n\
         [[push]]\nat = 1.0\nimpulse = [1.0, 0.0, 0.0]\n\
         [[push]]\nat = 2.5\nimpulse = [0.0, -1.0, 0.0]\n\
         [[push]]\nat = 4.0\nimpulse = [-0.7071, 0.7071, 0.0]\n",
    )
    .unwrap();
    let report = d.join("report.json");
    let instance = format!("simtest-hold-{}", std::process::id());
    let out = simulator(&[
        "--hold",
        "--duration",
        "5",
        "--instance",
        &instance,
        "--scenario",
        scenario.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["fell"], Value::Bool(false));
    assert_eq!(r["fall_time"], Value::Null);
    assert_eq!(r["cycles"], 500, "5 s at 100 Hz");
    assert!((r["sim_time"].as_f64().unwrap() - 5.0).abs() < 1e-9);
    assert_eq!(r["missed_deadlines"], 0);
    assert_eq!(r["stopped_by"], "duration");
    assert!(r["wall_time"].as_f64().unwrap() > 0.0);
    assert!(
        r["trunk_drift"].as_f64().unwrap() < 0.05,
        "drift {}",
        r["trunk_drift"]
    );
    let pushes = r["pushes"].as_array().unwrap();
    let want = [
        (1.0, [1.0, 0.0, 0.0]),
        (2.5, [0.0, -1.0, 0.0]),
        (4.0, [-0.7071, 0.7071, 0.0]),
    ];
    assert_eq!(pushes.len(), want.len());
    for (p, (at, j)) in pushes.iter().zip(want) {
        assert!((p["at"].as_f64().unwrap() - at).abs() < 1e-9, "{p}");
        let dp: Vec<f64> = p["momentum_change"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let err = (0..3).map(|a| (dp[a] - j[a]).powi(2)).sum::<f64>().sqrt();
        let norm = (0..3).map(|a| j[a] * j[a]).sum::<f64>().sqrt();
        assert!(
            err < 0.01 * norm,
            "push at {at}: momentum change {dp:?} vs impulse {j:?}"
        );
    }
}

#[test]
fn bad_scenario_files_exit_2_naming_file_line_key() {
    let d = dir("bad");
    let cases = [
        (
            "impulse.toml",
            "duration = 10\n\n[[push]]\nat = 1\n\n\nimpulse = [1, 2]\n",
            7,
            "impulse",
        ),
        ("unknown.toml", "duration = 10\nspeed = 3\n", 2, "speed"),
        (
            "late.toml",
            "duration = 10\n[[push]]\nat = 12\nimpulse = [1, 0, 0]\n",
            3,
            "at",
        ),
        ("type.toml", "duration = \"long\"\n", 1, "duration"),
    ];
    for (name, text, line, key) in cases {
        let f = d.join(name);
        std::fs::write(&f, text).unwrap();
        let out = simulator(&["--hold", "--scenario", f.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        let want = format!("{}:{line}: key '{key}'", f.display());
        assert!(
            stderr.contains(&want),
            "{name}: expected '{want}' in stderr: {stderr}"
        );
    }
    // A missing file is bad input too.
    let out = simulator(&["--hold", "--scenario", "/nonexistent/scenario.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/scenario.toml"));
}

#[test]
fn committed_scenarios_parse() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    for name in ["stand.toml", "hold-pushes.toml"] {
        let s = capstep_interfaces::scenario::Scenario::load(&root.join(name)).unwrap();
        assert!(s.duration > 0.0);
    }
}

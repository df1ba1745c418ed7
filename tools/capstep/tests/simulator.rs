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
         [[push]]\nat = 4.0\nimpulse = [-0.6, 0.8, 0.0]\n",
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
        (4.0, [-0.6, 0.8, 0.0]),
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
fn a_limp_robot_falls_and_the_run_exits_1() {
    let d = dir("limp");
    let report = d.join("report.json");
    let instance = format!("simtest-limp-{}", std::process::id());
    let out = simulator(&[
        "--hold",
        "--duration",
        "3",
        "--instance",
        &instance,
        "--params-json",
        r#"{"kp": 0.0, "kd": 0.0}"#,
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["fell"], Value::Bool(true));
    let t = r["fall_time"].as_f64().expect("fall_time is a number");
    assert!(t > 0.0 && t < 3.0, "fall_time {t}");
    // Unknown parameters are bad input.
    let out = simulator(&["--hold", "--params-json", r#"{"kq": 1}"#]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("kq"));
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
fn two_processes_with_the_same_inputs_agree_bit_for_bit() {
    let d = dir("determinism");
    let scenario = d.join("push.toml");
    std::fs::write(
        &scenario,
        "duration = 3.0\n[[push]]\nat = 0.5\nimpulse = [0.4, -0.8, 0.1]\n",
    )
    .unwrap();
    let runs: Vec<Value> = (0..2)
        .map(|i| {
            let report = d.join(format!("report{i}.json"));
            let instance = format!("simtest-det{i}-{}", std::process::id());
            let out = simulator(&[
                "--hold",
                "--instance",
                &instance,
                "--scenario",
                scenario.to_str().unwrap(),
                "--report",
                report.to_str().unwrap(),
            ]);
            assert_eq!(out.status.code(), Some(0));
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap()
        })
        .collect();
    // serde_json prints floats in their shortest round-trip form: equal text, equal bits.
    for key in ["pushes", "trunk_drift", "cycles", "fell"] {
        assert_eq!(runs[0][key].to_string(), runs[1][key].to_string(), "{key}");
    }
}

#[test]
fn sigterm_stops_cleanly_and_writes_the_report() {
    let d = dir("sigterm");
    let report = d.join("report.json");
    let instance = format!("simtest-term-{}", std::process::id());
    let mut child = Command::new(EXE)
        .args([
            "node",
            "simulator",
            "--hold",
            "--realtime",
            "--instance",
            &instance,
        ])
        .args(["--report", report.to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn the simulator");
    // Signal only once it has said it is ready (its signal handling is installed by then).
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if line.contains("simulator ready") {
                let _ = tx.send(());
            }
        }
    });
    rx.recv_timeout(std::time::Duration::from_secs(30))
        .expect("simulator ready");
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["stopped_by"], "signal");
    assert_eq!(r["fell"], Value::Bool(false));
    // Realtime: about 1 s of sim time went by before the signal.
    let t = r["sim_time"].as_f64().unwrap();
    assert!(t > 0.5 && t < 5.0, "sim_time {t}");
}

#[test]
fn committed_scenarios_parse() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    for name in ["stand.toml", "hold-pushes.toml"] {
        let s = capstep_interfaces::scenario::Scenario::load(&root.join(name)).unwrap();
        assert!(s.duration > 0.0);
    }
}

//! `capstep bench`: short real runs of the process pipeline (realtime, and
//! lockstep `--speed`),
//! checking the JSON it prints (fields present, values consistent with the
//! run; no absolute timing thresholds: the machine is shared).

use std::process::Command;

mod common;

use common::EXE;

#[test]
fn realtime_bench_prints_latency_missed_deadlines_and_cpu_per_process() {
    let instance = format!("test-bench-{}", std::process::id());
    let out = Command::new(EXE)
        .args(["bench", "--rate", "200", "--duration", "2", "--json"])
        .args(["--instance", &instance])
        .output()
        .expect("run capstep bench");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}):\n{}",
            String::from_utf8_lossy(&out.stdout)
        )
    });
    assert_eq!(j["rate_hz"], 200.0);
    assert_eq!(j["duration_s"], 2.0);
    // physics = the smallest whole multiple of 200 Hz that is >= 1000 Hz.
    assert_eq!(j["physics_hz"], 1000.0);
    // 2 s at 200 Hz: 400 cycles, each either measured or missed.
    assert_eq!(j["cycles"], 400);
    let missed = j["missed_deadlines"].as_u64().expect("missed_deadlines");
    let l = &j["latency_us"];
    let samples = l["samples"].as_u64().expect("samples");
    assert_eq!(samples + missed, 400, "{j}");
    let p = |k: &str| {
        l[k].as_f64()
            .unwrap_or_else(|| panic!("latency_us.{k}: {j}"))
    };
    // Percentiles are ordered and positive; a late target still arrives
    // within the next period at most: max < 2 periods (10 ms).
    assert!(0.0 < p("p50"), "{j}");
    assert!(
        p("p50") <= p("p99") && p("p99") <= p("p999") && p("p999") <= p("max"),
        "{j}"
    );
    assert!(p("max") < 10_000.0, "{j}");
    // Every process of the pipeline has a CPU figure between 0 and 100 %
    // of one core; the simulator, which steps the physics, uses some.
    let cpu = j["cpu"].as_object().expect("cpu");
    for name in ["simulator", "estimator", "balance", "motion"] {
        let c = cpu.get(name).and_then(|v| v.as_f64());
        assert!(
            c.is_some_and(|c| (0.0..=100.0).contains(&c)),
            "cpu.{name}: {j}"
        );
    }
    assert!(cpu["simulator"].as_f64().unwrap() > 0.0, "{j}");
    assert_eq!(j["fell"], false, "{j}");
}

/// `capstep bench --physics`, briefly: rapier and MuJoCo (the pinned Python
/// peer, `scripts/physics-peer/requirements.txt`) on the same held robot
/// under the same push. No timing thresholds; the physics must agree.
#[test]
fn physics_bench_steps_the_same_robot_in_rapier_and_mujoco() {
    let req = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scripts/physics-peer/requirements.txt"
    );
    assert!(
        common::python_packages("import mujoco, numpy", req),
        "the physics bench needs python3 with {req} (python3 -m pip install -r {req})"
    );
    let out = Command::new(EXE)
        .args(["bench", "--physics", "--repeat", "1", "--steps", "300"])
        .args(["--push", "0,1,0", "--json"])
        .output()
        .expect("run capstep bench --physics");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    for engine in ["rapier", "mujoco"] {
        let e = &j[engine];
        let s = &e["step_us"];
        assert!(
            f(&s["p50"]) > 0.0 && f(&s["p50"]) <= f(&s["p99"]),
            "{engine}: {e}"
        );
        assert!(f(&e["speed"]) > 0.0);
        // The kick delivers J: momentum conservation to 1 %.
        let dp = &e["push"]["momentum_change"];
        assert!((f(&dp[1]) - 1.0).abs() < 0.01, "{engine}: Δp {dp}");
        assert!(f(&dp[0]).abs() < 0.01 && f(&dp[2]).abs() < 0.01);
        assert_eq!(e["push"]["fell"], false, "{engine}");
        // 0.5 s every 10 ms, from the push.
        assert_eq!(e["push"]["trajectory"].as_array().map(Vec::len), Some(51));
    }
    // The same robot: its first swing after the push (set by the momentum,
    // the masses and the servos) within 25 % (BENCHMARKS.md, "Simulator").
    let peak = f(&j["rapier_peak_along_push"]);
    assert!(peak > 0.001, "the push moved the CoM by {peak} m");
    assert!(f(&j["peak_rel_diff"]) < 0.25, "{j}");
    assert!(
        (f(&j["step_ratio"])
            - f(&j["rapier"]["step_us"]["p50"]) / f(&j["mujoco"]["step_us"]["p50"]))
        .abs()
            < 1e-9
    );
}

/// `capstep bench --speed`, one short run of each kind: the logged and the
/// unlogged pipeline in lockstep, each on a leased CPU, and the bare
/// simulator. The figures must be those of complete runs; no timing
/// thresholds.
#[test]
fn speed_bench_reports_complete_runs_on_leased_cpus() {
    let instance = format!("test-speed-{}", std::process::id());
    let out = Command::new(EXE)
        .args(["bench", "--speed", "--duration", "1", "--repeat", "1"])
        .args(["--json", "--instance", &instance])
        .output()
        .expect("run capstep bench --speed");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(
        (&j["pinned"], &j["placement"]),
        (&false.into(), &"leased".into()),
        "{j}"
    );
    // 1 s at 200 Hz in each run.
    for run in ["pipeline", "unlogged", "bare"] {
        assert_eq!(j[run]["cycles"], 200, "{run}: {j}");
        let share = j[run]["step_s"].as_f64().unwrap() / j[run]["wall_s"].as_f64().unwrap();
        assert!(share > 0.0 && share <= 1.0, "{run}: {j}");
    }
    let ratio = j["ratio"].as_f64().unwrap();
    let (pipe, bare) = (
        j["pipeline"]["sim_speed"].as_f64().unwrap(),
        j["bare"]["sim_speed"].as_f64().unwrap(),
    );
    assert!((ratio - pipe / bare).abs() < 1e-9 && ratio > 0.0, "{j}");
    assert_eq!(j["log_dropped"], 0, "{j}");
    assert!(j["log_bytes_per_sim_s"][0].as_f64().unwrap() > 0.0, "{j}");
}

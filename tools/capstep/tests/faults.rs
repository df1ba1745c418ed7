//! Faults during a lockstep walk with pushes: each layer (motion, estimator,
//! balance) is killed with SIGKILL in turn; the launcher reports which one
//! and how it died, restarts it (restart = "on-failure"; motion's standby
//! takes its place), the run goes on to its end without hanging or missing
//! a cycle, the report lists every restart, and the log marks each gap with
//! the launcher's events.

mod common;

use std::time::Duration;

use serde_json::Value;

/// The current process `name` of the run, if there is one.
fn find_current<'a>(s: &'a Value, name: &str) -> Option<&'a Value> {
    s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name && p["current"] == true)
}

/// The current process `name` of the run: (pid, restarts).
fn current(s: &Value, name: &str) -> (u64, u64) {
    find_current(s, name)
        .map(|p| (p["pid"].as_u64().unwrap(), p["restarts"].as_u64().unwrap()))
        .unwrap_or_else(|| panic!("no current {name}: {s}"))
}

/// The pid of motion's current standby, if one runs.
fn standby_pid(s: &Value) -> Option<u64> {
    find_current(s, "motion-standby").and_then(|p| p["pid"].as_u64())
}

/// A lockstep walk with pushes (swap-pushes.toml, 20 s) with the shipped
/// launch file, which restarts the three layers on failure and keeps a
/// standby of motion.
struct Walk {
    dir: std::path::PathBuf,
    inst: String,
    log: std::path::PathBuf,
    report: std::path::PathBuf,
    launcher: std::process::Child,
}

fn start_walk(tag: &str) -> Walk {
    let dir = common::dir(tag);
    let inst = format!("{tag}-{}", std::process::id());
    let (log, report) = (dir.join("run.mcap"), dir.join("report.json"));
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/swap-pushes.toml"
    );
    let launch_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml");
    let launcher = common::spawn_lockstep_launch(
        Some(std::path::Path::new(launch_file)),
        &inst,
        scenario,
        &log,
        &report,
    );
    Walk {
        dir,
        inst,
        log,
        report,
        launcher,
    }
}

#[test]
fn each_layer_killed_in_turn_is_restarted_and_the_run_goes_on() {
    let Walk {
        dir: d,
        inst,
        log,
        report: rep,
        launcher,
    } = start_walk("faults");
    let mut killed = Vec::new();
    // Each kill 1 s after a push of swap-pushes.toml (3.8, 6.3, 8.8 s) and
    // 1.5 s before the next: a push while the estimator is down meets a
    // blind inner loop (issue "faults beyond a crash").
    for (layer, at) in [("motion", 2.0), ("estimator", 4.8), ("balance", 7.3)] {
        let k = common::cycles_in(at);
        let s = common::wait_status(&inst, "the run goes on", |s| {
            s["sim"]["k"].as_u64() >= Some(k)
        });
        let (pid, _) = current(&s, layer);
        // Motion's hot standby (`standby = true`) is what replaces it.
        let standby = (layer == "motion").then(|| {
            let s =
                common::wait_status(&inst, "motion's standby runs", |s| standby_pid(s).is_some());
            standby_pid(&s).unwrap()
        });
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid as i32),
            nix::sys::signal::Signal::SIGKILL,
        )
        .unwrap();
        killed.push(pid);
        let s = common::wait_status(&inst, "restarted", |s| current(s, layer).1 == 1);
        assert_ne!(current(&s, layer).0, pid);
        if let Some(standby) = standby {
            assert_eq!(current(&s, "motion").0, standby, "{s}");
            // And a new standby is started for it.
            let s = common::wait_status(&inst, "a new standby", |s| {
                standby_pid(s).is_some_and(|p| p != standby)
            });
            assert_eq!(current(&s, "motion").0, standby, "{s}");
        }
        assert!(
            s["sim"]["k"].as_u64() < Some(common::cycles_in(19.0)),
            "the run ended too soon: {s}"
        );
    }
    let out = launcher.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // The launcher names the layer and how it died.
    for (layer, pid) in ["motion", "estimator", "balance"].iter().zip(&killed) {
        let said = format!("{layer} (pid {pid}) died at sim time");
        let line = err.lines().find(|l| l.contains(&said)).expect(&said);
        assert!(line.contains("killed by signal 9 (SIGKILL)"), "{line}");
    }
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    assert_eq!(r["outcome"], "completed", "{err}");
    // Lockstep: the simulator waited for the restarted motion layer; no
    // cycle went without targets.
    let n = common::cycles_in(20.0);
    assert_eq!(r["cycles"], n);
    assert_eq!(r["missed_deadlines"], 0);
    assert_eq!(r["latency_us"]["samples"], n, "{r}");
    // A restarted motion layer takes over from the last MotionState: the
    // robot keeps walking through its restart.
    let restarts = r["restarts"].as_array().unwrap();
    let names: Vec<_> = restarts
        .iter()
        .map(|x| x["process"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["motion", "estimator", "balance"], "{r}");
    for (x, pid) in restarts.iter().zip(&killed) {
        assert_eq!(x["cause"], "killed by signal 9 (SIGKILL)");
        assert_eq!(x["old_pid"].as_u64(), Some(*pid));
        assert!(x["new_pid"].as_u64() > Some(0));
        assert!(x["at"].as_f64().unwrap() >= 2.0, "{x}");
    }
    assert_eq!(r["fell"], false, "fell after a restart: {r}");
    for x in restarts {
        let down = x["downtime_s"].as_f64().unwrap();
        if x["process"] == "motion" {
            // The standby published the cycle motion died in.
            assert_eq!(down, 0.0, "{x}");
        } else {
            assert!(down > 0.0 && down < 1.0, "{x}");
        }
    }
    // The log kept recording through the restarts, and marks each gap with
    // the launcher's events: EXITED (1) then RESTARTED (2), per layer.
    assert!(r["log"]["cycles"].as_u64() == Some(n + 1), "{r}");
    let c = common::continuity(&log);
    assert_eq!(c["gaps"], serde_json::json!([]), "{c}");
    assert_eq!(c["duplicates"], serde_json::json!([]), "{c}");
    let ev: Vec<_> = c["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["kind"].as_u64().unwrap(), e["signal"].as_i64().unwrap()))
        .collect();
    assert_eq!(ev, [(1, 9), (2, 0), (1, 9), (2, 0), (1, 9), (2, 0)], "{c}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Motion stopped by hand (SIGSTOP, as a debugger does) for 3 s, then
/// continued: the watchdog finds it stalled after its lockstep limit (1 s),
/// kills it, and its standby, which never published while it was alive,
/// takes over. The SIGCONT finds it gone; no cycle is published twice.
#[test]
fn a_stopped_motion_process_is_found_stalled_and_replaced_by_its_standby() {
    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;
    let Walk {
        dir: d,
        inst,
        log,
        report: rep,
        launcher,
    } = start_walk("stopmotion");
    let k = common::cycles_in(2.0);
    let s = common::wait_status(&inst, "the standby runs", |s| {
        s["sim"]["k"].as_u64() >= Some(k) && standby_pid(s).is_some()
    });
    let (pid, _) = current(&s, "motion");
    let standby = standby_pid(&s).unwrap();
    let motion = Pid::from_raw(pid as i32);
    kill(motion, Signal::SIGSTOP).unwrap();
    std::thread::sleep(Duration::from_millis(3000));
    // Killed and reaped by now: nothing left to continue.
    assert!(
        kill(motion, Signal::SIGCONT).is_err(),
        "pid {pid} still exists"
    );
    let out = launcher.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    assert_eq!(r["outcome"], "completed", "{err}");
    assert_eq!(r["fell"], false, "{err}");
    let restarts = r["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), 1, "{r}");
    let x = &restarts[0];
    assert_eq!(
        (x["old_pid"].as_u64(), x["new_pid"].as_u64()),
        (Some(pid), Some(standby)),
        "{x}"
    );
    assert!(x["cause"].as_str().unwrap().starts_with("stalled"), "{x}");
    let detection = x["detection_s"].as_f64().unwrap();
    assert!((1.0..2.0).contains(&detection), "{x}");
    let c = common::continuity(&log);
    assert_eq!(c["gaps"], serde_json::json!([]), "{c}");
    assert_eq!(c["duplicates"], serde_json::json!([]), "{c}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Motion's standby sleeps on the clock and polls: it adds no listener to
/// the topics the chain publishes, each of which would be one more wake-up
/// of the other CPU on the chain's critical path (BENCHMARKS.md, "Real-time
/// latency"). Counted while the shipped pipeline runs with and without it,
/// in realtime and in lockstep.
#[test]
fn the_standby_adds_no_listener_to_the_chains_topics() {
    use capstep_interfaces::bus::{Bus, InstanceName};
    use capstep_interfaces::messages::{MotionState, Sensors, StepPlan};
    let launch_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml");
    let listeners = |extra: &[&str], tag: &str| -> [usize; 3] {
        let inst = format!("{tag}-{}", std::process::id());
        let mut launcher = std::process::Command::new(common::EXE)
            .args(["launch", launch_file, "--duration", "30"])
            .args(["--instance", &inst])
            .args(extra)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let standby = !extra.contains(&"--no-standby");
        common::wait_status(&inst, "the pipeline and its standby run", |s| {
            s["sim"]["k"].as_u64() >= Some(common::cycles_in(0.5))
                && standby_pid(s).is_some() == standby
        });
        // Let a standby join (it reads a MotionState first).
        std::thread::sleep(Duration::from_millis(300));
        let bus = Bus::open(&InstanceName::new(&inst).unwrap(), "probe").unwrap();
        let counts = [
            bus.polled_subscriber::<Sensors>().unwrap().listener_count(),
            bus.polled_subscriber::<StepPlan>()
                .unwrap()
                .listener_count(),
            bus.polled_subscriber::<MotionState>()
                .unwrap()
                .listener_count(),
        ];
        let s = common::status(&inst).expect("the run answers");
        assert_eq!(standby_pid(&s).is_some(), standby, "{s}");
        drop(bus);
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(launcher.id() as i32),
            nix::sys::signal::Signal::SIGINT,
        )
        .unwrap();
        launcher.wait().unwrap();
        counts
    };
    for mode in ["--realtime", "--lockstep"] {
        let with = listeners(&[mode], "sb-on");
        let without = listeners(&[mode, "--no-standby"], "sb-off");
        assert_eq!(with, without, "{mode}: Sensors, StepPlan, MotionState");
        // Only the processes that sleep on a topic listen to it: the
        // estimator and motion to Sensors, motion to StepPlan (the
        // launcher's monitor and status line poll).
        assert_eq!(without, [2, 1, 0], "{mode}: Sensors, StepPlan, MotionState");
    }
}

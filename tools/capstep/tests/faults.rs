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

/// The shipped launch file with the estimator's restart budget set to one
/// restart within `window_s`, written into `dir`.
fn launch_file_with_one_restart_in(dir: &std::path::Path, window_s: f64) -> std::path::PathBuf {
    let text = common::shipped_launch_text();
    let (head, rest) = text.split_once("[process.estimator]\n").unwrap();
    let (section, tail) = rest.split_once("[process.estimator.params]").unwrap();
    let section = section
        .replace("max_restarts = 3 ", "max_restarts = 1 ")
        .replace(
            "restart_window_s = 60.0 ",
            &format!("restart_window_s = {window_s:?} "),
        );
    assert!(section.contains("max_restarts = 1 "), "{section}");
    assert!(section.contains(&format!("restart_window_s = {window_s:?} ")));
    let path = dir.join("launch.toml");
    std::fs::write(
        &path,
        format!("{head}[process.estimator]\n{section}[process.estimator.params]{tail}"),
    )
    .unwrap();
    path
}

/// `max_restarts` counts the restarts within `restart_window_s`: with one
/// allowed per 60 s, the estimator killed twice fails the run (a crash
/// loop); with one per 0.3 s, two kills at least 0.6 wall seconds apart
/// are both restarted and the walk goes on to its end.
#[test]
fn only_restarts_within_the_window_count_against_max_restarts() {
    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;
    for (window_s, crash_loop) in [(60.0, true), (0.3, false)] {
        let tag = if crash_loop { "window60" } else { "window03" };
        let d = common::dir(tag);
        let launch_file = launch_file_with_one_restart_in(&d, window_s);
        let inst = format!("{tag}-{}", std::process::id());
        let (log, rep) = (d.join("run.mcap"), d.join("report.json"));
        let scenario = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenarios/swap-pushes.toml"
        );
        let launcher =
            common::spawn_lockstep_launch(Some(&launch_file), &inst, scenario, &log, &rep);
        let k = common::cycles_in(2.0);
        let s = common::wait_status(&inst, "the walk runs", |s| {
            s["sim"]["k"].as_u64() >= Some(k)
        });
        let (first, _) = current(&s, "estimator");
        kill(Pid::from_raw(first as i32), Signal::SIGKILL).unwrap();
        let s = common::wait_status(&inst, "restarted", |s| current(s, "estimator").1 == 1);
        let restarted = std::time::Instant::now();
        let (second, _) = current(&s, "estimator");
        assert_ne!(second, first);
        // 1 s after the push at 3.8 s, as the test above kills it; and
        // further apart than the short window, well within the long one.
        let k = common::cycles_in(4.8);
        common::wait_status(&inst, "1 s after the push", |s| {
            s["sim"]["k"].as_u64() >= Some(k)
        });
        std::thread::sleep(Duration::from_millis(600).saturating_sub(restarted.elapsed()));
        kill(Pid::from_raw(second as i32), Signal::SIGKILL).unwrap();
        let out = launcher.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
        let restarts = r["restarts"].as_array().unwrap();
        if crash_loop {
            assert_eq!(out.status.code(), Some(2), "{err}");
            let outcome = r["outcome"].as_str().unwrap();
            assert!(
                outcome.starts_with("failed: estimator exited unexpectedly")
                    && outcome.contains(
                        "gave up after 1 restart(s) in 60 s (restart_window_s) (max_restarts = 1)"
                    ),
                "{outcome}"
            );
            assert_eq!(restarts.len(), 1, "{r}");
        } else {
            assert_eq!(r["outcome"], "completed", "{err}");
            assert_eq!(out.status.code(), Some(0), "{err}");
            assert_eq!(r["cycles"], common::cycles_in(20.0));
            assert_eq!(restarts.len(), 2, "{r}");
            assert!(
                restarts
                    .iter()
                    .all(|x| x["process"] == "estimator"
                        && x["cause"] == "killed by signal 9 (SIGKILL)"),
                "{r}"
            );
            assert_eq!(r["fell"], false, "{r}");
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}

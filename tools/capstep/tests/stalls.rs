//! Stalled layers, with the shipped launch file: a scenario's
//! `[[process_fault]]` stops balance (SIGSTOP) in lockstep; the watchdog
//! finds it stalled, kills it, and its restart policy brings it back. The
//! stopped process's SIGCONT comes after its replacement started and finds
//! it gone: no cycle is published twice. In realtime a stalled motion
//! process is fenced by its standby, which publishes in its place.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};

use serde_json::Value;

use common::EXE;

const LAUNCH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml");

/// On the spot with the paper's lateral push during the stall, then a stall
/// of `process` at 2 s for `stall` s of wall time.
fn scenario(dir: &Path, process: &str, stall: f64, duration: f64) -> std::path::PathBuf {
    let p = dir.join("stall.toml");
    std::fs::write(
        &p,
        format!(
            "description = \"a stall of {process}\"\nduration = {duration}\n\
             [[push]]\nat = 2.6\nimpulse = [0.0, -3.0, 0.0]\n\
             [[process_fault]]\nat = 2.0\nprocess = \"{process}\"\nkind = \"stall\"\nduration = {stall}\n"
        ),
    )
    .unwrap();
    p
}

/// `capstep launch` of the shipped file in `mode` on `scenario`, logged;
/// the report and the log's continuity.
fn run(tag: &str, mode: &str, scenario: &Path) -> (Value, Value, String) {
    let dir = scenario.parent().unwrap();
    let (log, report) = (dir.join("run.mcap"), dir.join("report.json"));
    let out = Command::new(EXE)
        .args(["launch", LAUNCH, mode, "--instance"])
        .arg(format!("{tag}-{}", std::process::id()))
        .arg("--scenario")
        .arg(scenario)
        .arg("--log")
        .arg(&log)
        .arg("--report")
        .arg(&report)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let r: Value = serde_json::from_str(
        &std::fs::read_to_string(&report).unwrap_or_else(|e| panic!("no report ({e}): {err}")),
    )
    .unwrap();
    (r, common::continuity(&log), err)
}

/// The only restart of the run.
fn only_restart<'a>(r: &'a Value, process: &str) -> &'a Value {
    let restarts = r["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), 1, "{r}");
    assert_eq!(restarts[0]["process"], process, "{r}");
    &restarts[0]
}

/// No cycle of the three layers' outputs published twice, none missing.
fn assert_each_cycle_once(c: &Value) {
    assert_eq!(c["duplicates"], serde_json::json!([]), "{c}");
    assert_eq!(c["gaps"], serde_json::json!([]), "{c}");
    for topic in ["/state", "/step_plan"] {
        assert_eq!(
            c["topic_duplicates"][topic],
            serde_json::json!([]),
            "{topic}: {c}"
        );
    }
}

/// The launcher's events of `kind` for `process` in the log.
fn events(c: &Value, kind: u64, process: &str) -> usize {
    c["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == kind)
        .filter(|e| {
            let name: Vec<u8> = e["process"]
                .as_array()
                .unwrap()
                .iter()
                .map(|b| b.as_u64().unwrap() as u8)
                .take_while(|b| *b != 0)
                .collect();
            name == process.as_bytes()
        })
        .count()
}

#[test]
fn a_stalled_balance_layer_is_killed_restarted_and_publishes_nothing_after_its_sigcont() {
    let d = common::dir("stall-balance");
    // Stopped 2.5 s: past the lockstep watchdog's 1 s, and continued after
    // its replacement has started.
    let (r, c, err) = run("stallbal", "--lockstep", &scenario(&d, "balance", 2.5, 5.0));
    assert_eq!(r["outcome"], "completed", "{err}");
    assert_eq!(r["fell"], false, "{err}");
    let x = only_restart(&r, "balance");
    assert!(x["cause"].as_str().unwrap().starts_with("stalled"), "{x}");
    // Lockstep: at least the 1 s floor, and before motion's 2 s plan wait.
    let detection = x["detection_s"].as_f64().unwrap();
    assert!((1.0..2.0).contains(&detection), "{x}");
    let back = x["back_after_s"]
        .as_f64()
        .expect("the replacement published");
    assert!(back > 0.0 && back < 1.0, "{x}");
    let f = &r["process_faults"][0];
    assert_eq!(
        (f["kind"].as_str(), f["process"].as_str()),
        (Some("stall"), Some("balance"))
    );
    assert_eq!(f["pid"], x["old_pid"], "{r}");
    assert_eq!(f["outcome"], "gone before its SIGCONT", "{r}");
    // The stall cost no cycle of the targets, and balance's outputs are
    // each published once: the stopped process never published again.
    assert_each_cycle_once(&c);
    assert_eq!(events(&c, 6, "balance"), 1, "fault event: {c}");
    assert_eq!(events(&c, 5, "balance"), 1, "stalled event: {c}");
    assert_eq!(events(&c, 2, "balance"), 1, "restarted event: {c}");
    // The push during the outage was survived (motion's inner loop).
    assert_eq!(r["pushes"][0]["recovered"], true, "{r}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_stalled_motion_layer_is_fenced_by_its_standby_in_realtime() {
    let d = common::dir("stall-motion");
    let (r, c, err) = run("stallmot", "--realtime", &scenario(&d, "motion", 1.0, 4.0));
    assert_eq!(r["outcome"], "completed", "{err}");
    assert_eq!(r["fell"], false, "{err}");
    let x = only_restart(&r, "motion");
    assert!(x["cause"].as_str().unwrap().contains("fenced"), "{x}");
    assert_eq!(x["downtime_s"], 0.0, "{x}");
    // Fenced within the cycle (0.75 periods, at 200 Hz 3.75 ms, plus the
    // standby's wake-up), not after the watchdog's 2 periods.
    let period = 1.0 / r["control_hz"].as_f64().unwrap();
    assert!(x["detection_s"].as_f64().unwrap() < 2.0 * period, "{x}");
    assert_eq!(
        r["process_faults"][0]["outcome"], "gone before its SIGCONT",
        "{r}"
    );
    assert_each_cycle_once(&c);
    eprintln!("missed deadlines: {}", r["missed_deadlines"]);
    let _ = std::fs::remove_dir_all(&d);
}

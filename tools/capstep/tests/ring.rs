//! `capstep bus-probe ring`: the floor measurement of the bus. The shape of its
//! result (no absolute timing: the machine is shared), and that its relay
//! processes and bus resources are gone after a normal end, a SIGTERM of the
//! clock, and the death of a relay.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use capstep_interfaces::bus::{nodes, InstanceName};
use nix::sys::signal::Signal;
use serde_json::Value;

mod common;

use capstep_motion::handover::process_alive;
use common::{leftovers, Proc, EXE};

const TIMEOUT: Duration = Duration::from_secs(30);

fn instance(tag: &str) -> String {
    format!("ring-test-{tag}-{}", std::process::id())
}

/// Waits (at most `TIMEOUT`) for `p` to exit; its exit code and stderr.
fn wait_exit(mut p: Proc) -> (Option<i32>, Vec<String>) {
    let deadline = Instant::now() + TIMEOUT;
    while p.child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "{}: still running", p.name);
        std::thread::sleep(Duration::from_millis(20));
    }
    let (code, _, err) = p.finish();
    (code, err)
}

/// Waits until `n` processes of `inst` are on the bus; their pids.
fn wait_for_nodes(inst: &str, n: usize) -> Vec<u32> {
    let name = InstanceName::new(inst).unwrap();
    let deadline = Instant::now() + TIMEOUT;
    loop {
        let live: Vec<_> = nodes(&name)
            .unwrap()
            .into_iter()
            .filter(|n| n.alive)
            .collect();
        if live.len() >= n {
            return live.iter().map(|n| n.pid as u32).collect();
        }
        assert!(Instant::now() < deadline, "{inst}: {live:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn number(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number: {v}"))
}

#[test]
fn ring_reports_ordered_percentiles_and_leaves_nothing_behind() {
    let out = Command::new(EXE)
        .args([
            "bus-probe",
            "ring",
            "--rate",
            "200",
            "--duration",
            "1",
            "--json",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(stdout.lines().count(), 1, "one JSON object: {stdout}");
    let r: Value = serde_json::from_str(&stdout).unwrap();

    assert_eq!(r["procs"], 4, "{r}");
    assert_eq!(
        r["topics"],
        serde_json::json!(["sensors", "state", "step_plan", "joint_targets"])
    );
    assert_eq!(
        (number(&r, "rate_hz"), number(&r, "duration_s")),
        (200.0, 1.0)
    );
    let n = r["iterations"].as_u64().unwrap();
    assert!((199..=201).contains(&n), "iterations {n}");
    assert!(r["late"].as_u64().unwrap() <= n, "{r}");
    for key in ["round_trip_us", "tick_lag_us"] {
        let l = &r[key];
        assert_eq!(l["samples"].as_u64(), Some(n), "{key}: {l}");
        let p = ["p50", "p99", "p999", "max"].map(|k| number(l, k));
        assert!(p.windows(2).all(|w| w[0] <= w[1]), "{key}: {l}");
        if key == "round_trip_us" {
            assert!(p[0] > 0.0, "{key}: {l}");
        } else {
            assert!(p[0] >= 0.0, "{key}: {l}");
        }
    }
    assert_eq!(r["rt"], serde_json::json!({}), "no --rt: {r}");

    let pids: Vec<u32> = r["relay_pids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_u64().unwrap() as u32)
        .collect();
    assert_eq!(pids.len(), 3, "{r}");
    for pid in pids {
        assert!(!process_alive(pid), "relay {pid} is still running");
    }
    let inst = r["instance"].as_str().unwrap();
    assert_eq!(leftovers(inst), Vec::<String>::new());
}

#[test]
fn two_processes_and_bad_input() {
    let inst = instance("two");
    let out = Command::new(EXE)
        .args(["bus-probe", "ring", "--procs", "2", "--rate", "500"])
        .args(["--duration", "0.2", "--json", "--instance", &inst])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["topics"], serde_json::json!(["sensors", "joint_targets"]));
    assert_eq!(r["relay_pids"].as_array().unwrap().len(), 1);
    assert_eq!(r["iterations"], 100);
    assert_eq!(leftovers(&inst), Vec::<String>::new());

    for bad in [
        &["--procs", "5"][..],
        &["--procs", "1"],
        &["--rate", "0"],
        &["--duration", "inf"],
    ] {
        let out = Command::new(EXE)
            .args(["bus-probe", "ring"])
            .args(bad)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {err}");
        assert!(err.contains(bad[0]) && !err.contains("panicked"), "{err}");
    }
}

#[test]
fn sigterm_of_the_clock_stops_the_relays_cleanly() {
    let inst = instance("term");
    let clock = Proc::start(
        "ring",
        &["bus-probe", "ring", "--duration", "60", "--instance", &inst],
    );
    let pids = wait_for_nodes(&inst, 4);
    std::thread::sleep(Duration::from_millis(300));
    clock.signal(Signal::SIGTERM);
    let (code, err) = wait_exit(clock);
    assert_eq!(code, Some(130), "{err:?}");
    for pid in pids {
        assert!(!process_alive(pid), "{pid} is still running");
    }
    assert_eq!(leftovers(&inst), Vec::<String>::new());
}

#[test]
fn a_dead_relay_breaks_the_ring_with_an_error_and_the_others_stop() {
    let inst = instance("kill");
    let clock = Proc::start(
        "ring",
        &["bus-probe", "ring", "--duration", "60", "--instance", &inst],
    );
    wait_for_nodes(&inst, 4);
    let relays: Vec<_> = nodes(&InstanceName::new(&inst).unwrap())
        .unwrap()
        .into_iter()
        .filter(|n| n.name.contains("ring-relay-"))
        .collect();
    assert_eq!(relays.len(), 3, "{relays:?}");
    let victim = relays.iter().find(|n| n.name.ends_with("-2")).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(victim.pid), Signal::SIGKILL).unwrap();
    let (code, err) = wait_exit(clock);
    let err = err.join("\n");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("the ring broke") && err.contains("ring-relay-2 exited"),
        "{err}"
    );
    for r in &relays {
        assert!(!process_alive(r.pid as u32), "{} is still running", r.name);
    }
    // Only the SIGKILLed relay's node is left (dead), until the next
    // Bus::open removes it.
    let left = nodes(&InstanceName::new(&inst).unwrap()).unwrap();
    assert!(
        left.iter()
            .all(|n| !n.alive && n.name.ends_with("ring-relay-2")),
        "{left:?}"
    );
}

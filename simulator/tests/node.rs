//! The process shell over the real bus, run in a thread against a stand-in
//! motion layer in the test thread: lockstep waits for every JointTargets[k],
//! realtime counts the targets that miss their deadline, a silent motion
//! layer makes lockstep give up with a clear error.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::thread::JoinHandle;
use std::time::Duration;

use capstep_interfaces::bus::{Bus, InstanceName};
use capstep_interfaces::{JointTargets, Sensors};
use capstep_simulator::node::{self, Args, NodeError};
use capstep_simulator::sim::default_standing;
use serde_json::Value;

fn args(tag: &str, report: &Path) -> Args {
    Args {
        instance: format!("simnode-{tag}-{}", std::process::id()),
        physics_hz: 1000.0,
        control_hz: 100.0,
        lockstep: false,
        realtime: false,
        scenario: None,
        duration: Some(1.0),
        report: Some(report.to_path_buf()),
        hold: false,
        seed: None,
        params_json: None,
        target_timeout: 5.0,
        startup_timeout: 10.0,
        stop_on_fall: false,
    }
}

fn report_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("capstep-simnode-{tag}-{}.json", std::process::id()))
}

/// Answers Sensors[k] with standing JointTargets[k] (header copied) unless
/// `skip(k)`, until no sensors arrive for 2 s. Returns the cycles answered.
fn motion_stand_in(instance: &str, skip: impl Fn(u64) -> bool) -> u64 {
    let bus = Bus::open(&InstanceName::new(instance).unwrap(), "motion").unwrap();
    let sensors = bus.subscriber::<Sensors>().unwrap();
    let targets = bus.publisher::<JointTargets>().unwrap();
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&sensors]).unwrap();
    let mut answered = 0;
    while let Some(s) = waiter.recv(&sensors, Duration::from_secs(2)).unwrap() {
        if skip(s.header.k) {
            continue;
        }
        let q = default_standing();
        targets
            .publish(&JointTargets {
                header: s.header,
                q,
                ..Default::default()
            })
            .unwrap();
        answered += 1;
    }
    answered
}

fn spawn(a: Args) -> JoinHandle<Result<ExitCode, NodeError>> {
    std::thread::spawn(move || node::run(a))
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn lockstep_steps_once_per_joint_targets_and_measures_latency() {
    let path = report_path("lockstep");
    let a = args("lockstep", &path);
    let instance = a.instance.clone();
    let sim = spawn(a);
    let answered = motion_stand_in(&instance, |_| false);
    let code = sim.join().unwrap().expect("the run succeeds");
    assert_eq!(code, ExitCode::from(0));
    let r = read(&path);
    assert_eq!(r["cycles"], 100);
    // Sensors[0..=100] were published: targets of cycles 0..99 were used,
    // Sensors[100] (t = 1 s) ended the run.
    assert_eq!(answered, 101);
    assert_eq!(r["fell"], Value::Bool(false));
    assert_eq!(r["missed_deadlines"], 0);
    assert_eq!(r["latency_us"]["samples"], 100);
    let p50 = r["latency_us"]["p50"].as_f64().unwrap();
    let max = r["latency_us"]["max"].as_f64().unwrap();
    assert!(p50 > 0.0 && p50 <= max, "p50 {p50} µs, max {max} µs");
}

#[test]
fn realtime_paces_to_the_wall_clock_and_counts_missed_deadlines() {
    let path = report_path("realtime");
    let mut a = args("realtime", &path);
    a.realtime = true;
    let instance = a.instance.clone();
    let sim = spawn(a);
    // The stand-in never answers cycles 3, 13, ..., 93: ten missed deadlines.
    motion_stand_in(&instance, |k| k % 10 == 3);
    assert_eq!(sim.join().unwrap().unwrap(), ExitCode::from(0));
    let r = read(&path);
    assert_eq!(r["cycles"], 100);
    let missed = r["missed_deadlines"].as_u64().unwrap();
    // At least the ten skipped cycles; a loaded machine may add a few late ones.
    assert!((10..=20).contains(&missed), "missed {missed}");
    let wall = r["wall_time"].as_f64().unwrap();
    assert!(
        (0.95..1.5).contains(&wall),
        "1 s of sim took {wall} s of wall time"
    );
    // The steps are part of the loop's wall time; paced, the rest is sleep.
    let step = r["step_time"].as_f64().unwrap();
    assert!(step > 0.0 && step < 0.9 * wall, "step {step} s of {wall} s");
    assert_eq!(
        r["fell"],
        Value::Bool(false),
        "held last targets keep it standing"
    );
}

#[test]
fn lockstep_gives_up_when_no_targets_arrive_and_still_writes_the_report() {
    let path = report_path("timeout");
    let mut a = args("timeout", &path);
    a.startup_timeout = 0.3;
    a.target_timeout = 0.3;
    let err = node::run(a).unwrap_err();
    assert!(
        matches!(err, NodeError::TargetsTimeout { k: 0, .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("no JointTargets for cycle 0"),
        "{err}"
    );
    let r = read(&path);
    assert_eq!(r["stopped_by"], "timeout");
    assert_eq!(r["cycles"], 0);
}

//! Hot-swap of the motion process during a lockstep walk with pushes: three
//! swaps (the same program twice, then "a rebuilt binary": the program named
//! explicitly), and three that must fail and leave the old process running
//! (no such program; a program that exits; one that never takes over).
//! The run completes without a fall; the log shows exactly one JointTargets
//! per cycle, a new generation at each swap, and no joint-target jump at a
//! swap beyond the largest of normal motion.

mod common;

use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use common::EXE;

fn capstep(args: &[&str]) -> Output {
    Command::new(EXE)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// `capstep status --json` of `inst`, once the launcher answers.
pub fn status(inst: &str) -> Option<Value> {
    let o = capstep(&["status", "--instance", inst, "--json"]);
    o.status
        .success()
        .then(|| serde_json::from_slice(&o.stdout).ok())
        .flatten()
}

/// Waits until the run of `inst` has reached cycle `k`.
pub fn wait_cycle(inst: &str, k: u64) -> Value {
    let t0 = Instant::now();
    loop {
        if let Some(s) = status(inst) {
            if s["sim"]["k"].as_u64().is_some_and(|c| c >= k) {
                return s;
            }
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "cycle {k} not reached"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn swap(inst: &str, extra: &[&str]) -> Output {
    let mut a = vec!["swap", "motion", "--instance", inst];
    a.extend_from_slice(extra);
    capstep(&a)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn three_swaps_while_walking_with_pushes_and_three_refused() {
    let d = common::dir("swap");
    let inst = format!("swap-{}", std::process::id());
    let log = d.join("run.mcap");
    let rep = d.join("report.json");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/swap-pushes.toml"
    );
    // Six swaps, one of them waiting out a 1 s timeout, must fit in the
    // 20 s lockstep run, which runs as fast as the machine allows: the
    // logger, sleeping 1 s after each drain, holds the simulator to about
    // 256 cycles (LOG_LAG) a second, whatever else loads the machine.
    let launch_text = common::shipped_launch_text().replace(
        "[process.logger]",
        "[process.logger]\nargs = [\"--test-delay-ms\", \"1000\"]",
    );
    let launch_file = d.join("launch.toml");
    std::fs::write(&launch_file, launch_text).unwrap();
    let launcher = common::spawn_lockstep_launch(Some(&launch_file), &inst, scenario, &log, &rep);
    let s = wait_cycle(&inst, common::cycles_in(2.0));
    let motion_pid = |s: &Value| {
        s["processes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == "motion" && p["current"] == true)
            .map(|p| p["pid"].as_u64().unwrap())
            .unwrap()
    };
    let mut pid = motion_pid(&s);
    for extra in [&[][..], &[], &["--", EXE]] {
        let o = swap(&inst, extra);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let out = text(&o.stdout);
        assert!(out.contains(&format!("took over from pid {pid}")), "{out}");
        let s = status(&inst).unwrap();
        let new = motion_pid(&s);
        assert_ne!(new, pid);
        pid = new;
        // Space the swaps out by a step or two of walking.
        let k = s["sim"]["k"].as_u64().unwrap();
        wait_cycle(&inst, k + common::cycles_in(0.5));
    }
    // Refused: the old process keeps running each time.
    let refused: [(&[&str], &str); 3] = [
        (&["--", "/no/such/capstep"], "not found"),
        (
            &["--", "sh", "-c", "exit 3"],
            "exited (exit status 3) before taking over",
        ),
        (
            &["--timeout", "1", "--", "sleep", "30"],
            "did not take over within 1.0 s",
        ),
    ];
    for (args, why) in refused {
        let o = swap(&inst, args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o.stdout));
        assert!(
            text(&o.stderr).contains(why),
            "{args:?}: {}",
            text(&o.stderr)
        );
        let s = status(&inst).unwrap();
        assert_eq!(motion_pid(&s), pid, "{args:?}");
        assert!(
            s["sim"]["k"].as_u64() < Some(common::cycles_in(19.0)),
            "the run ended too soon: {s}"
        );
    }
    let out = launcher.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    assert_eq!(r["outcome"], "completed", "{err}");
    assert_eq!(r["fell"], false);
    assert_eq!(r["cycles"], common::cycles_in(20.0));
    assert_eq!(r["swaps"], 3, "{r}");
    let swaps = r["swap_log"].as_array().unwrap();
    // The missing program is refused before anything starts: no record.
    assert_eq!(swaps.len(), 5, "{r}");
    assert_eq!(swaps.iter().filter(|s| s["ok"] == true).count(), 3);
    for s in swaps.iter().filter(|s| s["ok"] == true) {
        // The successor shadowed the running process before it took over,
        // and its joint targets were within a few mrad of the running one's
        // (bit-identical when the core's whole state is in MotionState).
        assert!(s["shadowed"].as_u64() >= Some(3), "{s}");
        assert!(s["dq_max"].as_f64().unwrap() < 0.02, "{s}");
    }
    // Every motion process that was swapped out exited by itself, status 0.
    let procs = r["processes"].as_array().unwrap();
    let out_ = procs.iter().filter(|p| p["retired"] == "swapped out");
    assert_eq!(out_.clone().count(), 3, "{r}");
    assert!(out_
        .clone()
        .all(|p| p["code"] == 0 && p["stopped_by_launcher"] == false));
    let c = common::continuity(&log);
    assert_eq!(c["duplicates"], serde_json::json!([]), "{c}");
    assert_eq!(c["gaps"], serde_json::json!([]), "{c}");
    let at = c["swaps"].as_array().unwrap();
    assert_eq!(at.len(), 3, "{c}");
    let normal = c["dq_max_normal"].as_f64().unwrap();
    assert!(normal > 0.0);
    for s in at {
        assert_eq!(s["to"].as_u64(), s["from"].as_u64().map(|g| g + 1), "{s}");
        assert!(
            s["dq"].as_f64().unwrap() <= normal,
            "{s} vs normal {normal}"
        );
    }
    let kinds: Vec<_> = c["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_u64().unwrap())
        .collect();
    // 3 swaps (3), then 2 failed ones (4).
    assert_eq!(kinds, [3, 3, 3, 4, 4], "{c}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A swap while walking forward (after the odometry trim has been learning
/// for a second) changes nothing: the run's footsteps and velocities are
/// those of the same run without a swap, to the last bit. A successor that
/// takes over with another hidden state diverges within a few steps.
#[test]
fn a_swap_while_walking_forward_leaves_the_run_bit_identical() {
    let d = common::dir("swap-exact");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/swap-pushes.toml"
    );
    let run = |tag: &str, swap_at: Option<u64>| -> Value {
        let inst = format!("swapx-{tag}-{}", std::process::id());
        let rep = d.join(format!("{tag}.json"));
        let log = d.join(format!("{tag}.mcap"));
        let launcher = common::spawn_lockstep_launch(None, &inst, scenario, &log, &rep);
        if let Some(k) = swap_at {
            wait_cycle(&inst, k);
            let o = swap(&inst, &[]);
            assert!(o.status.success(), "{}", text(&o.stderr));
        }
        let out = launcher.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap()
    };
    // Forward walking starts at 10 s.
    let swapped = run("swapped", Some(common::cycles_in(11.0)));
    let reference = run("reference", None);
    assert_eq!(swapped["swaps"], 1, "{swapped}");
    let at = swapped["swap_log"][0]["k"].as_u64().unwrap_or(0);
    assert!(at >= common::cycles_in(11.0), "{swapped}");
    assert!(swapped["footsteps"].as_array().unwrap().len() > 60);
    assert_eq!(swapped["footsteps"], reference["footsteps"]);
    assert_eq!(swapped["velocity"], reference["velocity"]);
    assert_eq!(swapped["pushes"], reference["pushes"]);
    let _ = std::fs::remove_dir_all(&d);
}

//! `capstep launch` end to end: bad launch files start nothing and exit 2
//! naming file:line:key; supervision of plain processes (prefixed output,
//! stop on duration, early death, SIGTERM, SIGKILL after the grace period,
//! grandchildren); a real run of the simulator; nothing left behind.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

use capstep_motion::handover::process_alive;
use common::{dir, leftovers, EXE};

/// A unique instance name.
fn instance(tag: &str) -> String {
    format!("lt-{tag}-{}", std::process::id())
}

fn launch(d: &Path, text: &str, extra: &[&str]) -> Output {
    let f = d.join("launch.toml");
    std::fs::write(&f, text).unwrap();
    Command::new(EXE)
        .arg("launch")
        .arg(&f)
        .args(extra)
        .current_dir(d)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A process that would leave a marker file if it ever started.
fn marker_process(d: &Path) -> String {
    format!(
        "[process.marker]\nprogram = [\"sh\", \"-c\", \"touch '{}'; sleep 30\"]\n",
        d.join("started").display()
    )
}

#[test]
fn bad_launch_files_exit_2_naming_file_line_key_and_start_nothing() {
    let d = dir("bad");
    let m = marker_process(&d);
    let cases: Vec<(String, usize, &str)> = vec![
        (
            format!("{m}\n[process.b]\nprogram = \"sleep\"\nbogus = 1\n"),
            6,
            "bogus",
        ),
        (format!("control_hz = -5\n{m}"), 1, "control_hz"),
        (
            format!("physics_hz = 1000\ncontrol_hz = 300\n{m}"),
            1,
            "physics_hz",
        ),
        (
            format!("{m}[process.b]\nprogram = [\"capstep-no-such-exe\"]\n"),
            4,
            "program",
        ),
        (format!("{m}\n[process.marker]\nargs = []\n"), 4, "marker"),
        (format!("scenario = \"missing.toml\"\n{m}"), 1, "scenario"),
        (format!("mode = 3\n{m}"), 1, "mode"),
    ];
    let file = d.join("launch.toml").display().to_string();
    for (text_, line, key) in cases {
        let out = launch(&d, &text_, &["--instance", &instance("bad")]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text_}\n{err}");
        let want = format!("{file}:{line}: key '{key}': ");
        assert!(err.contains(&want), "want {want:?} in:\n{err}");
        assert!(
            !d.join("started").exists(),
            "a process started for:\n{text_}"
        );
    }
    // Bad flags too.
    let out = launch(&d, &m, &["--duration", "nan"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--duration"),
        "{}",
        text(&out.stderr)
    );
    assert!(!d.join("started").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn plain_processes_run_prefixed_and_stop_at_the_duration() {
    let d = dir("plain");
    let r = d.join("r.json");
    let t0 = Instant::now();
    let out = launch(
        &d,
        "duration = 1.0\n\
         [process.sleeper]\nprogram = [\"sleep\", \"30\"]\n\
         [process.talker]\nprogram = [\"sh\", \"-c\", \"echo hello $CAPSTEP_INSTANCE; echo oops >&2; sleep 30 & echo grandchild $!; wait\"]\n",
        &["--instance", &instance("plain"), "--report", r.to_str().unwrap()],
    );
    let wall = t0.elapsed();
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{so}\n{se}");
    assert!(
        so.contains(&format!("[talker] hello {}", instance("plain"))),
        "{so}"
    );
    assert!(se.contains("[talker] oops"), "{se}");
    assert!(
        wall >= Duration::from_secs(1) && wall < Duration::from_secs(10),
        "{wall:?}"
    );
    let rep = report(&r);
    assert_eq!(rep["outcome"], "completed");
    let procs = rep["processes"].as_array().unwrap();
    assert_eq!(procs.len(), 2);
    for p in procs {
        assert_eq!(p["stopped_by_launcher"], true, "{p}");
        assert_eq!(p["signal"], 15, "{p}");
        assert!(!process_alive(p["pid"].as_u64().unwrap() as u32), "{p}");
    }
    // The talker's own child was in its process group: gone too.
    let gc: u32 = so
        .lines()
        .find_map(|l| l.strip_prefix("[talker] grandchild "))
        .and_then(|s| s.trim().parse().ok())
        .expect("grandchild pid printed");
    assert!(!process_alive(gc), "grandchild {gc} survived");
    // The launcher's own status subscribers are gone with it.
    assert_eq!(leftovers(&instance("plain")), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_process_that_dies_early_fails_the_run_with_its_name_and_status() {
    let d = dir("dies");
    let r = d.join("r.json");
    let out = launch(
        &d,
        "[process.keeper]\nprogram = [\"sleep\", \"30\"]\n\
         [process.crasher]\nprogram = [\"sh\", \"-c\", \"sleep 0.3; exit 3\"]\n",
        &[
            "--instance",
            &instance("dies"),
            "--report",
            r.to_str().unwrap(),
        ],
    );
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{se}");
    assert!(
        se.contains("crasher exited unexpectedly (exit status 3)"),
        "{se}"
    );
    let rep = report(&r);
    let keeper = &rep["processes"][0];
    assert_eq!(keeper["name"], "keeper");
    assert_eq!(keeper["stopped_by_launcher"], true);
    assert!(!process_alive(keeper["pid"].as_u64().unwrap() as u32));
    assert_eq!(rep["processes"][1]["code"], 3);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sigterm_stops_everything_and_sigkill_follows_the_grace_period() {
    let d = dir("term");
    let r = d.join("r.json");
    let f = d.join("launch.toml");
    // `stubborn` ignores SIGTERM (an ignored signal stays ignored across exec).
    std::fs::write(
        &f,
        "[process.polite]\nprogram = [\"sleep\", \"30\"]\n\
         [process.stubborn]\nprogram = [\"sh\", \"-c\", \"trap '' TERM; sleep 30\"]\n",
    )
    .unwrap();
    let child = Command::new(EXE)
        .arg("launch")
        .arg(&f)
        .args([
            "--instance",
            &instance("term"),
            "--report",
            r.to_str().unwrap(),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let t0 = Instant::now();
    assert!(Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    let took = t0.elapsed();
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{se}");
    assert!(
        se.contains("stubborn did not stop within 3.0 s of SIGTERM: sending SIGKILL"),
        "{se}"
    );
    assert!(
        took >= Duration::from_millis(2900) && took < Duration::from_secs(8),
        "{took:?}"
    );
    let rep = report(&r);
    assert_eq!(rep["outcome"], "interrupted");
    assert_eq!(rep["processes"][0]["signal"], 15);
    assert_eq!(rep["processes"][1]["signal"], 9);
    for p in rep["processes"].as_array().unwrap() {
        assert!(!process_alive(p["pid"].as_u64().unwrap() as u32), "{p}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_simulator_starts_after_the_others_printed_ready_and_ends_the_run() {
    let d = dir("ready");
    let r = d.join("r.json");
    let t0 = Instant::now();
    // A custom program named `simulator` is started last and ends the run
    // when it exits (it writes no report: none is read).
    let out = launch(
        &d,
        "[process.simulator]\nprogram = [\"sh\", \"-c\", \"echo sim-start; sleep 0.3\"]\n\
         [process.slow]\nwait_ready = true\nprogram = [\"sh\", \"-c\", \"sleep 0.7; echo ready; sleep 30\"]\n",
        &["--instance", &instance("ready"), "--report", r.to_str().unwrap()],
    );
    let so = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{so}\n{}", text(&out.stderr));
    let ready_at = so.find("[slow] ready").expect("ready line");
    let sim_at = so.find("[simulator] sim-start").expect("simulator line");
    assert!(ready_at < sim_at, "{so}");
    let wall = t0.elapsed();
    assert!(
        wall >= Duration::from_millis(1000) && wall < Duration::from_secs(8),
        "{wall:?}"
    );
    let rep = report(&r);
    assert_eq!(rep["processes"][0]["name"], "slow");
    assert_eq!(rep["processes"][0]["stopped_by_launcher"], true);
    assert_eq!(rep["processes"][1]["name"], "simulator");
    assert_eq!(rep["processes"][1]["code"], 0);
    assert_eq!(rep["processes"][1]["stopped_by_launcher"], false);
    let _ = std::fs::remove_dir_all(&d);
}

/// Waits until `path` exists (a report being written) or `timeout` passes.
fn wait_for_file(path: &Path, timeout: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < timeout {
        if path.is_file() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn a_real_simulator_run_completes_and_leaves_nothing_behind() {
    let d = dir("sim");
    let r = d.join("r.json");
    let inst = instance("sim");
    let out = launch(
        &d,
        "mode = \"realtime\"\nduration = 0.5\ncontrol_hz = 100\nphysics_hz = 500\n\
         [process.simulator]\nargs = [\"--hold\"]\n[process.simulator.params]\nkp = 400.0\n",
        // The flag overrides the file's mode.
        &[
            "--lockstep",
            "--instance",
            &inst,
            "--report",
            r.to_str().unwrap(),
        ],
    );
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{so}\n{se}");
    assert!(
        se.contains("[simulator] ") && se.contains("simulator ready"),
        "{se}"
    );
    assert!(
        !se.contains("\x1b["),
        "no color codes when not on a TTY: {se}"
    );
    assert!(
        se.contains("run completed; sim time 0.500 s, 50 cycles"),
        "{se}"
    );
    let rep = report(&r);
    assert_eq!(rep["outcome"], "completed");
    assert_eq!(rep["launch"]["mode"], "lockstep");
    assert_eq!(rep["mode"], "lockstep+hold");
    assert_eq!(rep["fell"], false);
    assert_eq!(rep["cycles"], 50);
    assert_eq!(rep["physics_hz"], 500.0);
    assert!((rep["sim_time"].as_f64().unwrap() - 0.5).abs() < 1e-9);
    let sim = &rep["processes"][0];
    assert_eq!(
        (sim["name"].as_str(), sim["code"].as_i64()),
        (Some("simulator"), Some(0))
    );
    assert!(!process_alive(sim["pid"].as_u64().unwrap() as u32));
    assert_eq!(leftovers(&inst), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sigint_stops_a_running_simulator_which_still_reports() {
    let d = dir("int");
    let r = d.join("r.json");
    let inst = instance("int");
    let f = d.join("launch.toml");
    std::fs::write(
        &f,
        "mode = \"realtime\"\n[process.simulator]\nargs = [\"--hold\"]\n",
    )
    .unwrap();
    let child = Command::new(EXE)
        .arg("launch")
        .arg(&f)
        .args(["--instance", &inst, "--report", r.to_str().unwrap()])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    // While it runs, the check below does see the instance's services.
    let during = leftovers(&inst);
    assert!(
        during.iter().any(|l| l.contains("/ground_truth")),
        "{during:?}"
    );
    assert!(Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{se}");
    assert!(wait_for_file(&r, Duration::from_secs(1)));
    let rep = report(&r);
    assert_eq!(rep["outcome"], "interrupted");
    assert_eq!(rep["stopped_by"], "signal", "{rep}");
    let t = rep["sim_time"].as_f64().unwrap();
    assert!(t > 0.5 && t < 5.0, "realtime sim time {t} after ~1.5 s");
    assert_eq!(rep["processes"][0]["stopped_by_launcher"], true);
    assert!(!process_alive(
        rep["processes"][0]["pid"].as_u64().unwrap() as u32
    ));
    assert_eq!(leftovers(&inst), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&d);
}

/// Starts `capstep node simulator --hold --realtime` on `inst` for `secs`.
fn held_simulator(inst: &str, secs: &str, report: &Path) -> std::process::Child {
    Command::new(EXE)
        .args([
            "node",
            "simulator",
            "--hold",
            "--realtime",
            "--duration",
            secs,
            "--instance",
            inst,
        ])
        .arg("--report")
        .arg(report)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Runs a `capstep` tool until it succeeds (the simulator may still be
/// opening its ports) or 5 s pass.
fn tool_until_ok(args: &[&str]) -> Output {
    let t0 = Instant::now();
    loop {
        let out = Command::new(EXE)
            .args(args)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        if out.status.success() || t0.elapsed() > Duration::from_secs(5) {
            return out;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn push_reaches_the_simulator_and_is_in_its_report() {
    let d = dir("push");
    let r = d.join("r.json");
    let inst = instance("push");
    let sim = held_simulator(&inst, "3", &r);
    let out = tool_until_ok(&["push", "--impulse", "1,0,0", "--instance", &inst]);
    // A launch on an instance in use is refused before anything starts.
    let m = marker_process(&d);
    let busy = launch(&d, &m, &["--instance", &inst]);
    assert_eq!(busy.status.code(), Some(2));
    let err = text(&busy.stderr);
    assert!(
        err.contains(&format!(
            "instance '{inst}' is in use by capstep/{inst}/simulator"
        )),
        "{err}"
    );
    assert!(!d.join("started").exists());
    let so = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{so}\n{}", text(&out.stderr));
    assert!(
        so.contains("impulse (1, 0, 0) N·s applied on instance"),
        "{so}"
    );
    let sim_out = sim.wait_with_output().unwrap();
    assert_eq!(sim_out.status.code(), Some(0), "{}", text(&sim_out.stderr));
    let rep = report(&r);
    let pushes = rep["pushes"].as_array().unwrap();
    assert_eq!(pushes.len(), 1, "{rep}");
    assert_eq!(pushes[0]["impulse"], serde_json::json!([1.0, 0.0, 0.0]));
    let at = pushes[0]["at"].as_f64().unwrap();
    assert!(at > 0.0 && at < 3.0, "{at}");
    // The momentum of the robot changed by the impulse, within 10 %, along x.
    let dp = pushes[0]["momentum_change"][0].as_f64().unwrap();
    assert!((dp - 1.0).abs() < 0.1, "momentum change {dp} N·s");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn cmd_clamps_to_the_balance_limits_and_the_simulator_applies_it() {
    let d = dir("cmd");
    let r = d.join("r.json");
    let inst = instance("cmd");
    let launch_file = d.join("limits.toml");
    std::fs::write(
        &launch_file,
        "[process.balance.params]\nvx_max = 0.25\nvy_max = 0.1\nvtheta_max = 0.4\n",
    )
    .unwrap();
    let sim = held_simulator(&inst, "2", &r);
    let out = tool_until_ok(&[
        "cmd",
        "--v",
        "0.5,-0.05,-1",
        "--instance",
        &inst,
        "--launch",
        launch_file.to_str().unwrap(),
    ]);
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{so}\n{se}");
    assert!(
        se.contains("beyond the balance limit vx_max = 0.25 m/s: clamped to 0.25"),
        "{se}"
    );
    assert!(
        se.contains("vtheta_max = 0.4 rad/s: clamped to -0.4"),
        "{se}"
    );
    assert!(
        so.contains("V = (0.25, -0.05, -0.4) applied on instance"),
        "{so}"
    );
    let _ = sim.wait_with_output().unwrap();
    // Bad values: exit 2, nothing sent; no instance needed to find that out.
    for bad in ["nan,0,0", "0,inf,0", "1,2"] {
        let out = Command::new(EXE)
            .args(["cmd", "--v", bad, "--instance", &inst])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad}");
        assert!(text(&out.stderr).contains("--v:"), "{}", text(&out.stderr));
    }
    let out = Command::new(EXE)
        .args(["push", "--impulse", "0,0,-inf"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("not finite"),
        "{}",
        text(&out.stderr)
    );
    // No running instance: exit 2, named.
    let out = Command::new(EXE)
        .args([
            "push",
            "--impulse",
            "1,0,0",
            "--instance",
            &instance("nobody"),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no running instance"),
        "{}",
        text(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_repository_launch_file_runs_the_whole_pipeline_with_a_log() {
    let d = dir("full");
    let r = d.join("r.json");
    let log = d.join("run.mcap");
    let inst = instance("full");
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let stand = repo.join("scenarios/stand.toml");
    let text_ = std::fs::read_to_string(repo.join("launch.toml"))
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("scenario = ") {
                format!("scenario = \"{}\"", stand.display())
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let out = launch(
        &d,
        &text_,
        &[
            "--lockstep",
            "--duration",
            "1",
            "--instance",
            &inst,
            "--report",
            r.to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
        ],
    );
    let se = text(&out.stderr);
    // Whether the robot stays up is the controller's business: 0 or 1.
    assert!(matches!(out.status.code(), Some(0 | 1)), "{se}");
    let rep = report(&r);
    assert_eq!(rep["outcome"], "completed", "{se}");
    let n = common::cycles_in(1.0);
    assert_eq!(rep["cycles"], n);
    assert_eq!(rep["missed_deadlines"], 0);
    // Every controller cycle came back: the latency has one sample per cycle.
    assert_eq!(rep["latency_us"]["samples"], n, "{rep}");
    // The log: every control topic of every cycle (k = 0..=n, 8 topics),
    // the display topics (/tf, /markers) every few cycles, the URDF, and
    // the console lines (/log), nothing dropped.
    assert_eq!(rep["log"]["cycles"], n + 1, "{rep}");
    let shown = n / common::display_every(common::control_hz()) + 1;
    let console = rep["log"]["messages"].as_u64().unwrap() - (8 * (n + 1) + 2 * shown + 1);
    assert!(
        (5..1000).contains(&console),
        "{console} console lines: {rep}"
    );
    assert_eq!(rep["log"]["dropped"], 0, "{rep}");
    let names: Vec<_> = rep["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    // Motion's standby starts once the pipeline runs (`standby = true`).
    assert_eq!(
        names,
        [
            "estimator",
            "balance",
            "motion",
            "logger",
            "simulator",
            "motion-standby"
        ]
    );
    // Stopped by SIGTERM, each exits cleanly, and none is left behind.
    common::assert_layers_stopped_cleanly(&rep);
    for p in rep["processes"].as_array().unwrap() {
        assert!(!process_alive(p["pid"].as_u64().unwrap() as u32), "{p}");
    }
    assert!(
        std::fs::metadata(&log)
            .map(|m| m.len() > 1000)
            .unwrap_or(false),
        "no log written"
    );
    assert_eq!(leftovers(&inst), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn children_of_a_killed_launcher_are_terminated_and_the_next_launch_starts_clean() {
    use std::io::{BufRead, BufReader};
    let d = dir("orphans");
    let f = d.join("launch.toml");
    std::fs::write(
        &f,
        "[process.p]\nprogram = [\"sh\", \"-c\", \"echo pid $$; exec sleep 30\"]\n",
    )
    .unwrap();
    let inst = instance("orphans");
    let mut child = Command::new(EXE)
        .arg("launch")
        .arg(&f)
        .args(["--instance", &inst])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let pid: u32 = lines
        .find_map(|l| l.ok()?.strip_prefix("[p] pid ")?.trim().parse().ok())
        .expect("the child's pid");
    assert!(process_alive(pid));
    // Kill it once it supervises (it answers `capstep status`), not while it
    // is still creating its bus node: a node killed half-created cannot be
    // cleaned up by iceoryx2.
    let t0 = Instant::now();
    while !Command::new(EXE)
        .args(["status", "--instance", &inst])
        .output()
        .unwrap()
        .status
        .success()
    {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "the launcher never answered"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL: the launcher cannot stop anything itself.
    child.wait().unwrap();
    let t0 = Instant::now();
    while process_alive(pid) && t0.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!process_alive(pid), "child {pid} outlived its launcher");
    // The killed launcher left its bus nodes and control socket behind; the
    // next launch of the same instance removes them and runs normally.
    std::fs::write(
        &f,
        "duration = 0.3\n[process.p]\nprogram = [\"sleep\", \"5\"]\n",
    )
    .unwrap();
    let out = Command::new(EXE)
        .arg("launch")
        .arg(&f)
        .args(["--instance", &inst])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        !err.contains("in use") && !err.contains("control socket"),
        "{err}"
    );
    assert_eq!(leftovers(&inst), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn lockstep_leases_each_run_its_own_cpu_unless_told_otherwise() {
    let d = dir("pin");
    let probe = "duration = 1.5\nmode = \"lockstep\"\n[process.probe]\n\
                 program = [\"sh\", \"-c\", \"sleep 0.3; grep Cpus_allowed_list /proc/self/status; sleep 30\"]\n\
                 cpus = [0]\n";
    let start = |extra: &[&str], tag: &str| {
        let mut cmd = Command::new(EXE);
        let f = d.join(format!("{tag}.toml"));
        std::fs::write(&f, probe).unwrap();
        cmd.arg("launch")
            .arg(&f)
            .args(["--instance", &instance(tag)])
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        cmd.spawn().unwrap()
    };
    let allowed = |child: std::process::Child| -> String {
        let out = child.wait_with_output().unwrap();
        let so = text(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{so}\n{}", text(&out.stderr));
        so.lines()
            .find_map(|l| l.strip_prefix("[probe] Cpus_allowed_list:"))
            .unwrap_or_else(|| panic!("no affinity printed: {so}"))
            .trim()
            .to_owned()
    };
    assert_eq!(allowed(start(&["--pin"], "pin-on")), "0");
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cpus > 1 {
        assert!(allowed(start(&["--no-pin"], "pin-off")).contains(['-', ',']));
        // Two runs side by side never share a leased CPU: each has one of
        // its own, or (every CPU leased by other runs) any CPU.
        let (a, b) = (start(&[], "lease-a"), start(&[], "lease-b"));
        let (a, b) = (allowed(a), allowed(b));
        let single = |s: &str| s.parse::<usize>().ok();
        assert!(
            single(&a).is_none() || single(&a) != single(&b),
            "both runs on CPU {a}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn no_standby_runs_motion_without_its_shadow() {
    let d = dir("nostandby");
    let repo = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml");
    let names = |extra: &[&str], tag: &str| -> Vec<String> {
        let r = d.join(format!("{tag}.json"));
        let out = Command::new(EXE)
            .args(["launch", repo, "--lockstep", "--duration", "0.1"])
            .args([
                "--instance",
                &instance(tag),
                "--report",
                r.to_str().unwrap(),
            ])
            .args(extra)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let rep = report(&r);
        let procs = rep["processes"].as_array().unwrap();
        procs
            .iter()
            .map(|p| p["name"].as_str().unwrap().to_owned())
            .collect()
    };
    let with = names(&[], "sb-on");
    assert!(with.iter().any(|n| n == "motion-standby"), "{with:?}");
    let without = names(&["--no-standby"], "sb-off");
    assert_eq!(without, ["estimator", "balance", "motion", "simulator"]);
    let _ = std::fs::remove_dir_all(&d);
}

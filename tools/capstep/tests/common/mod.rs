//! Shared by the pipeline tests (log, replay, launch, faults, swap): a real
//! lockstep run of the pipeline (logger, estimator, balance, motion,
//! simulator as separate `capstep node` processes) that writes an MCAP log,
//! and helpers for child processes and launch reports.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use serde_json::Value;

pub const EXE: &str = env!("CARGO_BIN_EXE_capstep");
/// The balance parameters of the test run (not the defaults, so that the
/// recorded params matter for --verify).
pub const BALANCE_PARAMS: &str = r#"{"alpha":0.055}"#;

/// Every process of a launch report but the simulator (which ends the run)
/// was stopped by the launcher and exited with 0.
pub fn assert_layers_stopped_cleanly(rep: &Value) {
    for p in rep["processes"].as_array().unwrap() {
        if p["name"] != "simulator" {
            assert_eq!(
                (p["stopped_by_launcher"].as_bool(), p["code"].as_i64()),
                (Some(true), Some(0)),
                "{p}"
            );
        }
    }
}

/// The control rate of the repository's launch file, Hz. Tests that run it
/// count their cycles from this, not from a literal rate.
pub fn control_hz() -> f64 {
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml");
    let t: toml::Table = std::fs::read_to_string(f).unwrap().parse().unwrap();
    t["control_hz"].as_float().expect("launch.toml: control_hz")
}

/// Every how many cycles the display topics (/tf, /markers) have a message
/// at `control_hz`, by the repository launch file's `display_hz` (50 Hz
/// when it sets none).
pub fn display_every(control_hz: f64) -> u64 {
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml");
    let t: toml::Table = std::fs::read_to_string(f).unwrap().parse().unwrap();
    let hz = t["process"]["logger"]
        .get("params")
        .and_then(|p| p.get("display_hz"))
        .and_then(|v| v.as_float())
        .unwrap_or(50.0);
    ((control_hz / hz).round() as u64).max(1)
}

/// The repository's launch file as text, its relative `scenario` made
/// absolute, so that a variant written elsewhere still finds it (relative
/// paths resolve against the launch file's own directory).
pub fn shipped_launch_text() -> String {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    std::fs::read_to_string(format!("{root}/launch.toml"))
        .unwrap()
        .replace(
            "scenario = \"scenarios/",
            &format!("scenario = \"{root}/scenarios/"),
        )
}

/// Cycles in `seconds` at the repository launch file's control rate.
pub fn cycles_in(seconds: f64) -> u64 {
    (seconds * control_hz()).round() as u64
}

/// Every bus service and node of `inst` still known on this machine (shared
/// memory under /dev/shm and iceoryx2's service files).
pub fn leftovers(inst: &str) -> Vec<String> {
    use iceoryx2::prelude::*;
    let prefix = format!("capstep/{inst}/");
    let mut out = Vec::new();
    ipc::Service::list(iceoryx2::config::Config::global_config(), |s| {
        let name = s.static_details.name().as_str().to_owned();
        if name.starts_with(&prefix) {
            out.push(format!("service {name}"));
        }
        CallbackProgression::Continue
    })
    .unwrap();
    let i = capstep_interfaces::bus::InstanceName::new(inst).unwrap();
    for n in capstep_interfaces::bus::nodes(&i).unwrap() {
        out.push(format!(
            "node {} (pid {}, alive {})",
            n.name, n.pid, n.alive
        ));
    }
    out
}

/// A fresh directory for one test.
pub fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("capstep-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A child process whose stdout and stderr lines arrive on channels.
pub struct Proc {
    pub child: Child,
    pub out: mpsc::Receiver<String>,
    pub err: mpsc::Receiver<String>,
    pub name: String,
}

impl Proc {
    pub fn start(name: &str, args: &[&str]) -> Proc {
        let mut child = Command::new(EXE)
            .args(args)
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        let lines = |r: Box<dyn std::io::Read + Send>| {
            let (tx, rx) = mpsc::channel();
            std::thread::spawn(move || {
                for l in BufReader::new(r).lines().map_while(Result::ok) {
                    if tx.send(l).is_err() {
                        break;
                    }
                }
            });
            rx
        };
        let out = lines(Box::new(child.stdout.take().unwrap()));
        let err = lines(Box::new(child.stderr.take().unwrap()));
        Proc {
            child,
            out,
            err,
            name: name.to_owned(),
        }
    }

    /// Waits for a line containing `want` on stdout (or stderr when `on_err`).
    pub fn expect(&self, want: &str, on_err: bool) {
        let rx = if on_err { &self.err } else { &self.out };
        loop {
            match rx.recv_timeout(Duration::from_secs(30)) {
                Ok(l) if l.contains(want) => return,
                Ok(_) => continue,
                Err(e) => panic!("{}: no line with {want:?}: {e}", self.name),
            }
        }
    }

    pub fn signal(&self, sig: nix::sys::signal::Signal) {
        let pid = nix::unistd::Pid::from_raw(self.child.id() as i32);
        let _ = nix::sys::signal::kill(pid, sig);
    }

    /// Waits for the exit; returns the exit code and the remaining stdout lines.
    pub fn finish(mut self) -> (Option<i32>, Vec<String>, Vec<String>) {
        let status = self.child.wait().unwrap();
        let out: Vec<String> = self.out.iter().collect();
        let err: Vec<String> = self.err.iter().collect();
        (status.code(), out, err)
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What the logger printed at exit: `{"log": {...}}`.
pub fn counts_line(out: &[String]) -> Value {
    let line = out
        .iter()
        .rev()
        .find(|l| l.starts_with("{\"log\""))
        .unwrap_or_else(|| panic!("no counts line in {out:?}"));
    serde_json::from_str::<Value>(line).unwrap()["log"].clone()
}

/// Starts `capstep launch [launch_file] --lockstep` on `instance` with
/// `scenario`, logging to `log` and reporting to `report`; stdout is
/// discarded, stderr piped.
pub fn spawn_lockstep_launch(
    launch_file: Option<&Path>,
    instance: &str,
    scenario: &str,
    log: &Path,
    report: &Path,
) -> Child {
    let mut cmd = Command::new(EXE);
    cmd.arg("launch");
    if let Some(f) = launch_file {
        cmd.arg(f);
    }
    cmd.args(["--lockstep", "--instance", instance, "--scenario", scenario])
        .arg("--log")
        .arg(log)
        .arg("--report")
        .arg(report)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Runs `capstep launch LAUNCH_FILE FLAGS --lockstep --scenario SCENARIO` on
/// instance `<tag>-<pid>`, reporting into `dir`; the exit code and the report
/// (a missing report panics with the launcher's stderr).
pub fn launch_report(
    tag: &str,
    dir: &Path,
    launch_file: &Path,
    scenario: &Path,
    flags: &[&str],
) -> (i32, Value) {
    let report = dir.join("report.json");
    let out = Command::new(EXE)
        .arg("launch")
        .arg(launch_file)
        .args(flags)
        .arg("--lockstep")
        .arg("--scenario")
        .arg(scenario)
        .arg("--report")
        .arg(&report)
        .arg("--instance")
        .arg(format!("{tag}-{}", std::process::id()))
        .output()
        .expect("capstep launch runs");
    let text = std::fs::read_to_string(&report).unwrap_or_else(|e| {
        panic!(
            "no report ({e}); stderr:\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let code = out.status.code().unwrap_or(-1);
    (code, serde_json::from_str(&text).expect("report is JSON"))
}

/// Starts `capstep node logger` on `instance` writing `log` (with `extra`
/// flags) and waits until it is ready.
pub fn start_logger(instance: &str, log: &Path, extra: &[&str]) -> Proc {
    let mut args = vec!["node", "logger", "--instance", instance, "--log"];
    args.push(log.to_str().unwrap());
    args.extend_from_slice(extra);
    let logger = Proc::start("logger", &args);
    logger.expect("ready", false);
    logger
}

/// Runs the whole pipeline in lockstep for `duration` s of sim time with a
/// logger writing `log`; returns the logger's counts line.
pub fn run_pipeline(tag: &str, log: &Path, duration: &str) -> Value {
    let instance = format!("logtest-{tag}-{}", std::process::id());
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/stand.toml");
    let params = format!("balance={BALANCE_PARAMS}");
    let logger = start_logger(
        &instance,
        log,
        &["--lockstep", "--scenario", scenario, "--params", &params],
    );
    let est = Proc::start("estimator", &["node", "estimator", "--instance", &instance]);
    let bal = Proc::start(
        "balance",
        &[
            "node",
            "balance",
            "--instance",
            &instance,
            "--params-json",
            BALANCE_PARAMS,
        ],
    );
    // The motion node runs the balance law in-process for its inner loop,
    // with the balance layer's params (as the launcher passes them).
    let mot = Proc::start(
        "motion",
        &[
            "node",
            "motion",
            "--instance",
            &instance,
            "--balance-params-json",
            BALANCE_PARAMS,
        ],
    );
    est.expect("estimator ready", true);
    bal.expect("balance ready", true);
    mot.expect("motion ready", true);
    let sim = Proc::start(
        "simulator",
        &[
            "node",
            "simulator",
            "--instance",
            &instance,
            "--lockstep",
            "--duration",
            duration,
            "--scenario",
            scenario,
        ],
    );
    let (code, _, err) = sim.finish();
    assert!(
        matches!(code, Some(0) | Some(1)),
        "simulator: {code:?} {err:?}"
    );
    // The layers finish the last cycle; then everyone stops.
    std::thread::sleep(Duration::from_millis(300));
    for p in [&est, &bal, &mot] {
        p.signal(nix::sys::signal::Signal::SIGTERM);
    }
    logger.signal(nix::sys::signal::Signal::SIGTERM);
    let (code, out, err) = logger.finish();
    assert_eq!(code, Some(0), "logger: {err:?}");
    counts_line(&out)
}

/// The continuity of the joint targets and the launcher's events in `log`
/// (tests/swap_continuity.py, read with the Python `mcap` package, not
/// capstep's reader).
pub fn continuity(log: &Path) -> Value {
    python_json("swap_continuity.py", log)
}

/// Whether `python3` can run `imports` (Python statements), after a
/// `pip install -r requirements` (pinned) when it could not at first.
pub fn python_packages(imports: &str, requirements: &str) -> bool {
    let has = || {
        Command::new("python3")
            .args(["-c", imports])
            .status()
            .is_ok_and(|s| s.success())
    };
    has()
        || (Command::new("python3")
            .args(["-m", "pip", "install", "--quiet", "-r", requirements])
            .status()
            .is_ok_and(|s| s.success())
            && has())
}

/// The JSON that the Python script `tests/<script>` prints for `log`. Fails
/// the test when python3 or the packages of
/// tests/clients/requirements.txt are missing: the check never skips.
pub fn python_json(script: &str, log: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(script);
    let need = "python3 with tools/capstep/tests/clients/requirements.txt \
                (python3 -m pip install -r tools/capstep/tests/clients/requirements.txt)";
    let o = Command::new("python3")
        .arg(&script)
        .arg(log)
        .output()
        .unwrap_or_else(|e| panic!("the log check needs {need}: {e}"));
    assert!(
        o.status.success(),
        "the log check needs {need}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// `capstep status --instance INST --json`, if the run answers.
pub fn status(inst: &str) -> Option<Value> {
    let o = Command::new(EXE)
        .args(["status", "--instance", inst, "--json"])
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| serde_json::from_slice(&o.stdout).ok())
        .flatten()
}

/// Waits (at most 60 s) until the run's status satisfies `ok`.
pub fn wait_status(inst: &str, what: &str, ok: impl Fn(&Value) -> bool) -> Value {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(s) = status(inst).filter(|s| ok(s)) {
            return s;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "{what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

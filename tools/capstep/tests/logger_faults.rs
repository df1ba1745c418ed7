//! Faults of the logger during a lockstep walk with pushes (swap-pushes.toml
//! with the shipped launch file, cut to 8 s): stopped (SIGSTOP), killed
//! (SIGKILL), or out of disk space. In each the run goes on to its end, the
//! simulator declares the logger dead instead of waiting for it, and the log
//! is readable up to its last chunk, by capstep's reader (the launcher's
//! report) and by the Python `mcap` package's StreamReader.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use capstep_interfaces::LOG_LAG;
use capstep_simulator::logger_watch::LOGGER_TIMEOUT;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use serde_json::Value;

use common::EXE;

/// Sim time of the run, s.
const DURATION: f64 = 8.0;

/// The simulator's cycle, as the launcher's status sees it.
fn sim_k(s: &Value) -> u64 {
    s["sim"]["k"].as_u64().unwrap_or(0)
}

fn logger_pid(s: &Value) -> Pid {
    let p = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "logger" && p["current"] == true)
        .unwrap_or_else(|| panic!("no logger: {s}"));
    Pid::from_raw(p["pid"].as_u64().unwrap() as i32)
}

struct Walk {
    dir: PathBuf,
    inst: String,
    log: PathBuf,
    report: PathBuf,
    launcher: Child,
}

/// `capstep launch launch.toml --lockstep --scenario swap-pushes.toml
/// --duration 8`, logging to `log` (in the test's directory by default).
fn start_walk(tag: &str, log: Option<&Path>) -> Walk {
    let dir = common::dir(tag);
    let inst = format!("{tag}-{}", std::process::id());
    let log = log.map_or_else(|| dir.join("run.mcap"), Path::to_path_buf);
    let report = dir.join("report.json");
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let launcher = Command::new(EXE)
        .arg("launch")
        .arg(repo.join("launch.toml"))
        .arg("--scenario")
        .arg(repo.join("scenarios/swap-pushes.toml"))
        .args(["--lockstep", "--instance", &inst])
        .args(["--duration", &DURATION.to_string()])
        .arg("--log")
        .arg(&log)
        .arg("--report")
        .arg(&report)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    Walk {
        dir,
        inst,
        log,
        report,
        launcher,
    }
}

impl Walk {
    /// Waits for the launcher; its report and stderr.
    fn finish(self) -> (Value, String, PathBuf) {
        let out = self.launcher.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        let text = std::fs::read_to_string(&self.report)
            .unwrap_or_else(|e| panic!("no report ({e}); stderr:\n{err}"));
        let r: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(out.status.code(), Some(0), "{err}");
        assert_eq!(r["outcome"], "completed", "{err}");
        assert_eq!(r["cycles"], common::cycles_in(DURATION), "{r}");
        assert_eq!(r["fell"], false, "{r}");
        (r, err, self.dir)
    }
}

/// The Python `mcap` StreamReader's view of `log` (tests/read_truncated.py):
/// it needs no summary.
fn python_read(log: &Path) -> Value {
    common::python_json("read_truncated.py", log)
}

/// The last readable cycle (of `/sensors`) of an unfinalized `log`, checked
/// to be the same for the Python reader and for capstep's (the launcher's
/// report `log`), with every cycle topic complete up to it.
fn last_readable(r: &Value, log: &Path) -> u64 {
    let info = &r["log"];
    assert_eq!(info["finalized"], false, "{info}");
    assert_eq!(info["dropped"], 0, "{info}");
    let k = info["last_cycle"]
        .as_u64()
        .unwrap_or_else(|| panic!("{info}"));
    assert_eq!(info["cycles"], k + 1, "{info}");
    let py = python_read(log);
    assert_eq!(py["footer"], false, "{py}");
    assert_eq!(py["last_k"]["/sensors"], k, "{py}");
    // Every cycle topic to its last message, which is of cycle k or (a
    // cycle cut between its messages) k − 1.
    for (topic, last) in py["last_k"].as_object().unwrap() {
        let last = last.as_u64().unwrap();
        assert!(last == k || last + 1 == k, "{topic}: {py}");
        assert_eq!(py["messages"][topic], last + 1, "{topic}: {py}");
    }
    assert_eq!(py["last_k"].as_object().unwrap().len(), 8, "{py}");
    k
}

/// Killed with SIGKILL: the run goes on to its end, and the log is readable
/// up to its last chunk, less than 1 s of sim time short of the kill.
#[test]
fn a_killed_logger_leaves_a_log_readable_to_within_a_second_of_the_kill() {
    let walk = start_walk("killlogger", None);
    let inst = walk.inst.clone();
    let log = walk.log.clone();
    let s = common::wait_status(&inst, "the run starts", |s| {
        sim_k(s) >= common::cycles_in(3.0)
    });
    kill(logger_pid(&s), Signal::SIGKILL).unwrap();
    // The cycle of the kill is at most this.
    let killed = sim_k(&common::status(&inst).expect("status after the kill"));
    let (r, err, dir) = walk.finish();
    assert!(
        err.contains("killed by signal 9 (SIGKILL)); not restarted"),
        "{err}"
    );
    assert_eq!(
        r["log"]["logger_ended"], "killed by signal 9 (SIGKILL)",
        "{r}"
    );
    let last = last_readable(&r, &log);
    assert!(
        last <= killed && killed - last <= common::cycles_in(1.0),
        "last readable cycle {last}, killed by cycle {killed}"
    );
    // The simulator went on without waiting once it needed the dead
    // logger's LogAck.
    let l = &r["logger"];
    assert_eq!(l["cause"], "exited", "{l}");
    let acked = l["last_ack"].as_u64().unwrap();
    // (The simulator may miss the very last LogAck, sent as it was killed.)
    assert!(
        acked + common::cycles_in(0.1) >= last && acked <= killed,
        "{l}"
    );
    assert_eq!(l["waited_for"], acked + 1, "{l}");
    assert_eq!(l["cycle"], acked + 1 + LOG_LAG, "{l}");
    eprintln!(
        "killed by cycle {killed}, last readable {last}, declared dead at {}",
        l["cycle"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Stopped with SIGSTOP: the simulator waits LOGGER_TIMEOUT once, declares
/// the logger dead and runs on; the logger, continued, records the rest of
/// the run and counts what it lost meanwhile.
#[test]
fn a_stalled_logger_is_declared_dead_after_the_timeout_and_the_run_goes_on() {
    let walk = start_walk("stoplogger", None);
    let inst = walk.inst.clone();
    let s = common::wait_status(&inst, "the run starts", |s| {
        sim_k(s) >= common::cycles_in(2.0)
    });
    let logger = logger_pid(&s);
    kill(logger, Signal::SIGSTOP).unwrap();
    let stopped_at = Instant::now();
    let k0 = sim_k(&common::status(&inst).expect("status"));
    // The simulator gets LOG_LAG cycles ahead, waits, then goes on, past
    // what the logger's subscribers can hold (512 cycles).
    let s = common::wait_status(&inst, "the run goes on without the logger", |s| {
        sim_k(s) > k0 + 512 + common::cycles_in(0.5)
    });
    let waited = stopped_at.elapsed();
    kill(logger, Signal::SIGCONT).unwrap();
    let k1 = sim_k(&s);
    let (r, _, dir) = walk.finish();
    let l = &r["logger"];
    assert_eq!(l["cause"], "stalled", "{l}");
    let acked = l["last_ack"].as_u64().unwrap();
    assert!(
        acked <= k0 && k0 - acked <= common::cycles_in(1.0),
        "{l} {k0}"
    );
    assert_eq!(l["cycle"], acked + 1 + LOG_LAG, "{l}");
    assert!(l["cycle"].as_u64() < Some(k1), "{l} {k1}");
    assert!(
        waited >= LOGGER_TIMEOUT && waited < LOGGER_TIMEOUT + Duration::from_secs(5),
        "{waited:?}"
    );
    // Continued, the logger finalized the file; it lost what the bus could
    // not hold while it was stopped, and nothing after.
    let info = &r["log"];
    assert_eq!(info["finalized"], true, "{info}");
    let n = common::cycles_in(DURATION) + 1;
    let cycles = info["cycles"].as_u64().unwrap();
    assert!(cycles < n && cycles > n / 2, "{info}");
    assert!(info["dropped"].as_u64() > Some(0), "{info}");
    eprintln!(
        "stopped at cycle {k0}, declared dead at {} after {waited:?}; {cycles} of {n} cycles logged",
        l["cycle"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tmpfs mounted for one test, unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, size: &str) -> Self {
        std::fs::create_dir_all(at).unwrap();
        let o = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .output()
            .unwrap_or_else(|e| panic!("mount a tmpfs (needs root): {e}"));
        assert!(
            o.status.success(),
            "mount a {size} tmpfs on {} (needs root): {}",
            at.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        Tmpfs(at.to_owned())
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let ok = Command::new("umount").arg(&self.0).status();
        if !ok.is_ok_and(|s| s.success()) {
            // Still busy (a process of a failed test): detach it now.
            let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        }
    }
}

/// The log's file system fills: the logger stops writing, exits 3, the run
/// goes on, and the report says what happened and how much is readable.
#[test]
fn a_full_disk_stops_the_logger_cleanly_and_the_run_goes_on() {
    let d = common::dir("diskfull-mnt");
    // The 8 s run logs about 2 MB: a 1 MiB file system fills at about 4 s.
    let size: u64 = 1 << 20;
    let mnt = Tmpfs::mount(&d.join("mnt"), "1m");
    let log = mnt.0.join("run.mcap");
    let walk = start_walk("diskfull", Some(&log));
    let (r, err, dir) = walk.finish();
    assert!(err.contains("No space left on device"), "{err}");
    let p: Vec<&Value> = r["processes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["name"] == "logger")
        .collect();
    assert_eq!(p.len(), 1, "{r}");
    assert_eq!(
        p[0]["code"],
        i64::from(capstep_interfaces::exit::LOG_DISK_FULL)
    );
    assert_eq!(p[0]["stopped_by_launcher"], false);
    let info = &r["log"];
    assert_eq!(
        info["logger_ended"], "exit status 3: its disk is full",
        "{info}"
    );
    let bytes = info["bytes"].as_u64().unwrap();
    assert!(bytes <= size && bytes > size - (64 << 10), "{info}");
    let last = last_readable(&r, &log);
    // The logger recorded up to `acked` when it failed; what is readable
    // is less than 1 s short of that.
    let l = &r["logger"];
    assert_eq!(l["cause"], "exited", "{l}");
    let acked = l["last_ack"].as_u64().unwrap();
    assert!(
        last <= acked + common::cycles_in(0.1) && last + common::cycles_in(1.0) >= acked,
        "last readable {last}, acked {acked}"
    );
    assert!(acked < common::cycles_in(DURATION * 0.75), "{l}");
    eprintln!("disk full after cycle {acked}; last readable {last}; {bytes} bytes");
    drop(mnt);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&d);
}

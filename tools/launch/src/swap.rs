//! The launcher's side of a hot-swap: start the replacement motion process
//! as a supervised child, follow the handshake on the bus (see
//! `capstep_motion::handover`), and answer the `capstep swap` client.

use std::ffi::OsString;
use std::path::PathBuf;
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

use capstep_interfaces::{
    Handover, HANDOVER_ABORT, HANDOVER_ACCEPT, HANDOVER_ACTIVE, HANDOVER_READY,
};
use serde::{Deserialize, Serialize};

use super::plan::Planned;

/// How long the old process may take to exit after the new one is active
/// (it waits for the logger first).
pub const OLD_EXIT_WAIT: Duration = Duration::from_secs(8);

/// One swap, for the report's `swap_log`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwapRecord {
    pub process: String,
    pub ok: bool,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    pub old_pid: u32,
    pub new_pid: u32,
    /// First cycle of the new process.
    pub k: Option<u64>,
    /// Sim time at that cycle, s.
    pub at: Option<f64>,
    /// From the new process's READY: cycles shadowed, exact matches, largest
    /// joint-target difference to the old process while shadowing (rad).
    pub shadowed: u32,
    pub matched: u32,
    pub dq_max: f64,
    /// Wall time from the request to the old process's exit, s.
    pub wall_s: f64,
}

/// A swap in progress.
pub struct SwapJob {
    pub process: String,
    pub reply: Sender<serde_json::Value>,
    pub old_pid: u32,
    pub new_pid: u32,
    pub started: Instant,
    pub timeout: Duration,
    pub ready: Option<Handover>,
    pub accepted: Option<u64>,
    pub active: Option<u64>,
    pub active_since: Option<Instant>,
    pub aborted: Option<u64>,
}

impl SwapJob {
    /// Takes in the handshake messages that concern this swap.
    pub fn observe(&mut self, msgs: &[Handover]) {
        for h in msgs {
            match h.phase {
                HANDOVER_READY if h.pid == self.new_pid => self.ready = Some(*h),
                HANDOVER_ACCEPT if self.ready.is_some_and(|r| r.generation == h.generation) => {
                    self.accepted = Some(h.k)
                }
                HANDOVER_ACTIVE if h.pid == self.new_pid => {
                    self.active = Some(h.k);
                    self.active_since.get_or_insert_with(Instant::now);
                }
                HANDOVER_ABORT if self.ready.is_some_and(|r| r.generation == h.generation) => {
                    self.aborted = Some(h.k)
                }
                _ => {}
            }
        }
    }

    /// The record of this swap, ended with `error` (or success).
    pub fn record(&self, error: Option<String>, at: Option<f64>) -> SwapRecord {
        let r = self.ready.unwrap_or_default();
        SwapRecord {
            process: self.process.clone(),
            ok: error.is_none(),
            error,
            old_pid: self.old_pid,
            new_pid: self.new_pid,
            k: self.active,
            at,
            shadowed: r.shadowed,
            matched: r.matched,
            dq_max: r.dq_max,
            wall_s: self.started.elapsed().as_secs_f64(),
        }
    }

    /// Why the swap has failed by now (timeouts, ABORT), if it has.
    pub fn failure(&self) -> Option<String> {
        if let Some(k) = self.aborted {
            return Some(format!(
                "the running process resumed at cycle {k}: the new one did not take over"
            ));
        }
        if self.active.is_none() && self.started.elapsed() > self.timeout {
            return Some(format!(
                "the new process did not take over within {:.1} s ({})",
                self.timeout.as_secs_f64(),
                match (self.ready, self.accepted) {
                    (None, _) =>
                        "it never reported ready: no MotionState, or it could not keep in step",
                    (Some(_), None) => "ready, but the running process did not accept",
                    (Some(_), Some(_)) => "accepted, but it did not publish",
                }
            ));
        }
        None
    }
}

/// The replacement's command line: `base` (the running process's plan) with
/// `--takeover` (a capstep node), or with another program, or exactly `argv`
/// when it names arguments too; `params_json` replaces `--params-json`.
pub fn replacement(
    base: &Planned,
    argv: Option<&[String]>,
    params_json: Option<&str>,
) -> Result<Planned, String> {
    let mut p = base.clone();
    match argv {
        Some([]) => return Err("an empty program".into()),
        Some([program, rest @ ..]) if !rest.is_empty() => {
            p.program = resolve(program)?;
            p.args = rest.iter().map(OsString::from).collect();
            p.is_node = false;
        }
        Some([program]) => {
            p.program = resolve(program)?;
            p.args.push("--takeover".into());
        }
        _ => p.args.push("--takeover".into()),
    }
    if let Some(j) = params_json {
        serde_json::from_str::<serde_json::Value>(j).map_err(|e| format!("--params-json: {e}"))?;
        match p.args.iter().position(|a| a == "--params-json") {
            Some(i) if i + 1 < p.args.len() => p.args[i + 1] = j.into(),
            _ => {
                p.args.push("--params-json".into());
                p.args.push(j.into());
            }
        }
    }
    Ok(p)
}

fn resolve(program: &str) -> Result<PathBuf, String> {
    let dir = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
    let p = PathBuf::from(program);
    let found = if p.is_absolute() {
        super::plan::resolve_program(program, std::path::Path::new("/"))
    } else {
        super::plan::resolve_program(program, &dir)
    };
    found.ok_or_else(|| {
        format!("program '{program}' not found (not an executable file, nor on PATH)")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The motion process of a launch file, as the launcher plans it.
    fn base() -> Planned {
        let cfg = crate::LaunchConfig::parse(
            "t.toml",
            std::path::Path::new("."),
            "[process.motion]\n[process.motion.params]\nxi = 0.1\n",
        )
        .unwrap();
        let settings = crate::plan::RunSettings {
            instance: "t".into(),
            control_hz: 100.0,
            physics_hz: 1000.0,
            mode: crate::config::Mode::Lockstep,
            scenario: None,
            duration: None,
            sim_report: "r.json".into(),
            log: None,
            foxglove: None,
            nodes: Vec::new(),
            pin: crate::plan::Pin::Off,
        };
        let mut p = crate::plan::plan(&cfg, &settings, std::path::Path::new("/bin/sh"))
            .unwrap()
            .remove(0);
        assert_eq!(p.args[0], "node");
        p.args.retain(|a| a != "--lockstep");
        p
    }

    #[test]
    fn the_replacement_takes_over_with_the_running_process_arguments() {
        let p = replacement(&base(), None, None).unwrap();
        assert_eq!(p.args.last().unwrap(), "--takeover");
        let n = base().args.len();
        let p = replacement(&base(), None, Some(r#"{"xi":0.2}"#)).unwrap();
        let i = p.args.iter().position(|a| a == "--params-json").unwrap();
        assert_eq!(p.args[i + 1], r#"{"xi":0.2}"#);
        assert_eq!(p.args.len(), n + 1);
        let p = replacement(&base(), Some(&["sh".into()]), None).unwrap();
        assert!(p.program.ends_with("sh") && p.args.len() == n + 1);
        let p = replacement(
            &base(),
            Some(&["sh".into(), "-c".into(), "exit 3".into()]),
            None,
        )
        .unwrap();
        assert_eq!(p.args, ["-c", "exit 3"]);
        let e = replacement(&base(), Some(&["/no/such/capstep".into()]), None).unwrap_err();
        assert!(e.contains("not found"), "{e}");
        assert!(replacement(&base(), None, Some("{")).is_err());
    }

    #[test]
    fn the_job_follows_the_handshake_and_times_out() {
        let (tx, _rx) = std::sync::mpsc::channel();
        let mut job = SwapJob {
            process: "motion".into(),
            reply: tx,
            old_pid: 10,
            new_pid: 11,
            started: Instant::now(),
            timeout: Duration::from_millis(30),
            ready: None,
            accepted: None,
            active: None,
            active_since: None,
            aborted: None,
        };
        let h = |phase, pid, k| Handover {
            phase,
            generation: 4,
            k,
            pid,
            ..Handover::default()
        };
        job.observe(&[h(HANDOVER_READY, 99, 5), h(HANDOVER_ACCEPT, 10, 7)]);
        assert_eq!((job.ready, job.accepted), (None, None));
        job.observe(&[h(HANDOVER_READY, 11, 5), h(HANDOVER_ACCEPT, 10, 7)]);
        assert_eq!(job.accepted, Some(7));
        assert_eq!(job.failure(), None);
        std::thread::sleep(Duration::from_millis(40));
        assert!(job.failure().unwrap().contains("accepted, but"));
        job.observe(&[h(HANDOVER_ACTIVE, 11, 7)]);
        assert_eq!(job.failure(), None);
        let r = job.record(None, Some(1.5));
        assert!(r.ok && r.k == Some(7) && r.new_pid == 11);
    }
}

//! A scenario's `[[process_fault]]`s, carried out by the supervisor at
//! their sim time: `stall` (SIGSTOP, SIGCONT after `duration` s of wall
//! time if the process still runs), `kill` (SIGKILL). A `delay` is handed
//! to the process at its start ([`DelayFaults`] in its environment) and
//! only recorded here.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use capstep_interfaces::scenario::{DelayFaults, ProcessFault, ProcessFaultKind};
use nix::sys::signal::{killpg, Signal};
use serde::{Deserialize, Serialize};

use super::child::Running;
use super::plan::Planned;

/// One fault, for the report's `process_faults`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultRecord {
    pub process: String,
    pub kind: String,
    /// The scenario's time, s.
    pub at: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_ms: Option<f64>,
    /// Sim time and cycle of the last Sensors seen when it was applied.
    pub applied_at: Option<f64>,
    pub cycle: Option<u64>,
    /// The process it was applied to (0: none was running).
    pub pid: u32,
    /// What became of it: "continued after 2.000 s", "gone before its
    /// SIGCONT (stalled)", "killed", "no such process running".
    pub outcome: String,
}

/// A stalled process waiting for its SIGCONT.
struct Stopped {
    pid: u32,
    until: Instant,
    since: Instant,
    record: usize,
}

/// The faults still to come and the processes stopped.
pub struct Faults {
    pending: VecDeque<ProcessFault>,
    stopped: Vec<Stopped>,
    /// Pid that got each process's delays at its start.
    delayed: Vec<(String, u32)>,
    pub records: Vec<FaultRecord>,
}

impl Faults {
    pub fn new(faults: &[ProcessFault]) -> Self {
        Self {
            pending: faults.iter().cloned().collect(),
            stopped: Vec::new(),
            delayed: Vec::new(),
            records: Vec::new(),
        }
    }

    /// `p` as started first: with its delays in its environment (a
    /// restarted process or a standby starts without them).
    pub fn first_start(faults: &[ProcessFault], p: &Planned) -> Planned {
        let d = DelayFaults::of(faults, &p.name);
        let mut p = p.clone();
        if !d.is_empty() && p.is_node {
            p.env.insert(DelayFaults::ENV.to_owned(), d.encode());
        }
        p
    }

    /// Faults still to come, or stalls to end.
    pub fn active(&self) -> bool {
        !self.pending.is_empty() || !self.stopped.is_empty()
    }

    /// `pid` was started with `name`'s delays.
    pub fn started(&mut self, name: &str, pid: u32) {
        self.delayed.push((name.to_owned(), pid));
    }

    /// Applies what is due at sim time `t` (cycle `k`) and continues the
    /// stalls that are over. Returns the faults applied, for the events.
    pub fn tick(
        &mut self,
        t: Option<f64>,
        k: Option<u64>,
        children: &mut [Running],
    ) -> Vec<(FaultRecord, u8)> {
        let mut applied = Vec::new();
        self.continue_stalls(children);
        let Some(now_t) = t else { return applied };
        while self.pending.front().is_some_and(|f| f.at <= now_t) {
            let f = self.pending.pop_front().expect("front");
            for c in children.iter_mut() {
                c.poll();
            }
            let live = children
                .iter()
                .rfind(|c| c.name == f.process && c.is_live());
            let pid = live.as_ref().map_or(0, |c| c.child.id());
            let (duration_s, delay_ms) = match f.kind {
                ProcessFaultKind::Stall { duration } => (Some(duration), None),
                ProcessFaultKind::Kill => (None, None),
                ProcessFaultKind::Delay { duration, delay_ms } => (Some(duration), Some(delay_ms)),
            };
            let mut rec = FaultRecord {
                process: f.process.clone(),
                kind: f.kind.name().to_owned(),
                at: f.at,
                duration_s,
                delay_ms,
                applied_at: t,
                cycle: k,
                pid,
                outcome: String::new(),
            };
            let code = match f.kind {
                ProcessFaultKind::Stall { .. } => 1,
                ProcessFaultKind::Kill => 2,
                ProcessFaultKind::Delay { .. } => 3,
            };
            rec.outcome = match (live, f.kind) {
                (None, _) => "no such process running".into(),
                (Some(c), ProcessFaultKind::Stall { duration }) => {
                    match killpg(c.pid(), Signal::SIGSTOP) {
                        Ok(()) => {
                            let now = Instant::now();
                            self.stopped.push(Stopped {
                                pid,
                                until: now + Duration::from_secs_f64(duration),
                                since: now,
                                record: self.records.len(),
                            });
                            "stopped".into()
                        }
                        Err(e) => format!("SIGSTOP failed: {e}"),
                    }
                }
                (Some(c), ProcessFaultKind::Kill) => match killpg(c.pid(), Signal::SIGKILL) {
                    Ok(()) => "killed".into(),
                    Err(e) => format!("SIGKILL failed: {e}"),
                },
                (Some(_), ProcessFaultKind::Delay { .. }) => {
                    if self
                        .delayed
                        .iter()
                        .any(|(n, p)| *n == f.process && *p == pid)
                    {
                        "delayed".into()
                    } else {
                        "not applied: the process started with it was replaced".into()
                    }
                }
            };
            self.records.push(rec.clone());
            applied.push((rec, code));
        }
        applied
    }

    /// SIGCONT to each stall that is over, if its process still runs.
    fn continue_stalls(&mut self, children: &mut [Running]) {
        let now = Instant::now();
        let (due, wait): (Vec<_>, Vec<_>) = std::mem::take(&mut self.stopped)
            .into_iter()
            .partition(|s| s.until <= now);
        self.stopped = wait;
        for s in due {
            let mut c = children.iter_mut().find(|c| c.child.id() == s.pid);
            if c.as_mut().is_some_and(|c| c.poll()) {
                c = None;
            }
            let outcome = match c {
                Some(c) => match killpg(c.pid(), Signal::SIGCONT) {
                    Ok(()) => format!("continued after {:.3} s", s.since.elapsed().as_secs_f64()),
                    Err(e) => format!("SIGCONT failed: {e}"),
                },
                _ => "gone before its SIGCONT".into(),
            };
            self.records[s.record].outcome = outcome;
        }
    }

    /// The run ends: continue what is still stopped, so it can be stopped.
    pub fn finish(&mut self, children: &mut [Running]) {
        for s in &mut self.stopped {
            s.until = Instant::now();
        }
        self.continue_stalls(children);
    }
}

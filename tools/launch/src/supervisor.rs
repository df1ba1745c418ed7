//! Supervision while the run goes on: restart policies, hot-swaps and the
//! control socket's requests, one [`Supervisor::tick`] at a time.
//!
//! A process that ends unexpectedly is reported with its exit status or
//! signal; its bus resources are removed at once (so that the others stop
//! counting its publishers: motion then runs its inner loop instead of
//! waiting for a plan), and it is restarted as its policy says. A restarted
//! motion layer gets `--takeover-state` with the last MotionState seen;
//! with a standby ([`super::standby`]), the standby, which has already
//! published the cycle motion died in, becomes motion and a new standby is
//! started.
//!
//! The watchdog ([`super::watchdog`]) kills a layer that has owed its output
//! for `watchdog_cycles` periods; its restart policy then acts as for a
//! crash, with the cause "stalled". A scenario's process faults
//! ([`super::faults`]) are applied here at their sim time.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use capstep_interfaces::scenario::ProcessFault;
use capstep_interfaces::{
    exit, ProcessEvent, EVENT_EXITED, EVENT_FAULT, EVENT_RESTARTED, EVENT_STALLED, EVENT_SWAPPED,
    EVENT_SWAP_FAILED, HANDOVER_FENCED,
};
use nix::sys::signal::{killpg, Signal};
use serde_json::json;

use super::child::{describe_exit, spawn, Running};
use super::cleanup::clean_instance;
use super::config::{LaunchConfig, Mode};
use super::control::{self, Incoming, Request, Server};
use super::faults::Faults;
use super::monitor::Monitor;
use super::output::Console;
use super::plan::{Planned, SIMULATOR};
use super::restart::{code_and_signal, Decision, History, Policy, RestartRecord};
use super::standby::{Standby, STANDBY};
use super::swap::{replacement, SwapJob, SwapRecord, OLD_EXIT_WAIT};
use super::watchdog::{Stall, Watchdog};

/// The supervisor's tick with a watchdog or process faults (a stall is
/// declared within 2 ms of its limit: 10-12 ms at 200 Hz, under 3 cycles),
/// and without.
const FAST_TICK: Duration = Duration::from_millis(2);
const TICK: Duration = Duration::from_millis(20);
/// Longest wait for a process killed by the watchdog to be reaped.
const KILL_WAIT: Duration = Duration::from_secs(1);

/// A restart waiting for its backoff.
struct Pending {
    name: String,
    due: Instant,
    record: RestartRecord,
    seen: Instant,
}

/// The supervisor's state across ticks.
pub struct Supervisor {
    planned: Vec<Planned>,
    policies: BTreeMap<String, Policy>,
    console: Arc<Console>,
    instance: String,
    monitor: Option<Monitor>,
    control: Option<Server>,
    pending: Vec<Pending>,
    job: Option<SwapJob>,
    /// When each process was restarted (a standby's takeover counts).
    restart_history: BTreeMap<String, History>,
    /// Motion's hot standby, when the launch file asks for one.
    standby: Option<Standby>,
    watchdog: Option<Watchdog>,
    /// Pids the watchdog killed, and why.
    stalls: BTreeMap<u32, Stall>,
    /// Fences by the standby (its pid) seen before motion's death: cause
    /// and detection time.
    fences: BTreeMap<u32, (String, f64)>,
    /// When each process's last death was seen (for `back_after_s`).
    died: BTreeMap<String, Instant>,
    pub faults: Faults,
    pub restarts: Vec<RestartRecord>,
    pub swaps: Vec<SwapRecord>,
}

impl Supervisor {
    pub fn new(
        cfg: &LaunchConfig,
        planned: &[Planned],
        instance: &str,
        mode: Mode,
        faults: &[ProcessFault],
        console: Arc<Console>,
    ) -> Self {
        let policies = cfg
            .processes
            .iter()
            .map(|p| {
                (
                    p.name.clone(),
                    Policy {
                        restart: p.restart,
                        max_restarts: p.max_restarts,
                        window: (p.restart_window_s > 0.0)
                            .then(|| Duration::from_secs_f64(p.restart_window_s)),
                        backoff: Duration::from_millis(p.backoff_ms),
                    },
                )
            })
            .collect::<BTreeMap<_, _>>();
        let standby = policies.get("motion").and_then(|p| Standby::of(planned, p));
        let control = match Server::start(instance) {
            Ok(s) => Some(s),
            Err(e) => {
                console.note(&format!(
                    "no control socket (capstep swap/status will not reach this run): {e}"
                ));
                None
            }
        };
        Self {
            planned: planned.to_vec(),
            policies,
            console,
            instance: instance.to_owned(),
            monitor: None,
            control,
            pending: Vec::new(),
            job: None,
            restart_history: BTreeMap::new(),
            standby,
            watchdog: Watchdog::new(
                cfg.watchdog_cycles,
                Duration::from_secs_f64(1.0 / cfg.control_hz),
                mode == Mode::Lockstep,
            ),
            stalls: BTreeMap::new(),
            fences: BTreeMap::new(),
            died: BTreeMap::new(),
            faults: Faults::new(faults),
            restarts: Vec::new(),
            swaps: Vec::new(),
        }
    }

    /// How often [`Supervisor::tick`] is to be called.
    pub fn tick_period(&self) -> Duration {
        if self.watchdog.is_some() || self.faults.active() {
            FAST_TICK
        } else {
            TICK
        }
    }

    /// Opens the bus ports (once the processes are up: the services exist).
    pub fn open_bus(&mut self) {
        match Monitor::open(&self.instance) {
            Ok(m) => self.monitor = Some(m),
            Err(e) => self
                .console
                .note(&format!("supervisor: no bus monitor: {e}")),
        }
    }

    /// Leaves the bus (before the final cleanup of the instance).
    pub fn close_bus(&mut self) {
        self.monitor = None;
    }

    /// Restarts of `name` in the whole run.
    fn restarts_of(&self, name: &str) -> u64 {
        self.restart_history.get(name).map_or(0, History::total)
    }

    /// Records a restart of `name` now (a standby's takeover counts).
    fn count_restart(&mut self, name: &str) {
        self.restart_history
            .entry(name.to_owned())
            .or_default()
            .push(Instant::now());
    }

    fn now(&self) -> (Option<f64>, Option<u64>) {
        let h = self.monitor.as_ref().and_then(|m| m.now);
        (h.map(|h| h.t), h.map(|h| h.k))
    }

    fn event(&self, kind: u8, name: &str, pid: u32, old_pid: u32, exit: Option<(i32, i32)>) {
        if let Some(m) = &self.monitor {
            let (code, signal) = exit.unwrap_or((0, 0));
            m.event(ProcessEvent {
                kind,
                process: ProcessEvent::name_bytes(name),
                pid,
                old_pid,
                code,
                signal,
                restarts: self.restarts_of(name) as u32,
                ..ProcessEvent::default()
            });
        }
    }

    /// One supervision step: exits, restarts, the swap, requests. Returns
    /// why the run must end, if it must (a process failed for good).
    pub fn tick(&mut self, children: &mut Vec<Running>) -> Option<String> {
        let msgs = self.monitor.as_mut().map(|m| m.poll()).unwrap_or_default();
        if let Some(job) = self.job.as_mut() {
            job.observe(&msgs);
        }
        self.fenced(&msgs);
        self.apply_faults(children);
        self.watch(children);
        for i in 0..children.len() {
            if children[i].retired.is_some() || children[i].name == SIMULATOR || !children[i].poll()
            {
                continue;
            }
            if let Some(why) = self.exited(children, i) {
                return Some(why);
            }
        }
        self.swap_progress(children);
        if let Some(why) = self.due_restarts(children) {
            return Some(why);
        }
        self.keep_standby(children);
        let incoming: Vec<Incoming> = self
            .control
            .as_ref()
            .map(|c| c.requests.try_iter().collect())
            .unwrap_or_default();
        for r in incoming {
            self.request(r, children);
        }
        None
    }

    /// Child `i` has exited: a swap's end, or a failure to act on.
    fn exited(&mut self, children: &mut [Running], i: usize) -> Option<String> {
        let st = children[i].exit.expect("polled");
        let pid = children[i].child.id();
        let name = children[i].name.clone();
        let stall = self.stalls.remove(&pid);
        let how = match &stall {
            Some(s) => format!(
                "stalled: cycle {} unanswered for {:.1} ms; killed by the watchdog",
                s.cycle,
                s.owed_for.as_secs_f64() * 1e3
            ),
            None => describe_exit(&st),
        };
        if let Some(w) = self.watchdog.as_mut() {
            let last = self
                .monitor
                .as_ref()
                .and_then(|m| m.last_cycle.get(name.as_str()).copied());
            w.disarm(&name, last);
        }
        self.died.insert(name.clone(), Instant::now());
        if let Some(job) = &self.job {
            if pid == job.new_pid && job.active.is_none() {
                children[i].retired = Some("swap failed".into());
                self.fail_swap(format!("the new process exited ({how}) before taking over"));
                return None;
            }
            if pid == job.old_pid && job.active.is_some() && st.success() {
                children[i].retired = Some("swapped out".into());
                self.finish_swap();
                return None;
            }
            if pid == job.old_pid {
                // The running process died mid-swap: the new one cannot take
                // over from it; the restart policy decides.
                let new = job.new_pid;
                if let Some(c) = children.iter_mut().find(|c| c.child.id() == new) {
                    c.retired = Some("swap failed".into());
                    let _ = killpg(c.pid(), Signal::SIGTERM);
                }
                self.fail_swap(format!("the running process died during the swap ({how})"));
            }
        }
        if name == STANDBY {
            children[i].retired = Some(format!("standby exited: {how}"));
            self.console
                .note(&format!("motion's standby (pid {pid}) exited ({how})"));
            if let Err(e) = clean_instance(&self.instance) {
                self.console.note(&format!("bus cleanup after {name}: {e}"));
            }
            return None;
        }
        // Its last MotionState before its resources go (and what came on
        // the handover topic meanwhile).
        if let Some(m) = self.monitor.as_mut() {
            let msgs = m.poll();
            if let Some(job) = self.job.as_mut() {
                job.observe(&msgs);
            }
            self.fenced(&msgs);
        }
        if let Err(e) = clean_instance(&self.instance) {
            self.console.note(&format!("bus cleanup after {name}: {e}"));
        }
        self.event(EVENT_EXITED, &name, pid, 0, Some(code_and_signal(&st)));
        let (at, cycle) = self.now();
        let policy = self.policies.get(&name).copied().unwrap_or(Policy {
            restart: super::config::Restart::Never,
            max_restarts: 0,
            window: None,
            backoff: Duration::ZERO,
        });
        let count = self
            .restart_history
            .get(&name)
            .map_or(0, |h| h.counted(policy.window, Instant::now()));
        let at_text = at.map_or_else(String::new, |t| format!(" at sim time {t:.3} s"));
        let decision = match policy.decide(&st, count) {
            // A new logger would start the log file over, and the run does
            // not depend on one: it goes on without (the lockstep simulator
            // stops waiting for a logger that has gone).
            _ if name == super::node_flags::LOGGER => {
                let why = match st.code() {
                    Some(c) if c == i32::from(exit::LOG_DISK_FULL) => {
                        "its disk is full; the log ends at its last complete chunk"
                    }
                    _ => "the log ends at its last complete chunk",
                };
                self.console.note(&format!(
                    "the logger is not restarted ({why}): the run goes on without a log"
                ));
                Decision::LetGo
            }
            d => d,
        };
        if matches!(decision, Decision::Restart(_)) && name == "motion" && self.job.is_none() {
            if let Some(j) = children
                .iter()
                .position(|c| c.name == STANDBY && c.is_live())
            {
                children[i].retired = Some(format!("died: {how}; its standby took over"));
                let standby = children[j].child.id();
                let (how, detection) = match self.fences.remove(&standby) {
                    Some((cause, late)) => (cause, Some(late)),
                    None => (how, stall.map(|s| s.owed_for.as_secs_f64())),
                };
                self.promote(children, j, pid, how, at, cycle);
                if let Some(r) = self.restarts.last_mut() {
                    r.detection_s = detection;
                }
                return None;
            }
        }
        match decision {
            Decision::Restart(backoff) => {
                self.console.note(&format!(
                    "{name} (pid {pid}) died{at_text}: {how}; restarting in {} ms (restart {})",
                    backoff.as_millis(),
                    self.restarts_of(&name) + 1
                ));
                children[i].retired = Some(format!("died: {how}; restarted"));
                self.pending.push(Pending {
                    name: name.clone(),
                    due: Instant::now() + backoff,
                    seen: Instant::now(),
                    record: RestartRecord {
                        process: name,
                        at,
                        cycle,
                        cause: how,
                        old_pid: pid,
                        new_pid: 0,
                        downtime_s: 0.0,
                        detection_s: stall.map(|s| s.owed_for.as_secs_f64()),
                        back_after_s: None,
                    },
                });
                None
            }
            Decision::LetGo => {
                self.console.note(&format!(
                    "{name} (pid {pid}) exited{at_text} ({how}); not restarted"
                ));
                children[i].retired = Some("exited".into());
                None
            }
            Decision::Fail(why) => Some(format!(
                "{name} exited unexpectedly ({how}){at_text}; {why}"
            )),
        }
    }

    /// The watchdog's look: a stalled layer is killed (SIGKILL to its
    /// group) and reaped, then handled as a death ([`Self::exited`]).
    fn watch(&mut self, children: &mut [Running]) {
        let (Some(w), Some(m)) = (self.watchdog.as_mut(), self.monitor.as_ref()) else {
            return;
        };
        if self.job.is_some() {
            return;
        }
        let seen = w.observe(Instant::now(), &m.last_cycle);
        for p in seen.back {
            let since = self.died.get(p).map(|t| t.elapsed().as_secs_f64());
            if let Some(r) = self
                .restarts
                .iter_mut()
                .rev()
                .find(|r| r.process == p && r.new_pid != 0 && r.back_after_s.is_none())
            {
                r.back_after_s = since;
            }
        }
        let Some(stall) = seen.stall else { return };
        let Some(i) = children
            .iter()
            .rposition(|c| c.name == stall.process && c.is_live())
        else {
            return;
        };
        let pid = children[i].child.id();
        self.console.note(&format!(
            "watchdog: {} (pid {pid}) stalled: cycle {} unanswered for {:.1} ms (limit {:.1} ms); killing it",
            stall.process,
            stall.cycle,
            stall.owed_for.as_secs_f64() * 1e3,
            w.limit().as_secs_f64() * 1e3
        ));
        self.stalls.insert(pid, stall);
        self.event(EVENT_STALLED, stall.process, pid, 0, None);
        let _ = killpg(children[i].pid(), Signal::SIGKILL);
        let t0 = Instant::now();
        while !children[i].poll() && t0.elapsed() < KILL_WAIT {
            std::thread::sleep(Duration::from_micros(200));
        }
        // Not reaped yet: the next tick's poll finds the exit.
    }

    /// Motion's standby fenced the process it watched (a stall in realtime):
    /// the promotion's record, made when the death was seen, gets the cause.
    fn fenced(&mut self, msgs: &[capstep_interfaces::Handover]) {
        for h in msgs.iter().filter(|h| h.phase == HANDOVER_FENCED) {
            let cause = format!(
                "stalled: JointTargets[{}] not published {:.2} ms after its Sensors; fenced (SIGKILL) by its standby",
                h.k,
                h.late_s * 1e3
            );
            self.console
                .note(&format!("motion's standby (pid {}): {cause}", h.pid));
            match self
                .restarts
                .iter_mut()
                .rev()
                .find(|r| r.process == "motion" && r.new_pid == h.pid)
            {
                Some(r) => {
                    r.cause = cause;
                    r.detection_s = Some(h.late_s);
                }
                None => {
                    self.fences.insert(h.pid, (cause, h.late_s));
                }
            }
        }
    }

    /// Applies the scenario's process faults that are due.
    fn apply_faults(&mut self, children: &mut [Running]) {
        let (t, k) = self.now();
        for (rec, code) in self.faults.tick(t, k, children) {
            self.console.note(&format!(
                "process fault at sim time {:.3} s: {} of {} (pid {}): {}",
                rec.applied_at.unwrap_or(rec.at),
                rec.kind,
                rec.process,
                rec.pid,
                rec.outcome
            ));
            self.event(
                EVENT_FAULT,
                &rec.process,
                rec.pid,
                0,
                Some((code.into(), 0)),
            );
        }
    }

    fn due_restarts(&mut self, children: &mut Vec<Running>) -> Option<String> {
        let now = Instant::now();
        let due: Vec<Pending> = {
            let (due, wait): (Vec<_>, Vec<_>) = std::mem::take(&mut self.pending)
                .into_iter()
                .partition(|p| p.due <= now);
            self.pending = wait;
            due
        };
        for mut p in due {
            let Some(index) = self.planned.iter().position(|q| q.name == p.name) else {
                continue;
            };
            let mut plan = self.planned[index].clone();
            if plan.is_node && p.name == "motion" {
                if let Some(ms) = self.monitor.as_ref().and_then(|m| m.motion_state) {
                    if let Ok(j) = serde_json::to_string(&ms) {
                        plan.args.push("--takeover-state".into());
                        plan.args.push(j.into());
                    }
                }
            }
            match spawn(&plan, index, &self.console, None) {
                Ok(r) => {
                    p.record.new_pid = r.child.id();
                    p.record.downtime_s = p.seen.elapsed().as_secs_f64();
                    self.count_restart(&p.name);
                    self.console.note(&format!(
                        "restarted {} (pid {}, was {})",
                        p.name, p.record.new_pid, p.record.old_pid
                    ));
                    self.event(
                        EVENT_RESTARTED,
                        &p.name,
                        p.record.new_pid,
                        p.record.old_pid,
                        None,
                    );
                    children.push(r);
                    self.restarts.push(p.record);
                }
                Err(e) => {
                    self.restarts.push(p.record);
                    return Some(format!("{} could not be restarted: {e}", p.name));
                }
            }
        }
        None
    }

    /// Motion (pid `old_pid`) died and its standby, child `j`, publishes in
    /// its place from the cycle it missed: the standby becomes `motion`.
    fn promote(
        &mut self,
        children: &mut [Running],
        j: usize,
        old_pid: u32,
        cause: String,
        at: Option<f64>,
        cycle: Option<u64>,
    ) {
        let new_pid = children[j].child.id();
        children[j].name = "motion".to_owned();
        // Back on the chain's CPUs: the next standby takes the free ones.
        if let Some(sb) = &self.standby {
            for w in sb.to_motions_place(new_pid) {
                self.console.note(&format!("motion (pid {new_pid}): {w}"));
            }
        }
        self.count_restart("motion");
        let at_text = at.map_or_else(String::new, |t| format!(" at sim time {t:.3} s"));
        self.console.note(&format!(
            "motion (pid {old_pid}) died{at_text}: {cause}; its standby (pid {new_pid}) took over"
        ));
        self.event(EVENT_RESTARTED, "motion", new_pid, old_pid, None);
        self.restarts.push(RestartRecord {
            process: "motion".into(),
            at,
            cycle,
            cause,
            old_pid,
            new_pid,
            downtime_s: 0.0,
            detection_s: None,
            back_after_s: Some(0.0),
        });
    }

    /// Starts motion's standby when there is none and the pipeline runs
    /// (the standby starts from a published MotionState).
    fn keep_standby(&mut self, children: &mut Vec<Running>) {
        let Some(sb) = self.standby.as_mut() else {
            return;
        };
        let running = self
            .monitor
            .as_ref()
            .is_some_and(|m| m.motion_state.is_some());
        if self.job.is_some() || !running || !sb.may_start(Instant::now()) {
            return;
        }
        if children.iter().any(|c| c.name == STANDBY && c.is_live()) {
            return;
        }
        let Some(motion) = children.iter().rfind(|c| c.name == "motion" && c.is_live()) else {
            return;
        };
        let watched = motion.child.id();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let plan = sb.plan(watched, cpus);
        match spawn(&plan, sb.index, &self.console, None) {
            Ok(r) => {
                self.console.note(&format!(
                    "started motion's standby (pid {}) for pid {watched}",
                    r.child.id()
                ));
                self.console.record(&format!(
                    "command of {STANDBY} (pid {}): {}",
                    r.child.id(),
                    plan.display()
                ));
                children.push(r);
            }
            Err(e) => self
                .console
                .note(&format!("motion's standby failed to start: {e}")),
        }
    }

    fn request(&mut self, r: Incoming, children: &mut Vec<Running>) {
        let answer = match &r.request {
            Request::Status => self.status(children),
            Request::Swap {
                process,
                argv,
                params_json,
                timeout_s,
            } => match self.start_swap(
                children,
                process,
                argv.as_deref(),
                params_json.as_deref(),
                *timeout_s,
            ) {
                Ok(()) => {
                    // Answered when it ends.
                    if let Some(job) = self.job.as_mut() {
                        job.reply = r.reply;
                    }
                    return;
                }
                Err(e) => control::error(&e),
            },
        };
        let _ = r.reply.send(answer);
    }

    fn start_swap(
        &mut self,
        children: &mut Vec<Running>,
        process: &str,
        argv: Option<&[String]>,
        params_json: Option<&str>,
        timeout_s: f64,
    ) -> Result<(), String> {
        if process != "motion" {
            return Err(format!(
                "only the motion process can be swapped, not '{process}'"
            ));
        }
        if self.job.is_some() {
            return Err("a swap is already in progress".into());
        }
        if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 240.0) {
            return Err(format!(
                "--timeout: expected 0 < s <= 240, found {timeout_s}"
            ));
        }
        let old = children
            .iter_mut()
            .rev()
            .find(|c| c.name == process && c.retired.is_none())
            .ok_or_else(|| format!("no running '{process}' process"))?;
        if old.poll() {
            return Err(format!("no running '{process}' process"));
        }
        let old_pid = old.child.id();
        let index = self
            .planned
            .iter()
            .position(|p| p.name == process)
            .ok_or_else(|| format!("'{process}' is not in the launch file"))?;
        let plan = replacement(&self.planned[index], argv, params_json)?;
        let new = spawn(&plan, index, &self.console, None).map_err(|e| {
            format!(
                "the new process failed to start: {} ({e})",
                plan.program.display()
            )
        })?;
        let new_pid = new.child.id();
        self.console.note(&format!(
            "swap: started {process} (pid {new_pid}) to take over from pid {old_pid}: {}",
            plan.summary()
        ));
        self.console.record(&format!(
            "command of {process} (pid {new_pid}): {}",
            plan.display()
        ));
        children.push(new);
        let (tx, _) = std::sync::mpsc::channel();
        self.job = Some(SwapJob {
            process: process.to_owned(),
            reply: tx,
            old_pid,
            new_pid,
            started: Instant::now(),
            timeout: Duration::from_secs_f64(timeout_s),
            ready: None,
            accepted: None,
            active: None,
            active_since: None,
            aborted: None,
        });
        Ok(())
    }

    fn swap_progress(&mut self, children: &mut [Running]) {
        let Some(job) = &self.job else { return };
        if let Some(why) = job.failure() {
            let new = job.new_pid;
            if let Some(c) = children.iter_mut().find(|c| c.child.id() == new) {
                c.retired = Some("swap failed".into());
                let _ = killpg(c.pid(), Signal::SIGTERM);
            }
            self.fail_swap(why);
            return;
        }
        if job
            .active_since
            .is_some_and(|t| t.elapsed() > OLD_EXIT_WAIT)
        {
            let old = job.old_pid;
            if let Some(c) = children.iter_mut().find(|c| c.child.id() == old) {
                self.console
                    .note("swap: the old process did not exit after the handover: stopping it");
                c.retired = Some("swapped out".into());
                c.stopped = true;
                let _ = killpg(c.pid(), Signal::SIGTERM);
            }
            self.finish_swap();
        }
    }

    fn finish_swap(&mut self) {
        let Some(job) = self.job.take() else { return };
        let at = self.monitor.as_ref().and_then(|m| m.now).map(|h| h.t);
        let rec = job.record(None, at);
        self.console.note(&format!(
            "swap: pid {} took over from pid {} at cycle {} ({} cycles shadowed, {} exact, max |dq| {:.2e} rad)",
            rec.new_pid,
            rec.old_pid,
            rec.k.unwrap_or(0),
            rec.shadowed,
            rec.matched,
            rec.dq_max
        ));
        self.event(EVENT_SWAPPED, &job.process, rec.new_pid, rec.old_pid, None);
        let _ = job.reply.send(json!({"ok": true, "swap": rec}));
        self.swaps.push(rec);
    }

    fn fail_swap(&mut self, why: String) {
        let Some(job) = self.job.take() else { return };
        self.console.note(&format!(
            "swap failed: {why}; pid {} keeps running",
            job.old_pid
        ));
        let rec = job.record(Some(why.clone()), None);
        self.event(
            EVENT_SWAP_FAILED,
            &job.process,
            rec.new_pid,
            rec.old_pid,
            None,
        );
        let _ = job
            .reply
            .send(json!({"ok": false, "error": why, "swap": rec}));
        self.swaps.push(rec);
    }

    /// The answer to `capstep status`.
    pub fn status(&mut self, children: &mut [Running]) -> serde_json::Value {
        let mut rows = Vec::new();
        for c in children.iter_mut() {
            let running = !c.poll();
            let swapping = self.job.as_ref().is_some_and(|j| j.new_pid == c.child.id());
            let state = match (&c.retired, running) {
                _ if swapping => "taking over".to_owned(),
                (None, true) => "running".to_owned(),
                (Some(r), true) => format!("stopping ({r})"),
                (Some(r), false) => r.clone(),
                (None, false) => format!(
                    "exited ({})",
                    c.exit.as_ref().map(describe_exit).unwrap_or_default()
                ),
            };
            let last = self
                .monitor
                .as_ref()
                .and_then(|m| m.last_cycle.get(c.name.as_str()).copied());
            rows.push(json!({
                "name": c.name,
                "pid": c.child.id(),
                "state": state,
                "current": c.retired.is_none() && !swapping,
                "uptime_s": c.started.elapsed().as_secs_f64(),
                "restarts": self.restarts_of(&c.name),
                "last_cycle": last,
            }));
        }
        let (t, k) = self.now();
        json!({
            "ok": true,
            "instance": self.instance,
            "sim": {"t": t, "k": k},
            "swaps": self.swaps.iter().filter(|s| s.ok).count(),
            "swap_in_progress": self.job.is_some(),
            "restarts": self.restarts.len(),
            "processes": rows,
        })
    }

    /// Ends a pending swap and continues stopped processes when the run
    /// ends.
    pub fn finish(&mut self, children: &mut [Running]) {
        if self.job.is_some() {
            self.fail_swap("the run ended".into());
        }
        self.faults.finish(children);
    }
}

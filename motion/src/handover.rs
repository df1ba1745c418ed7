//! The hot-swap handshake of two motion processes, so that every cycle's
//! JointTargets are published by exactly one of them.
//!
//! 1. The successor (`--takeover`, generation g + 1) builds its core from the
//!    running process's MotionState[k₀], then **shadows** it: for every cycle
//!    k > k₀ it reads the same inputs, steps its core without publishing, and
//!    compares its MotionState[k] with the running one's. On a difference it
//!    adopts the published state ([`MotionCore::adopt`]), keeping its own
//!    history, so that after a few cycles it is in step exactly.
//! 2. After [`SHADOW_MIN`] shadowed cycles spanning [`EXCHANGES_NEEDED`]
//!    support exchanges (so that the core's memory of the last steps, which
//!    MotionState does not carry, is the running one's too), the last
//!    [`MATCHES_NEEDED`] of them exact (or after [`SHADOW_MAX`] cycles
//!    whatever the match, e.g. a program with other parameters), it sends
//!    READY.
//! 3. The running process, at the next cycle k it handles, answers ACCEPT
//!    with K = k + 2 and publishes through cycle K − 1: one whole cycle of
//!    margin for the ACCEPT to arrive before the successor handles K.
//! 4. The successor, at cycle K, sends ACTIVE and then publishes from K on.
//! 5. The running process, at K, publishes nothing and waits for ACTIVE; then
//!    it waits until the logger has recorded K − 1 (its samples live in its
//!    shared memory) and exits. If the successor dies first, it resumes with
//!    cycle K and sends ABORT (the successor exits on ABORT).

use std::time::{Duration, Instant};

use capstep_interfaces::bus::{Publisher, Subscriber, Waiter};
use capstep_interfaces::messages::{
    Handover, JointTargets, MotionState, HANDOVER_ABORT, HANDOVER_ACCEPT, HANDOVER_ACTIVE,
    HANDOVER_READY,
};

use crate::{MotionCore, MotionOutput};

/// Fewest shadowed cycles before READY.
pub const SHADOW_MIN: u32 = 3;
/// Support exchanges the shadowing must span before READY: the in-process
/// balance law keeps the durations of the last two steps.
pub const EXCHANGES_NEEDED: u32 = 3;
/// Consecutive exact matches with the running process needed for READY.
pub const MATCHES_NEEDED: u32 = 2;
/// Shadowed cycles after which READY is sent even without exact matches.
pub const SHADOW_MAX: u32 = 300;
/// Cycles between the ACCEPT and the first cycle of the successor.
pub const ACCEPT_MARGIN: u64 = 2;
/// Longest time the running process waits for its successor's ACTIVE while
/// the successor lives; then it resumes.
pub const ACTIVE_WAIT: Duration = Duration::from_secs(10);
/// Longest time an exiting process waits for the logger to record its last
/// cycle.
pub const LOGGER_WAIT: Duration = Duration::from_secs(5);

/// A successor in shadow mode.
#[derive(Debug, Clone, Default)]
pub struct Shadow {
    pub shadowed: u32,
    pub matched: u32,
    /// Exact matches in a row, up to the last shadowed cycle.
    pub in_a_row: u32,
    /// Largest |q_shadow − q_running| seen, rad.
    pub dq_max: f64,
    pub ready_sent: bool,
    /// Support exchanges of the running process seen while shadowing, and
    /// its step count at the last cycle.
    pub exchanges: u32,
    pub last_steps: Option<u32>,
    /// The first cycle to publish, once the running process accepted.
    pub accepted: Option<u64>,
}

/// What the successor learns from the handover topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    None,
    Accepted(u64),
    Aborted(u64),
}

impl Shadow {
    /// Compares the shadow's output of cycle k with the running process's
    /// MotionState[k] and JointTargets[k]; adopts the state when it differs.
    pub fn compare(
        &mut self,
        core: &mut MotionCore,
        out: &MotionOutput,
        running: Option<&MotionState>,
        running_targets: Option<&JointTargets>,
    ) {
        if let Some(jt) = running_targets {
            let (a, b) = (out.targets.q.to_array(), jt.q.to_array());
            let dq = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            self.dq_max = self.dq_max.max(dq);
        }
        let Some(ms) = running else { return };
        self.shadowed += 1;
        if self.last_steps.is_some_and(|s| s != ms.steps) {
            self.exchanges += 1;
        }
        self.last_steps = Some(ms.steps);
        let same = MotionState {
            generation: 0,
            ..out.state
        } == MotionState {
            generation: 0,
            ..*ms
        };
        if same {
            self.matched += 1;
            self.in_a_row += 1;
        } else {
            self.in_a_row = 0;
            core.adopt(ms);
        }
    }

    /// True when READY should be sent now.
    pub fn ready(&self) -> bool {
        !self.ready_sent
            && self.shadowed >= SHADOW_MIN
            && ((self.in_a_row >= MATCHES_NEEDED && self.exchanges >= EXCHANGES_NEEDED)
                || self.shadowed >= SHADOW_MAX)
    }

    /// The READY message for cycle k.
    pub fn ready_message(&self, generation: u64, k: u64) -> Handover {
        Handover {
            phase: HANDOVER_READY,
            generation,
            k,
            pid: std::process::id(),
            shadowed: self.shadowed,
            matched: self.matched,
            dq_max: self.dq_max,
            late_s: 0.0,
        }
    }

    /// Reads the running process's answers to successor `generation`.
    pub fn poll(&mut self, sub: &Subscriber<Handover>, generation: u64) -> Answer {
        while let Ok(Some(h)) = sub.try_recv() {
            if h.generation != generation {
                continue;
            }
            match h.phase {
                HANDOVER_ACCEPT => self.accepted = Some(h.k),
                HANDOVER_ABORT => return Answer::Aborted(h.k),
                _ => {}
            }
        }
        self.accepted.map_or(Answer::None, Answer::Accepted)
    }
}

/// The running process's side: a successor it accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Release {
    /// The successor's first cycle K.
    pub k: u64,
    pub generation: u64,
    pub successor_pid: u32,
}

/// A READY from successor `generation` among the pending handover messages.
pub fn poll_ready(sub: &Subscriber<Handover>, generation: u64) -> Option<Handover> {
    let mut ready = None;
    while let Ok(Some(h)) = sub.try_recv() {
        if h.generation == generation && h.phase == HANDOVER_READY {
            ready = Some(h);
        }
    }
    ready
}

/// The message of `phase` for successor `generation` at cycle k.
pub fn message(phase: u8, generation: u64, k: u64) -> Handover {
    Handover {
        phase,
        generation,
        k,
        pid: std::process::id(),
        ..Handover::default()
    }
}

/// How waiting for the successor ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Successor {
    /// It sent ACTIVE for cycle K: it publishes now.
    Active,
    /// It died, or [`ACTIVE_WAIT`] passed: the running process resumes.
    Gone,
    /// SIGINT/SIGTERM.
    Stop,
}

/// Waits for the ACTIVE of `r`'s successor on `sub` (attached to `waiter`).
pub fn wait_active(
    waiter: &Waiter<'_>,
    sub: &Subscriber<Handover>,
    r: &Release,
) -> anyhow::Result<Successor> {
    let t0 = Instant::now();
    loop {
        while let Some(h) = sub.try_recv()? {
            if h.generation == r.generation && h.phase == HANDOVER_ACTIVE {
                return Ok(Successor::Active);
            }
        }
        if !process_alive(r.successor_pid) || t0.elapsed() > ACTIVE_WAIT {
            return Ok(Successor::Gone);
        }
        if waiter.wait(Duration::from_millis(10))? == capstep_interfaces::bus::Wake::Stop {
            return Ok(Successor::Stop);
        }
    }
}

/// Sends `msg` and keeps the publisher's subscribers connected.
pub fn send(publisher: &Publisher<Handover>, msg: &Handover) -> anyhow::Result<()> {
    publisher.publish(msg)?;
    Ok(())
}

/// Whether process `pid` runs (or is stopped): `/proc/PID/stat` exists, its
/// state is not Z (zombie) or X (dead), and it is not exiting (PF_EXITING
/// in its flags: the kernel sets it first when a SIGKILL is handled, while
/// the exit itself may take milliseconds). Linux only.
pub fn process_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => stat_alive(&stat),
        Err(_) => false,
    }
}

/// Whether process `pid` is runnable (state R in `/proc/PID/stat`): on a
/// CPU or waiting for one. A stopped (T), sleeping (S) or blocked (D)
/// process is not. Linux only.
pub fn process_runnable(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .is_ok_and(|stat| stat_state(&stat) == Some("R"))
}

/// The state field of a `/proc/PID/stat` line.
fn stat_state(stat: &str) -> Option<&str> {
    let i = stat.rfind(')')?;
    stat[i + 1..].split_whitespace().next()
}

/// PF_EXITING of the kernel's task flags (include/linux/sched.h).
const PF_EXITING: u64 = 0x4;

/// The state is the first field after the command name, which is in
/// parentheses and may itself hold spaces and parentheses; the flags are
/// the seventh.
fn stat_alive(stat: &str) -> bool {
    let Some(i) = stat.rfind(')') else {
        return false;
    };
    let fields: Vec<&str> = stat[i + 1..].split_whitespace().collect();
    let exiting = fields
        .get(6)
        .and_then(|f| f.parse::<u64>().ok())
        .is_none_or(|flags| flags & PF_EXITING != 0);
    !exiting && !matches!(fields.first(), Some(&"Z") | Some(&"X") | Some(&"x") | None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_balance::controller::Balance;
    use capstep_interfaces::messages::Header;
    use capstep_model::robot::Robot;

    use crate::{MotionInput, MotionParams};

    fn core() -> MotionCore {
        let b = Balance::new(Default::default()).unwrap();
        MotionCore::new(MotionParams::default(), b, 0.01, Robot::builtin())
    }

    fn input(k: u64) -> MotionInput {
        MotionInput {
            header: Header {
                k,
                t: k as f64 * 0.01,
                stamp_ns: 0,
            },
            v: [0.2, 0.0, 0.0],
            ..Default::default()
        }
    }

    /// A successor built from MotionState[k0] that shadows the running core
    /// on the same inputs is in step exactly within a few cycles, and READY
    /// follows the rule.
    #[test]
    fn a_shadow_gets_in_step_and_reports_ready() {
        let mut running = core();
        let mut last = None;
        for k in 0..150 {
            last = Some(running.step(&input(k)));
        }
        let s0 = last.unwrap().state;
        let b = Balance::new(Default::default()).unwrap();
        let mut succ =
            MotionCore::from_state(MotionParams::default(), b, 0.01, Robot::builtin(), &s0);
        assert_eq!(succ.generation(), running.generation() + 1);
        let mut sh = Shadow::default();
        let mut ready_at = None;
        let end = 150 + u64::from(SHADOW_MAX);
        for k in 150..end {
            let a = running.step(&input(k));
            let b = succ.step(&input(k));
            sh.compare(&mut succ, &b, Some(&a.state), Some(&a.targets));
            if sh.ready() && ready_at.is_none() {
                ready_at = Some(k);
                sh.ready_sent = true;
            }
        }
        assert!(sh.in_a_row >= MATCHES_NEEDED, "{sh:?}");
        assert!(sh.exchanges >= EXCHANGES_NEEDED, "{sh:?}");
        let at = ready_at.expect("READY");
        assert!(at < end - 1, "READY by the exact matches, at {at}");
        // In step, hidden memory included: every next cycle equals the
        // running one's.
        for k in end..end + 100 {
            let (a, b) = (running.step(&input(k)), succ.step(&input(k)));
            assert_eq!(a.targets.q, b.targets.q, "cycle {k}");
        }
        let a = running.step(&input(end + 100));
        let b = succ.step(&input(end + 100));
        assert_eq!(a.targets.q, b.targets.q);
        assert_eq!(b.targets.generation, a.targets.generation + 1);
        assert!(sh.dq_max < 0.05, "{}", sh.dq_max);
    }

    #[test]
    fn a_successor_with_other_params_reports_the_joint_difference() {
        let mut running = core();
        for k in 0..100 {
            running.step(&input(k));
        }
        let b = Balance::new(Default::default()).unwrap();
        let params = MotionParams {
            com_height: MotionParams::default().com_height - 0.01,
            ..MotionParams::default()
        };
        let s0 = running.step(&input(100)).state;
        let mut succ = MotionCore::from_state(params, b, 0.01, Robot::builtin(), &s0);
        let mut sh = Shadow::default();
        let mut n = 0;
        while !sh.ready() {
            n += 1;
            let k = 100 + n as u64;
            let a = running.step(&input(k));
            let o = succ.step(&input(k));
            sh.compare(&mut succ, &o, Some(&a.state), Some(&a.targets));
            assert!(n <= SHADOW_MAX, "no READY");
        }
        // Another CoM height gives other joint angles (dq) from the same
        // state: the published state is still matched exactly, so READY
        // comes at once, and dq_max tells the difference.
        assert_eq!(sh.shadowed, n);
        assert!(sh.dq_max > 1e-3, "{sh:?}");
        assert!(n == SHADOW_MAX || sh.in_a_row >= MATCHES_NEEDED, "{sh:?}");
    }

    #[test]
    fn own_process_is_alive_and_pid_zero_is_not_a_process() {
        assert!(process_alive(std::process::id()));
        assert!(!process_alive(u32::MAX));
    }

    #[test]
    fn the_state_and_flags_are_read_after_the_name() {
        assert!(stat_alive("42 (capstep) S 1 42 42 0 -1 4194560 0"));
        assert!(stat_alive("42 (a) b) T 1 42 42 0 -1 4194560 0"));
        assert!(!stat_alive("42 (cap step) Z 1 42 42 0 -1 4194560"));
        assert!(!stat_alive("42 (x) X 1 42 42 0 -1 0"));
        // Running, but PF_EXITING: a SIGKILL is being handled.
        assert!(!stat_alive("42 (capstep) R 1 42 42 0 -1 4194564 0"));
        assert!(!stat_alive("42 (capstep) S 1 42"));
        assert!(!stat_alive("garbage"));
        assert_eq!(stat_state("42 (a) R) R 1 42"), Some("R"));
        assert_eq!(stat_state("42 (capstep) T 1 42"), Some("T"));
        assert_eq!(stat_state("garbage"), None);
    }

    #[test]
    fn this_process_is_alive_and_a_reaped_child_is_not() {
        assert!(process_alive(std::process::id()));
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        assert!(!process_alive(pid));
    }

    #[test]
    fn a_zombie_is_dead_and_a_stopped_process_alive() {
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let pid = child.id();
        assert!(process_alive(pid));
        // Asleep (S), then stopped (T): alive, and not runnable (once the
        // signal has been handled).
        let settled = || {
            let t0 = std::time::Instant::now();
            while process_runnable(pid) && t0.elapsed() < Duration::from_secs(2) {
                std::thread::sleep(Duration::from_millis(1));
            }
            !process_runnable(pid)
        };
        assert!(settled());
        // Stopped (SIGSTOP) is alive: a stall is not a death.
        signal(pid, "-STOP");
        assert!(process_alive(pid));
        assert!(settled());
        signal(pid, "-KILL");
        // Not reaped yet: a zombie.
        let t0 = std::time::Instant::now();
        while process_alive(pid) && t0.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(!process_alive(pid));
        child.wait().unwrap();
    }

    fn signal(pid: u32, sig: &str) {
        let st = std::process::Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .unwrap();
        assert!(st.success());
    }
}

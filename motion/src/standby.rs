//! The hot standby (`--standby PID`): a motion process that shadows the
//! running one like a hot-swap successor ([`crate::handover::Shadow`]) but
//! never asks to take over. It publishes only in a cycle whose outputs have
//! not come by its deadline *and* whose publisher has died, so two
//! processes never publish the same cycle: a slow or stopped process is
//! alive, and a dead one publishes nothing more.
//!
//! The process it watches is the one it was started for, and after a hot
//! swap the successor that sent ACTIVE; between the ACCEPT and the ACTIVE
//! it watches both, and only both dead is a death.
//!
//! In realtime a process that has not published a cycle by the standby's
//! deadline and is not runnable (stopped, asleep, blocked: not merely kept
//! off its CPU by a higher priority) has broken its contract: the standby
//! fences it (SIGKILL), and once it is dead publishes in its place, so a
//! stalled motion layer costs no deadline. The kill is what keeps the rule:
//! a fenced process never publishes again. A runnable process that does not
//! publish (a busy loop) is left to the launcher's watchdog.
//!
//! The standby is quiet (`Motion::quiet` in the node): it polls its topics
//! and the watched process every [`poll`] while it waits for one of them
//! (in realtime from when each cycle's Sensors are due), and sleeps on the
//! clock in between, so that the chain's publishers have no listener of its
//! to notify.

use std::time::Duration;

use capstep_interfaces::messages::{
    Handover, HANDOVER_ABORT, HANDOVER_ACCEPT, HANDOVER_ACTIVE, HANDOVER_READY,
};

use crate::handover::{process_alive, process_runnable};

/// When, after its Sensors, the standby expects the running process's
/// outputs of a cycle (the running process's own plan deadline plus a
/// quarter period), and the latest it may still publish in the period:
/// between the two it only looks for the process's death, which the kernel
/// may take a while to complete.
pub fn wait(dt: f64, plan_deadline: f64) -> (Duration, Duration) {
    (
        Duration::from_secs_f64(dt * (plan_deadline + 0.25)),
        Duration::from_secs_f64(dt * (plan_deadline + 0.4)),
    )
}

/// How often a quiet standby looks for its inputs, the running process's
/// outputs and its death. Realtime: every 50 µs (1/20 of the period above
/// 1 kHz), a few times per cycle, but also through a killed process's
/// teardown, which delays the cycle's Sensors by up to 4 ms (BENCHMARKS.md,
/// "kill -9 of each layer"). Lockstep, which has no deadline: every 1 ms,
/// about one lockstep cycle; behind, it finds each cycle's messages there
/// and catches up at once.
pub fn poll(dt: f64, realtime: bool) -> Duration {
    if realtime {
        Duration::from_secs_f64((dt / 20.0).min(50e-6))
    } else {
        Duration::from_millis(1)
    }
}

/// The process the standby stands in for, and during a hot swap its
/// successor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Watch {
    pub pid: u32,
    /// The last READY: the successor's generation and pid.
    ready: Option<(u64, u32)>,
    /// From the watched process's ACCEPT until the successor's ACTIVE or
    /// the ABORT: the successor, which may publish from then on.
    pub handing_to: Option<u32>,
}

impl Watch {
    pub fn new(pid: u32) -> Self {
        Self {
            pid,
            ..Self::default()
        }
    }

    /// Follows a hot swap. The successor's ACTIVE names the new process;
    /// from the ACCEPT on, either process may publish, and the old one
    /// exits on an ACTIVE that can reach this standby after the
    /// successor's first outputs are due.
    pub fn follow(&mut self, h: &Handover) {
        match h.phase {
            HANDOVER_READY => self.ready = Some((h.generation, h.pid)),
            HANDOVER_ACCEPT if h.pid == self.pid => {
                self.handing_to = self
                    .ready
                    .filter(|&(g, _)| g == h.generation)
                    .map(|(_, pid)| pid);
            }
            HANDOVER_ACTIVE if h.pid != 0 => {
                self.pid = h.pid;
                self.handing_to = None;
                self.ready = None;
            }
            HANDOVER_ABORT => self.handing_to = None,
            _ => {}
        }
    }

    /// True once the watched process is exiting or has exited
    /// ([`process_alive`]), and so is its successor during a hot swap.
    pub fn dead(&self) -> bool {
        !process_alive(self.pid) && self.handing_to.is_none_or(|s| !process_alive(s))
    }

    /// True while the watched process is runnable ([`process_runnable`]).
    pub fn runnable(&self) -> bool {
        process_runnable(self.pid)
    }

    /// Whether a late cycle may be fenced: not while a hot swap hands over
    /// (the old process then waits for its successor, and the launcher's
    /// watchdog does not look either).
    pub fn may_fence(&self) -> bool {
        self.handing_to.is_none()
    }

    /// Kills the watched process (SIGKILL).
    pub fn fence(&self) -> Result<(), String> {
        use nix::sys::signal::{kill, Signal};
        use nix::unistd::Pid;
        let pid = i32::try_from(self.pid).map_err(|_| format!("pid {} out of range", self.pid))?;
        kill(Pid::from_raw(pid), Signal::SIGKILL).map_err(|e| format!("kill {pid}: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(phase: u8, generation: u64, pid: u32) -> Handover {
        Handover {
            phase,
            generation,
            pid,
            ..Handover::default()
        }
    }

    #[test]
    fn a_swap_moves_the_watch_to_the_successor() {
        let mut w = Watch::new(10);
        w.follow(&msg(HANDOVER_READY, 1, 11));
        assert_eq!((w.pid, w.handing_to), (10, None));
        w.follow(&msg(HANDOVER_ACCEPT, 1, 10));
        assert_eq!((w.pid, w.handing_to), (10, Some(11)));
        assert!(!w.may_fence());
        w.follow(&msg(HANDOVER_ACTIVE, 1, 11));
        assert_eq!((w.pid, w.handing_to), (11, None));
        assert!(w.may_fence());
    }

    #[test]
    fn an_abort_or_another_processes_accept_leaves_the_watch() {
        let mut w = Watch::new(10);
        w.follow(&msg(HANDOVER_READY, 1, 11));
        // An ACCEPT by a process this standby does not watch.
        w.follow(&msg(HANDOVER_ACCEPT, 1, 12));
        assert_eq!(w.handing_to, None);
        // An ACCEPT of another generation than the READY's.
        w.follow(&msg(HANDOVER_ACCEPT, 2, 10));
        assert_eq!(w.handing_to, None);
        w.follow(&msg(HANDOVER_ACCEPT, 1, 10));
        w.follow(&msg(HANDOVER_ABORT, 1, 10));
        assert_eq!((w.pid, w.handing_to), (10, None));
    }

    #[test]
    fn during_a_handover_the_watch_is_dead_only_when_both_are() {
        let me = std::process::id();
        // No such process: pid_max is at most 2^22.
        let gone = 1 << 23;
        let mut w = Watch::new(gone);
        assert!(w.dead());
        w.handing_to = Some(me);
        assert!(!w.dead());
        w.handing_to = Some(gone);
        assert!(w.dead());
        let w = Watch {
            handing_to: Some(gone),
            ..Watch::new(me)
        };
        assert!(!w.dead());
    }
}

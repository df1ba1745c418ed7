//! The hot standby (`--standby PID`): a motion process that shadows the
//! running one like a hot-swap successor ([`crate::handover::Shadow`]) but
//! never asks to take over. It publishes only in a cycle whose outputs have
//! not come by its deadline *and* whose publisher has died, so two
//! processes never publish the same cycle: a slow or stopped process is
//! alive, and a dead one publishes nothing more.
//!
//! The process it watches is the one it was started for, and after a hot
//! swap the successor that sent ACTIVE.
//!
//! In realtime a process that has not published a cycle by the standby's
//! deadline and is not runnable (stopped, asleep, blocked: not merely kept
//! off its CPU by a higher priority) has broken its contract: the standby
//! fences it (SIGKILL), and once it is dead publishes in its place, so a
//! stalled motion layer costs no deadline. The kill is what keeps the rule:
//! a fenced process never publishes again. A runnable process that does not
//! publish (a busy loop) is left to the launcher's watchdog.

use std::time::Duration;

use capstep_interfaces::messages::{Handover, HANDOVER_ACTIVE};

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

/// The process the standby stands in for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Watch {
    pub pid: u32,
}

impl Watch {
    /// Follows a hot swap: the successor's ACTIVE names the new process.
    pub fn follow(&mut self, h: &Handover) {
        if h.phase == HANDOVER_ACTIVE && h.pid != 0 {
            self.pid = h.pid;
        }
    }

    /// True once the watched process is exiting or has exited
    /// ([`process_alive`]).
    pub fn dead(&self) -> bool {
        !process_alive(self.pid)
    }

    /// True while the watched process is runnable ([`process_runnable`]).
    pub fn runnable(&self) -> bool {
        process_runnable(self.pid)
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

    #[test]
    fn a_swap_moves_the_watch_to_the_successor() {
        let mut w = Watch { pid: 10 };
        let msg = |phase, pid| Handover {
            phase,
            pid,
            ..Handover::default()
        };
        w.follow(&msg(capstep_interfaces::messages::HANDOVER_READY, 11));
        assert_eq!(w.pid, 10);
        w.follow(&msg(HANDOVER_ACTIVE, 11));
        assert_eq!(w.pid, 11);
    }
}

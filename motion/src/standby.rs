//! The hot standby (`--standby PID`): a motion process that shadows the
//! running one like a hot-swap successor ([`crate::handover::Shadow`]) but
//! never asks to take over. It publishes only in a cycle whose outputs have
//! not come by its deadline *and* whose publisher has died, so two
//! processes never publish the same cycle: a slow or stopped process is
//! alive, and a dead one publishes nothing more.
//!
//! The process it watches is the one it was started for, and after a hot
//! swap the successor that sent ACTIVE.

use std::time::Duration;

use capstep_interfaces::messages::{Handover, HANDOVER_ACTIVE};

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

    /// True once the watched process has exited (a zombie, or reaped).
    pub fn dead(&self) -> bool {
        !alive(self.pid)
    }
}

/// Whether process `pid` runs (or is stopped): `/proc/PID/stat` exists, its
/// state is not Z (zombie) or X (dead), and it is not exiting (PF_EXITING
/// in its flags: the kernel sets it first when a SIGKILL is handled, while
/// the exit itself may take milliseconds). Linux only.
pub fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => stat_alive(&stat),
        Err(_) => false,
    }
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
    }

    #[test]
    fn this_process_is_alive_and_a_reaped_child_is_not() {
        assert!(alive(std::process::id()));
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        assert!(!alive(pid));
    }

    #[test]
    fn a_zombie_is_dead_and_a_stopped_process_alive() {
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let pid = child.id();
        assert!(alive(pid));
        // Stopped (SIGSTOP) is alive: a stall is not a death.
        signal(pid, "-STOP");
        assert!(alive(pid));
        signal(pid, "-KILL");
        // Not reaped yet: a zombie.
        let t0 = std::time::Instant::now();
        while alive(pid) && t0.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(!alive(pid));
        child.wait().unwrap();
    }

    fn signal(pid: u32, sig: &str) {
        let st = std::process::Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .unwrap();
        assert!(st.success());
    }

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

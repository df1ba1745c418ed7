//! Lockstep: whether the simulator still waits for the logger. It keeps
//! within [`capstep_interfaces::LOG_LAG`] cycles of the logger's LogAck, but
//! waits at most [`LOGGER_TIMEOUT`] once: a logger that does not
//! acknowledge in that time (stopped, hung on its disk), or whose LogAck
//! publisher went away (it exited: killed, or its disk full), is declared
//! dead, and the run goes on without waiting for it again.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// How long the lockstep simulator, [`capstep_interfaces::LOG_LAG`] cycles
/// ahead of the logger, waits for its LogAck before declaring it dead: as
/// long as it waits for a motion process's targets (`--target-timeout`). A
/// working logger acknowledges every 10 ms (its poll); 5 s leaves room for
/// a loaded machine or a disk holding writes back, because a logger that
/// was only slow, once not waited for, loses the cycles the simulator runs
/// more than 512 (a subscriber's buffer) ahead of it. A stall costs the run
/// 5 s, once.
pub const LOGGER_TIMEOUT: Duration = Duration::from_secs(5);

/// Why the logger was declared dead.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LoggerCause {
    /// No LogAck within [`LOGGER_TIMEOUT`].
    Stalled,
    /// Its LogAck publisher went away: the logger exited.
    Exited,
}

/// The report's `logger`: when the simulator stopped waiting for the logger.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoggerReport {
    pub cause: LoggerCause,
    /// The cycle about to be published, and its sim time, s.
    pub cycle: u64,
    pub sim_time: f64,
    /// The last cycle the logger acknowledged (0 when none).
    pub last_ack: u64,
    /// The cycle it was waited for: cycle − LOG_LAG.
    pub waited_for: u64,
}

/// What the simulator knows of the logger.
#[derive(Debug, Clone, Default)]
pub struct LoggerWatch {
    /// A logger was seen: it acknowledged a cycle or had a publisher.
    seen: bool,
    dead: Option<LoggerReport>,
}

impl LoggerWatch {
    /// True until the logger is declared dead.
    pub fn waits(&self) -> bool {
        self.dead.is_none()
    }

    pub fn report(&self) -> Option<LoggerReport> {
        self.dead
    }

    /// After waiting before `cycle` (at `sim_time`) for the LogAck of
    /// `waited_for`: the last cycle acknowledged and the LogAck publishers
    /// now. The report if the logger is declared dead by this.
    pub fn after_wait(
        &mut self,
        cycle: u64,
        sim_time: f64,
        waited_for: u64,
        acked: u64,
        publishers: usize,
    ) -> Option<LoggerReport> {
        if self.dead.is_some() {
            return None;
        }
        self.seen |= acked > 0 || publishers > 0;
        let cause = if acked >= waited_for || !self.seen {
            // Acknowledged, or no logger in this run.
            return None;
        } else if publishers == 0 {
            LoggerCause::Exited
        } else {
            LoggerCause::Stalled
        };
        self.dead = Some(LoggerReport {
            cause,
            cycle,
            sim_time,
            last_ack: acked,
            waited_for,
        });
        self.dead
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_logger_that_keeps_up_is_waited_for_all_run() {
        let mut w = LoggerWatch::default();
        for k in 256..1000 {
            assert_eq!(w.after_wait(k, k as f64 * 0.005, k - 256, k - 250, 1), None);
        }
        assert!(w.waits());
        assert_eq!(w.report(), None);
    }

    #[test]
    fn a_run_without_a_logger_never_declares_one_dead() {
        let mut w = LoggerWatch::default();
        for k in 256..300 {
            assert_eq!(w.after_wait(k, 0.0, k - 256, 0, 0), None);
        }
        assert!(w.waits());
    }

    #[test]
    fn a_stalled_logger_is_declared_dead_once() {
        let mut w = LoggerWatch::default();
        assert_eq!(w.after_wait(300, 1.5, 44, 50, 1), None);
        let r = w.after_wait(301, 1.505, 45, 44, 1).unwrap();
        assert_eq!(
            r,
            LoggerReport {
                cause: LoggerCause::Stalled,
                cycle: 301,
                sim_time: 1.505,
                last_ack: 44,
                waited_for: 45,
            }
        );
        assert!(!w.waits());
        // Once: later cycles change nothing, even if it comes back.
        assert_eq!(w.after_wait(400, 2.0, 144, 0, 0), None);
        assert_eq!(w.after_wait(401, 2.0, 145, 400, 1), None);
        assert_eq!(w.report(), Some(r));
    }

    #[test]
    fn a_logger_whose_publisher_went_away_exited() {
        let mut w = LoggerWatch::default();
        assert_eq!(w.after_wait(256, 1.28, 0, 0, 1), None);
        let r = w.after_wait(700, 3.5, 444, 430, 0).unwrap();
        assert_eq!(
            (r.cause, r.cycle, r.last_ack),
            (LoggerCause::Exited, 700, 430)
        );
        // A logger that acknowledged cycle 20 and exited before the first
        // wait: seen by its acknowledgement, dead once cycle 21 is due.
        let mut w = LoggerWatch::default();
        for k in 256..277 {
            assert_eq!(w.after_wait(k, 0.0, k - 256, 20, 0), None, "{k}");
        }
        let r = w.after_wait(277, 1.385, 21, 20, 0).unwrap();
        assert_eq!(r.cause, LoggerCause::Exited);
        assert_eq!(
            serde_json::to_value(r).unwrap()["cause"],
            serde_json::json!("exited")
        );
    }
}

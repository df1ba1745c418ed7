//! The launch file's restart policy, acted on: what to do when a supervised
//! process ends while the run goes on.

use std::os::unix::process::ExitStatusExt;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::config::Restart;

/// A process's restart settings (`restart`, `max_restarts`,
/// `restart_window_s`, `backoff_ms`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Policy {
    pub restart: Restart,
    /// Restarts allowed within `window`; 0 with a restarting policy: unlimited.
    pub max_restarts: u64,
    /// Only restarts this recent count against `max_restarts` (`None`: the
    /// whole run), as systemd's StartLimitIntervalSec: a crash loop fails
    /// the run, rare recoveries over a long run do not.
    pub window: Option<Duration>,
    pub backoff: Duration,
}

/// When a process was restarted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct History(Vec<Instant>);

impl History {
    pub fn push(&mut self, at: Instant) {
        self.0.push(at);
    }

    /// Restarts in the whole run.
    pub fn total(&self) -> u64 {
        self.0.len() as u64
    }

    /// Restarts that count at `now`: those within `window` before it, or all.
    pub fn counted(&self, window: Option<Duration>, now: Instant) -> u64 {
        match window {
            None => self.total(),
            Some(w) => self
                .0
                .iter()
                .filter(|&&t| now.saturating_duration_since(t) < w)
                .count() as u64,
        }
    }
}

/// What the supervisor does about an exit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decision {
    /// Start it again after the backoff.
    Restart(Duration),
    /// The run fails: why.
    Fail(String),
    /// It ended normally and is not restarted; the run goes on without it.
    LetGo,
}

impl Policy {
    /// The decision for an exit `status` after `restarts` restarts that
    /// count ([`History::counted`]). A failure is a non-zero exit status or
    /// a signal.
    pub fn decide(&self, status: &ExitStatus, restarts: u64) -> Decision {
        let failed = !status.success();
        let wants = match self.restart {
            Restart::Never => false,
            Restart::OnFailure => failed,
            Restart::Always => true,
        };
        if !wants {
            return if failed {
                Decision::Fail(format!("restart = \"{}\"", self.name()))
            } else {
                Decision::LetGo
            };
        }
        if self.max_restarts > 0 && restarts >= self.max_restarts {
            let within = self.window.map_or_else(String::new, |w| {
                format!(" in {} s (restart_window_s)", w.as_secs_f64())
            });
            return Decision::Fail(format!(
                "gave up after {restarts} restart(s){within} (max_restarts = {})",
                self.max_restarts
            ));
        }
        Decision::Restart(self.backoff)
    }

    fn name(&self) -> &'static str {
        match self.restart {
            Restart::Never => "never",
            Restart::OnFailure => "on-failure",
            Restart::Always => "always",
        }
    }
}

/// One restart, for the report's `restarts`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestartRecord {
    pub process: String,
    /// Sim time of the last cycle the launcher had seen when the process
    /// died, s (`None` before the first cycle).
    pub at: Option<f64>,
    /// That cycle.
    pub cycle: Option<u64>,
    /// How it ended: `exit status 3`, `killed by signal 9 (SIGKILL)`.
    pub cause: String,
    pub old_pid: u32,
    /// The replacement's pid (0 when it could not be started).
    pub new_pid: u32,
    /// Wall time from the death being seen to the replacement's start, s.
    pub downtime_s: f64,
    /// Stalled: how long its first unanswered cycle had been owed when the
    /// watchdog killed it, s (the detection time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detection_s: Option<f64>,
    /// Wall time from the death being seen to the replacement's first
    /// output, s (0 for a standby, which had published already).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub back_after_s: Option<f64>,
}

/// The exit code or signal of `s`, for a process event: (code or −1, signal or 0).
pub fn code_and_signal(s: &ExitStatus) -> (i32, i32) {
    (s.code().unwrap_or(-1), s.signal().unwrap_or(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exited(code: i32) -> ExitStatus {
        ExitStatus::from_raw(code << 8)
    }
    fn killed(sig: i32) -> ExitStatus {
        ExitStatus::from_raw(sig)
    }
    fn policy(restart: Restart, max: u64, ms: u64) -> Policy {
        Policy {
            restart,
            max_restarts: max,
            window: None,
            backoff: Duration::from_millis(ms),
        }
    }

    #[test]
    fn only_restarts_within_the_window_count() {
        let t0 = Instant::now();
        let s = Duration::from_secs(1);
        let mut h = History::default();
        for at in [0, 100, 250, 252] {
            h.push(t0 + at * s);
        }
        let now = t0 + 253 * s;
        assert_eq!(h.total(), 4);
        assert_eq!(h.counted(None, now), 4);
        assert_eq!(h.counted(Some(60 * s), now), 2);
        // A restart exactly one window old no longer counts.
        assert_eq!(h.counted(Some(3 * s), now), 1);
        assert_eq!(h.counted(Some(s), now), 0);
        let windowed = Policy {
            window: Some(60 * s),
            ..policy(Restart::OnFailure, 3, 0)
        };
        let sigkill = killed(9);
        assert_eq!(
            windowed.decide(&sigkill, h.counted(windowed.window, now)),
            Decision::Restart(Duration::ZERO)
        );
        h.push(now);
        h.push(now);
        assert!(matches!(
            windowed.decide(&sigkill, h.counted(windowed.window, now)),
            Decision::Fail(w) if w.contains("after 4 restart(s) in 60 s")
        ));
    }

    #[test]
    fn each_policy_decides_as_documented() {
        let sigkill = killed(9);
        assert_eq!(code_and_signal(&sigkill), (-1, 9));
        assert_eq!(code_and_signal(&exited(3)), (3, 0));
        let never = policy(Restart::Never, 0, 0);
        assert!(matches!(never.decide(&sigkill, 0), Decision::Fail(w) if w.contains("never")));
        assert_eq!(never.decide(&exited(0), 0), Decision::LetGo);
        let on_failure = policy(Restart::OnFailure, 2, 250);
        assert_eq!(
            on_failure.decide(&sigkill, 0),
            Decision::Restart(Duration::from_millis(250))
        );
        assert_eq!(
            on_failure.decide(&exited(1), 1),
            Decision::Restart(Duration::from_millis(250))
        );
        assert!(
            matches!(on_failure.decide(&exited(1), 2), Decision::Fail(w) if w.contains("after 2 restart"))
        );
        assert_eq!(on_failure.decide(&exited(0), 0), Decision::LetGo);
        let always = policy(Restart::Always, 0, 0);
        assert_eq!(
            always.decide(&exited(0), 1000),
            Decision::Restart(Duration::ZERO)
        );
    }
}

//! The motion layer's hot standby (`standby = true` in `[process.motion]`).
//!
//! A second motion process (`capstep node motion --standby PID`) shadows the
//! running one: it steps its own core on the same inputs and adopts the
//! running one's MotionState, and publishes nothing while that process
//! lives. In the cycle whose outputs do not come because PID has died, it
//! publishes its own: a crash of the motion layer costs no deadline. The
//! supervisor starts the standby once the pipeline runs, names it `motion`
//! when the running process dies (a restart with no downtime), and then
//! starts the next standby.

use std::ffi::OsString;
use std::time::{Duration, Instant};

use super::plan::Planned;
use super::restart::{History, Policy};
use super::rt::RtSpec;

/// The standby's name on the console and in `capstep status`.
pub const STANDBY: &str = "motion-standby";
/// Least time between two starts of a standby.
const RETRY: Duration = Duration::from_secs(1);

/// The supervisor's record of the standby slot.
#[derive(Debug, Clone)]
pub struct Standby {
    /// Motion's plan, as the launch file gave it.
    motion: Planned,
    /// Index of motion in the plan (for the console's colour).
    pub index: usize,
    /// When standbys were started.
    starts: History,
    /// How many may be started within `window` (`None`: any number).
    max_starts: Option<u64>,
    window: Option<Duration>,
    last_start: Option<Instant>,
}

impl Standby {
    /// The slot for motion's plan, when it asks for a standby. Each
    /// restart of motion that its `policy` allows may use a standby, plus
    /// the first one.
    pub fn of(planned: &[Planned], policy: &Policy) -> Option<Self> {
        let index = planned.iter().position(|p| p.name == "motion")?;
        planned[index].standby.then(|| Self {
            motion: planned[index].clone(),
            index,
            starts: History::default(),
            max_starts: (policy.max_restarts > 0).then_some(policy.max_restarts + 1),
            window: policy.window,
            last_start: None,
        })
    }

    /// True when a new standby may start now.
    pub fn may_start(&self, now: Instant) -> bool {
        self.max_starts
            .is_none_or(|m| self.starts.counted(self.window, now) < m)
            && self.last_start.is_none_or(|t| now - t >= RETRY)
    }

    /// The standby's command line, watching `pid`; counts the start.
    pub fn plan(&mut self, pid: u32, cpus: usize) -> Planned {
        let now = Instant::now();
        self.starts.push(now);
        self.last_start = Some(now);
        let mut p = self.motion.clone();
        p.name = STANDBY.to_owned();
        p.wait_ready = false;
        p.standby = false;
        p.args
            .extend([OsString::from("--standby"), pid.to_string().into()]);
        p.rt = off_the_chain(&p.rt, cpus);
        p
    }
}

impl Standby {
    /// Puts a promoted standby (pid) where motion runs: motion's priority
    /// and CPUs, for each of its threads. Returns the warnings.
    pub fn to_motions_place(&self, pid: u32) -> Vec<String> {
        let tids: Vec<u32> = std::fs::read_dir(format!("/proc/{pid}/task"))
            .map(|d| {
                d.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
                    .collect()
            })
            .unwrap_or_else(|_| vec![pid]);
        tids.into_iter()
            .flat_map(|tid| super::rt::apply(&self.motion.rt, tid))
            .collect()
    }
}

/// The standby's scheduling: motion's priority and mlock, on the CPUs that
/// motion's `cpus` leave free (so that it never delays the chain), or on
/// motion's own when none are left.
fn off_the_chain(rt: &RtSpec, cpus: usize) -> RtSpec {
    let free = rt.cpus.as_ref().map(|taken| {
        let free: Vec<usize> = (0..cpus).filter(|c| !taken.contains(c)).collect();
        if free.is_empty() {
            taken.clone()
        } else {
            free
        }
    });
    RtSpec {
        cpus: free,
        ..rt.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Restart;

    fn motion() -> Vec<Planned> {
        vec![Planned {
            name: "motion".into(),
            program: "capstep".into(),
            args: Vec::new(),
            env: Default::default(),
            is_node: true,
            wait_ready: true,
            rt: RtSpec::default(),
            console_input: false,
            standby: true,
        }]
    }

    fn policy(max_restarts: u64, window: Option<Duration>) -> Policy {
        Policy {
            restart: Restart::OnFailure,
            max_restarts,
            window,
            backoff: Duration::ZERO,
        }
    }

    /// Starts standbys as fast as the retry allows until refused; how many.
    fn starts(policy: &Policy, for_s: u64) -> u64 {
        let mut s = Standby::of(&motion(), policy).unwrap();
        let t0 = Instant::now() + Duration::from_secs(10_000);
        let mut n = 0;
        for i in 0..for_s {
            let now = t0 + Duration::from_secs(i);
            if s.may_start(now) {
                s.starts.push(now);
                s.last_start = Some(now);
                n += 1;
            }
        }
        n
    }

    #[test]
    fn standbys_are_limited_as_the_restarts_they_serve() {
        // The first standby and one per allowed restart: over the run, or
        // per window; no limit when restarts are unlimited.
        assert_eq!(starts(&policy(3, None), 300), 4);
        let minute = Some(Duration::from_secs(60));
        assert_eq!(starts(&policy(3, minute), 300), 20);
        assert_eq!(starts(&policy(0, None), 300), 300);
    }

    #[test]
    fn the_standby_runs_off_the_chains_cpus() {
        let rt = RtSpec {
            priority: Some(70),
            cpus: Some(vec![1]),
            mlock: true,
        };
        let s = off_the_chain(&rt, 2);
        assert_eq!(s.cpus, Some(vec![0]));
        assert_eq!((s.priority, s.mlock), (Some(70), true));
        // One CPU, the chain's: the standby shares it.
        let one = RtSpec {
            cpus: Some(vec![0]),
            ..rt.clone()
        };
        assert_eq!(off_the_chain(&one, 1).cpus, Some(vec![0]));
        assert_eq!(off_the_chain(&RtSpec::default(), 2), RtSpec::default());
    }
}

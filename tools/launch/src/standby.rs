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
    /// Standbys started so far, and how many may be.
    pub starts: u64,
    pub max_starts: u64,
    last_start: Option<Instant>,
}

impl Standby {
    /// The slot for motion's plan, when it asks for a standby. Each
    /// restart of motion may use a standby, plus the first one.
    pub fn of(planned: &[Planned], max_restarts: u64) -> Option<Self> {
        let index = planned.iter().position(|p| p.name == "motion")?;
        planned[index].standby.then(|| Self {
            motion: planned[index].clone(),
            index,
            starts: 0,
            max_starts: max_restarts + 1,
            last_start: None,
        })
    }

    /// True when a new standby may start now.
    pub fn may_start(&self, now: Instant) -> bool {
        self.starts < self.max_starts && self.last_start.is_none_or(|t| now - t >= RETRY)
    }

    /// The standby's command line, watching `pid`; counts the start.
    pub fn plan(&mut self, pid: u32, cpus: usize) -> Planned {
        self.starts += 1;
        self.last_start = Some(Instant::now());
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

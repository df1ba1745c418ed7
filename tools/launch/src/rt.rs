//! Optional real-time scheduling of a launched process (launch file keys
//! `priority`, `cpus`, `mlock` of a `[process.<name>]` table).
//!
//! The launcher applies the scheduling policy and the CPU affinity to the
//! child's pid right after spawning it (`sched_setscheduler(2)`,
//! `sched_setaffinity(2)`); `mlockall(2)` only acts on the calling process,
//! so the launcher sets [`MLOCK_ENV`] in the child's environment and a
//! `capstep` process locks its own memory before it starts its work
//! ([`mlock_from_env`]). Whatever the system refuses (no `CAP_SYS_NICE`, no
//! such CPU, `RLIMIT_MEMLOCK`) becomes a warning: the process runs with the
//! normal policy.

/// Environment variable asking a `capstep` process to `mlockall` itself.
pub const MLOCK_ENV: &str = "CAPSTEP_MLOCKALL";

/// Highest SCHED_FIFO priority (`sched_get_priority_max(SCHED_FIFO)` on Linux).
pub const MAX_PRIORITY: u64 = 99;

/// Real-time settings of one process; the default is none of them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RtSpec {
    /// SCHED_FIFO with this priority (1..=99); `None`: the normal policy.
    pub priority: Option<u8>,
    /// Run only on these CPUs (indices as in `/proc/cpuinfo`); `None`: any.
    pub cpus: Option<Vec<usize>>,
    /// Lock every present and future page in memory (`mlockall`).
    pub mlock: bool,
}

impl RtSpec {
    /// True when nothing is asked.
    pub fn is_empty(&self) -> bool {
        self.priority.is_none() && self.cpus.is_none() && !self.mlock
    }

    /// The environment the child needs (only [`MLOCK_ENV`] for now).
    pub fn env(&self) -> Option<(String, String)> {
        self.mlock.then(|| (MLOCK_ENV.to_owned(), "1".to_owned()))
    }

    /// `SCHED_FIFO 80, CPUs [1], mlock` (for messages).
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(p) = self.priority {
            parts.push(format!("SCHED_FIFO {p}"));
        }
        if let Some(c) = &self.cpus {
            parts.push(format!("CPUs {c:?}"));
        }
        if self.mlock {
            parts.push("mlock".to_owned());
        }
        parts.join(", ")
    }
}

/// Applies the policy and the affinity of `spec` to process `pid`. Returns
/// one warning per setting the system refused (the process keeps running
/// with the normal policy or every CPU); empty when all were applied.
pub fn apply(spec: &RtSpec, pid: u32) -> Vec<String> {
    let mut warnings = Vec::new();
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return vec![format!("pid {pid} out of range: no real-time settings")];
    };
    if let Some(prio) = spec.priority {
        let param = libc::sched_param {
            sched_priority: i32::from(prio),
        };
        // SAFETY: `param` is a valid sched_param for the duration of the call.
        let r = unsafe { libc::sched_setscheduler(pid, libc::SCHED_FIFO, &param) };
        if r != 0 {
            warnings.push(format!(
                "SCHED_FIFO {prio} refused ({}; needs CAP_SYS_NICE or RLIMIT_RTPRIO): normal scheduling",
                std::io::Error::last_os_error()
            ));
        }
    }
    if let Some(cpus) = &spec.cpus {
        if let Err(e) = set_affinity(pid, cpus) {
            warnings.push(format!("CPU affinity {cpus:?} refused ({e}): any CPU"));
        }
    }
    warnings
}

fn set_affinity(pid: libc::pid_t, cpus: &[usize]) -> std::io::Result<()> {
    // SAFETY: cpu_set_t is plain data; all-zero is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    let max = 8 * std::mem::size_of::<libc::cpu_set_t>();
    for &c in cpus {
        if c >= max {
            return Err(std::io::Error::from_raw_os_error(libc::EINVAL));
        }
        // SAFETY: c < CPU_SETSIZE, checked above.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    // SAFETY: `set` is a valid cpu_set_t of the size passed.
    let r = unsafe { libc::sched_setaffinity(pid, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// The scheduling policy and priority of process `pid` (0: this one), as
/// `sched_getscheduler`/`sched_getparam` report them.
#[cfg(test)]
pub fn policy_of(pid: u32) -> Option<(i32, i32)> {
    let pid = libc::pid_t::try_from(pid).ok()?;
    // SAFETY: plain system calls; `param` is valid for the call.
    unsafe {
        let policy = libc::sched_getscheduler(pid);
        let mut param = libc::sched_param { sched_priority: 0 };
        (policy >= 0 && libc::sched_getparam(pid, &mut param) == 0)
            .then_some((policy, param.sched_priority))
    }
}

/// Called by `capstep` before it dispatches: with [`MLOCK_ENV`] set (by the
/// launcher, for a process with `mlock = true`), locks all present and
/// future pages. A refusal is returned as a warning; the process goes on.
pub fn mlock_from_env() -> Option<String> {
    std::env::var_os(MLOCK_ENV).filter(|v| v == "1")?;
    mlock_all()
}

/// Locks all present and future pages of this process (`mlockall`); a
/// refusal is returned as a warning.
pub fn mlock_all() -> Option<String> {
    // SAFETY: mlockall has no memory-safety preconditions.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    (r != 0).then(|| {
        format!(
            "mlockall refused ({}; needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK): pages may be swapped",
            std::io::Error::last_os_error()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_spec_applies_nothing() {
        let s = RtSpec::default();
        assert!(s.is_empty());
        assert_eq!(s.env(), None);
        assert!(apply(&s, std::process::id()).is_empty());
    }

    #[test]
    fn affinity_to_an_impossible_cpu_is_a_warning_not_a_failure() {
        // A child of our own, so this process's scheduling is untouched.
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .expect("sleep");
        let spec = RtSpec {
            cpus: Some(vec![100_000]),
            ..Default::default()
        };
        let w = apply(&spec, child.id());
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("affinity"), "{w:?}");
        // CPU 0 always exists.
        let ok = RtSpec {
            cpus: Some(vec![0]),
            ..Default::default()
        };
        assert!(apply(&ok, child.id()).is_empty());
        // SCHED_FIFO: applied where permitted (then the policy reads back),
        // else exactly one warning.
        let fifo = RtSpec {
            priority: Some(10),
            ..Default::default()
        };
        let w = apply(&fifo, child.id());
        if w.is_empty() {
            assert_eq!(policy_of(child.id()), Some((libc::SCHED_FIFO, 10)));
        } else {
            assert_eq!(w.len(), 1);
            assert_eq!(policy_of(child.id()).map(|p| p.0), Some(libc::SCHED_OTHER));
        }
        let _ = child.kill();
        let _ = child.wait();
    }

    fn parse(text: &str) -> Result<crate::LaunchConfig, String> {
        crate::LaunchConfig::parse("rt.toml", std::path::Path::new("."), text)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn launch_file_keys() {
        let cfg = parse(
            "[process.simulator]\npriority = 60\ncpus = [1]\nmlock = true\n\
             [process.estimator]\npriority = 99\ncpus = [0, 1]\n[process.balance]\n",
        )
        .unwrap();
        let rt = |n: &str| {
            cfg.processes
                .iter()
                .find(|p| p.name == n)
                .map(|p| p.rt.clone())
                .unwrap()
        };
        assert_eq!(
            rt("simulator"),
            RtSpec {
                priority: Some(60),
                cpus: Some(vec![1]),
                mlock: true
            }
        );
        assert_eq!(rt("estimator").priority, Some(99));
        assert_eq!(rt("estimator").cpus, Some(vec![0, 1]));
        assert!(!rt("estimator").mlock);
        assert!(rt("balance").is_empty());
    }

    #[test]
    fn bad_launch_file_keys_name_line_and_key() {
        for (text, key) in [
            ("[process.motion]\npriority = 0\n", "priority"),
            ("[process.motion]\n\npriority = 100\n", "priority"),
            ("[process.motion]\npriority = -3\n", "priority"),
            ("[process.motion]\ncpus = []\n", "cpus"),
            ("[process.motion]\ncpus = [\"1\"]\n", "cpus"),
            ("[process.motion]\ncpus = 1\n", "cpus"),
            ("[process.motion]\nmlock = \"yes\"\n", "mlock"),
        ] {
            let e = parse(text).expect_err(text);
            assert!(e.contains(key), "{text}: {e}");
            let line = text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
            assert!(e.contains(&format!(":{line}")), "{text}: {e}");
        }
    }

    #[test]
    fn describe_and_env() {
        let s = RtSpec {
            priority: Some(80),
            cpus: Some(vec![1]),
            mlock: true,
        };
        assert_eq!(s.describe(), "SCHED_FIFO 80, CPUs [1], mlock");
        assert_eq!(s.env(), Some((MLOCK_ENV.to_owned(), "1".to_owned())));
    }
}

//! A CPU for a lockstep run's chain.
//!
//! In lockstep each cycle is handed along the chain simulator → estimator →
//! balance → motion → simulator, one process at a time. When the next
//! process sleeps on the other CPU, every hand-off wakes an idle vCPU, and
//! on this class of machine that costs more than the layers' work
//! (BENCHMARKS.md, "Speed": 0.64–0.79 of the bare simulator unpinned, 0.90–
//! 0.92 with the chain on one CPU). So a lockstep run keeps its chain on one
//! CPU, as realtime does; and so that runs side by side (tests, experiment
//! trials) do not pile onto the same CPU, each takes a *lease* on its CPU:
//! an exclusive `flock` on `capstep-cpu-<N>.lock` in the temp directory,
//! released when the launcher exits, however it exits. A run that finds
//! every CPU leased runs unpinned.

use std::fs::{File, OpenOptions};
use std::os::fd::AsRawFd;
use std::path::PathBuf;

/// A CPU held for one run; the lock is released on drop.
#[derive(Debug)]
pub struct CpuLease {
    pub cpu: usize,
    _lock: File,
}

fn lock_path(cpu: usize) -> PathBuf {
    std::env::temp_dir().join(format!("capstep-cpu-{cpu}.lock"))
}

/// Tries to lease one CPU of `allowed`: first `home` (the CPU the launch
/// file gives the chain), then the others in ascending order. `None` when
/// every one is leased (or no lock file can be opened).
pub fn take(home: usize, allowed: &[usize]) -> Option<CpuLease> {
    let mut order: Vec<usize> = allowed.iter().copied().filter(|&c| c == home).collect();
    order.extend(allowed.iter().copied().filter(|&c| c != home));
    order.into_iter().find_map(|cpu| {
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(lock_path(cpu))
            .ok()?;
        // SAFETY: `file` is an open descriptor for the duration of the call.
        let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        (r == 0).then_some(())?;
        Some(CpuLease { cpu, _lock: file })
    })
}

/// The CPUs this process may run on (`sched_getaffinity`), ascending.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: cpu_set_t is plain data; all-zero is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `set` is a valid cpu_set_t of the size passed.
    let r = unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if r != 0 {
        return Vec::new();
    }
    let max = 8 * std::mem::size_of::<libc::cpu_set_t>();
    // SAFETY: c < CPU_SETSIZE.
    (0..max)
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect()
}

/// The launch file's CPU set `cpus` with `home` and `leased` swapped: the
/// chain moves to the leased CPU, and whatever the file put on that CPU
/// (motion's standby, the logger) moves to `home`.
pub fn remap(cpus: &[usize], home: usize, leased: usize) -> Vec<usize> {
    cpus.iter()
        .map(|&c| match c {
            c if c == home => leased,
            c if c == leased => home,
            c => c,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remap_swaps_the_home_cpu_with_the_leased_one() {
        assert_eq!(remap(&[1], 1, 0), vec![0]);
        assert_eq!(remap(&[0], 1, 0), vec![1]);
        assert_eq!(remap(&[0, 2], 1, 1), vec![0, 2]);
        assert_eq!(remap(&[1, 2], 1, 3), vec![3, 2]);
    }

    #[test]
    fn a_leased_cpu_is_not_leased_twice_and_is_released_on_drop() {
        // CPUs far beyond any machine's, so that no real run's lease interferes.
        let allowed = [9001, 9002];
        let a = take(9002, &allowed).expect("a free CPU");
        assert_eq!(a.cpu, 9002, "the home CPU first");
        let b = take(9002, &allowed).expect("the other CPU");
        assert_eq!(b.cpu, 9001);
        assert!(take(9002, &allowed).is_none(), "every CPU leased");
        drop(a);
        let c = take(9002, &allowed).expect("released on drop");
        assert_eq!(c.cpu, 9002);
    }

    #[test]
    fn this_process_may_run_on_some_cpu() {
        assert!(!allowed_cpus().is_empty());
    }
}

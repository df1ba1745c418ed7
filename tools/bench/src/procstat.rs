//! CPU use of the pipeline's processes, read from `/proc/<pid>/stat`
//! (`proc(5)`): utime + stime in clock ticks, sampled while they run.
//! A process's CPU use is the ticks it accumulated between its first and
//! last sample over the wall time between them, as % of one core.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The fields of one `/proc/<pid>/stat` line that the bench uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stat {
    pub pid: i32,
    /// The executable's name (`comm`, at most 15 bytes, may contain spaces
    /// and parentheses).
    pub comm: String,
    pub ppid: i32,
    /// User plus system CPU time, clock ticks (`utime` + `stime`).
    pub cpu_ticks: u64,
    /// Real-time priority (field 40, `rt_priority`; 0 for normal policies).
    pub rt_priority: u32,
    /// Scheduling policy (field 41: 0 SCHED_OTHER, 1 SCHED_FIFO, 2 SCHED_RR, ...).
    pub policy: u32,
}

impl Stat {
    /// `SCHED_FIFO 80`, `SCHED_OTHER`, ...
    pub fn sched(&self) -> String {
        let name = match self.policy {
            0 => "SCHED_OTHER",
            1 => "SCHED_FIFO",
            2 => "SCHED_RR",
            3 => "SCHED_BATCH",
            5 => "SCHED_IDLE",
            6 => "SCHED_DEADLINE",
            _ => "SCHED_?",
        };
        if self.rt_priority > 0 {
            format!("{name} {}", self.rt_priority)
        } else {
            name.to_owned()
        }
    }
}

/// Parses a `/proc/<pid>/stat` line: `pid (comm) state ppid ... utime stime ...`
/// (fields 1, 2, 4, 14, 15, 40 and 41 of `proc(5)`). `comm` is everything between the
/// first `(` and the last `)`. `None` when the line is not of that form.
pub fn parse_stat(line: &str) -> Option<Stat> {
    let open = line.find('(')?;
    let close = line.rfind(')')?;
    if close < open {
        return None;
    }
    let pid = line[..open].trim().parse().ok()?;
    let comm = line[open + 1..close].to_owned();
    // After the comm: field 3 (state) is index 0, so field n is index n - 3.
    let rest: Vec<&str> = line[close + 1..].split_whitespace().collect();
    let field = |n: usize| rest.get(n - 3).copied();
    let ppid = field(4)?.parse().ok()?;
    let utime: u64 = field(14)?.parse().ok()?;
    let stime: u64 = field(15)?.parse().ok()?;
    // Fields 40 and 41 exist since Linux 2.5.19; absent: a normal policy.
    let num = |n: usize| field(n).and_then(|f| f.parse().ok()).unwrap_or(0);
    Some(Stat {
        pid,
        comm,
        ppid,
        cpu_ticks: utime + stime,
        rt_priority: num(40),
        policy: num(41),
    })
}

/// The process's name for the report, from its command line (NUL-separated
/// `/proc/<pid>/cmdline`): `capstep node <name> ...` gives `<name>`, any
/// other program its file name.
pub fn name_from_cmdline(cmdline: &[u8]) -> Option<String> {
    let args: Vec<String> = cmdline
        .split(|&b| b == 0)
        .filter(|a| !a.is_empty())
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect();
    let exe = args.first()?;
    if args.get(1).map(String::as_str) == Some("node") {
        if let Some(n) = args.get(2) {
            return Some(n.clone());
        }
    }
    Path::new(exe)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
}

/// Clock ticks per second (`sysconf(_SC_CLK_TCK)`, 100 on Linux).
pub fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf has no preconditions.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 {
        t as f64
    } else {
        100.0
    }
}

/// First and last sample of one process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    pub first_ticks: u64,
    pub first_at: Instant,
    pub last_ticks: u64,
    pub last_at: Instant,
}

impl Span {
    /// CPU use between the two samples, % of one core; `None` when they are
    /// less than 0.5 s apart (too few ticks to mean anything).
    pub fn percent(&self, ticks_per_s: f64) -> Option<f64> {
        let wall = self.last_at.duration_since(self.first_at).as_secs_f64();
        (wall >= 0.5).then(|| {
            100.0 * self.last_ticks.saturating_sub(self.first_ticks) as f64 / ticks_per_s / wall
        })
    }
}

/// Per process: its name, span and last seen scheduling policy.
pub type Spans = BTreeMap<i32, (String, Span, String)>;

/// What the sampler saw of the processes of one name.
#[derive(Debug, Clone, PartialEq)]
pub struct Usage {
    /// CPU use, % of one core (several pids of one name are summed).
    pub percent: f64,
    /// Scheduling policy and priority as last seen (`/proc/<pid>/stat`).
    pub sched: String,
}

/// Samples every child of this process (and this process itself, as
/// `launcher`) every `every` until stopped.
pub struct Sampler {
    stop: Arc<AtomicBool>,
    spans: Arc<Mutex<Spans>>,
    thread: Option<JoinHandle<()>>,
}

impl Sampler {
    pub fn start(every: Duration) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let spans = Arc::new(Mutex::new(Spans::new()));
        let (s, sp) = (stop.clone(), spans.clone());
        let thread = std::thread::spawn(move || {
            let me = std::process::id() as i32;
            while !s.load(Ordering::SeqCst) {
                let now = Instant::now();
                let seen = scan(me);
                if let Ok(mut map) = sp.lock() {
                    for (pid, name, ticks, sched) in seen {
                        map.entry(pid)
                            .and_modify(|(n, span, s)| {
                                // Seen before its exec it was named after
                                // us; an exiting process has no command line.
                                if let Some(from_cmdline) = &name.1 {
                                    n.clone_from(from_cmdline);
                                }
                                span.last_ticks = ticks;
                                span.last_at = now;
                                s.clone_from(&sched);
                            })
                            .or_insert((
                                name.1.unwrap_or(name.0),
                                Span {
                                    first_ticks: ticks,
                                    first_at: now,
                                    last_ticks: ticks,
                                    last_at: now,
                                },
                                sched,
                            ));
                    }
                }
                std::thread::sleep(every);
            }
        });
        Self {
            stop,
            spans,
            thread: Some(thread),
        }
    }

    /// Stops sampling; CPU use per process name, % of one core (a name
    /// seen with several pids, e.g. after a restart, is summed).
    pub fn finish(mut self) -> BTreeMap<String, Usage> {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let tps = clock_ticks_per_s();
        let mut out = BTreeMap::new();
        if let Ok(map) = self.spans.lock() {
            for (name, span, sched) in map.values() {
                if let Some(p) = span.percent(tps) {
                    let u = out.entry(name.clone()).or_insert(Usage {
                        percent: 0.0,
                        sched: sched.clone(),
                    });
                    u.percent += p;
                }
            }
        }
        out
    }
}

/// CPU % per name (rounded to 0.01) and scheduling policy per name.
pub fn split(usage: BTreeMap<String, Usage>) -> (BTreeMap<String, f64>, BTreeMap<String, String>) {
    let cpu = usage
        .iter()
        .map(|(n, u)| (n.clone(), (u.percent * 100.0).round() / 100.0))
        .collect();
    let sched = usage.into_iter().map(|(n, u)| (n, u.sched)).collect();
    (cpu, sched)
}

/// A process's `comm` and, when it has one, the name from its command line.
type Names = (String, Option<String>);

/// This process (as `launcher`) and its living children: pid, names,
/// ticks, policy.
fn scan(me: i32) -> Vec<(i32, Names, u64, String)> {
    let mut out = Vec::new();
    if let Some(s) = read_stat(me) {
        let names = (s.comm.clone(), Some("launcher".to_owned()));
        out.push((me, names, s.cpu_ticks, s.sched()));
    }
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<i32>().ok()) else {
            continue;
        };
        let Some(s) = read_stat(pid).filter(|s| s.ppid == me) else {
            continue;
        };
        // An exiting process has no command line any more.
        let name = std::fs::read(format!("/proc/{pid}/cmdline"))
            .ok()
            .and_then(|c| name_from_cmdline(&c));
        out.push((pid, (s.comm.clone(), name), s.cpu_ticks, s.sched()));
    }
    out
}

fn read_stat(pid: i32) -> Option<Stat> {
    parse_stat(&std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_line_with_spaces_and_parentheses_in_comm() {
        // A real line's shape (proc(5)): utime = 1234, stime = 56.
        let line = "4242 (cap step) (x)) S 17 4242 4242 0 -1 4194560 1021 0 0 0 \
                    1234 56 0 0 20 0 3 0 5000 12345678 900 18446744073709551615";
        let s = parse_stat(line).expect("parses");
        assert_eq!(s.pid, 4242);
        assert_eq!(s.comm, "cap step) (x)");
        assert_eq!(s.ppid, 17);
        assert_eq!(s.cpu_ticks, 1290);
        // Too short for fields 40/41: a normal policy.
        assert_eq!(
            (s.rt_priority, s.policy, s.sched().as_str()),
            (0, 0, "SCHED_OTHER")
        );
        // Fields 40 = 80 and 41 = 1: SCHED_FIFO 80.
        let mut fields: Vec<String> = (3..=52).map(|n| n.to_string()).collect();
        fields[40 - 3] = "80".into();
        fields[41 - 3] = "1".into();
        fields[14 - 3] = "7".into();
        fields[15 - 3] = "8".into();
        fields[4 - 3] = "1".into();
        let s = parse_stat(&format!("9 (sim) {}", fields.join(" "))).unwrap();
        assert_eq!((s.ppid, s.cpu_ticks), (1, 15));
        assert_eq!(s.sched(), "SCHED_FIFO 80");
        assert_eq!(parse_stat("4242 (x) S 17"), None);
        assert_eq!(parse_stat("garbage"), None);
    }

    #[test]
    fn own_stat_is_readable() {
        let me = std::process::id() as i32;
        let s = read_stat(me).expect("/proc/self/stat");
        assert_eq!(s.pid, me);
        assert_eq!(s.ppid, nix::unistd::getppid().as_raw());
    }

    #[test]
    fn names_from_command_lines() {
        let c = b"/x/capstep\0node\0estimator\0--instance\0b\0";
        assert_eq!(name_from_cmdline(c).as_deref(), Some("estimator"));
        assert_eq!(
            name_from_cmdline(b"/usr/bin/python3\0x.py\0").as_deref(),
            Some("python3")
        );
        assert_eq!(name_from_cmdline(b""), None);
    }

    #[test]
    fn percent_of_one_core() {
        let t0 = Instant::now();
        let span = Span {
            first_ticks: 100,
            first_at: t0,
            last_ticks: 350,
            last_at: t0 + Duration::from_secs(10),
        };
        // 250 ticks of 10 ms = 2.5 s of CPU in 10 s.
        assert!((span.percent(100.0).unwrap() - 25.0).abs() < 1e-9);
        let short = Span {
            last_at: t0 + Duration::from_millis(100),
            ..span
        };
        assert_eq!(short.percent(100.0), None);
    }
}

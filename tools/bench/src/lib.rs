//! `capstep bench`: measures the real process pipeline.
//!
//! - **Realtime latency** (default): the launch file's process set
//!   (estimator, balance, motion, simulator; no logger) paced to the wall
//!   clock at `--rate` Hz for `--duration` s, walking on the spot (V = 0, no
//!   push). Reports the end-to-end latency Sensors[k] → JointTargets[k] the
//!   simulator measures (p50, p99, p99.9, max), the missed deadlines, and
//!   the CPU use of every process (`/proc/<pid>/stat`, see [`procstat`]).
//! - **Speed** (`--speed`): the lockstep sim speed of the full pipeline
//!   with logging, against the bare simulator stepping the same robot with
//!   no controller (`capstep node simulator --hold`), and their ratio.

pub mod bus_probe;
pub mod echo;
mod physics;
mod procstat;
mod realtime;
mod speed;

use std::path::PathBuf;
use std::process::ExitCode;

use capstep_launch::rt::RtSpec;
use capstep_launch::{self as launch, LaunchArgs, LaunchConfig};

/// `capstep bench` options.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Realtime (default): prints p50/p99/p99.9/max latency, missed deadlines and \
CPU per process; with --json one JSON object {rate_hz, physics_hz, \
duration_s, latency_us: {p50, p99, p999, max, samples}, missed_deadlines, \
cycles, cpu: {<process>: % of one core}, ...}. The physics rate is the \
smallest whole multiple of the control rate that is >= 1000 Hz.

--speed: lockstep with an MCAP log, then the bare held simulator; prints \
both sim speeds and their ratio.

--physics: the held robot stepped in rapier and in MuJoCo (Python `mujoco`, \
pip install -r scripts/physics-peer/requirements.txt), alternately --repeat \
times; prints each engine's per-step cost and speed, their ratio, and the \
CoM trajectories after the same push compared.

Exit status: 0 measured; 1 the robot fell; 2 bad input or a process failed; \
130 interrupted.")]
pub struct BenchArgs {
    /// Launch file [default: ./launch.toml, else the built-in one]; its
    /// processes, parameters and real-time keys are used.
    pub launch_file: Option<PathBuf>,
    /// Control rate, Hz [default: 1000 (realtime), the launch file's (--speed)].
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// Sim seconds to run [default: 10 (realtime), 20 (--speed)].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Measure lockstep sim speed (pipeline with logging vs. bare simulator).
    #[arg(long)]
    pub speed: bool,
    /// Compare the simulator's physics with MuJoCo's on the same robot.
    #[arg(long, conflicts_with_all = ["speed", "rt"])]
    pub physics: bool,
    /// --physics: timed physics steps per engine and run.
    #[arg(long, default_value_t = 5000, value_name = "N")]
    pub steps: usize,
    /// --physics: the push on the trunk's CoM, N·s, as x,y,z in W.
    #[arg(long, default_value = "0,1,0", value_name = "X,Y,Z")]
    pub push: String,
    /// --speed, --physics: alternate this many runs; the median counts.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// SCHED_FIFO falling along the chain (estimator 80 > balance 75 >
    /// motion 70 > simulator 60), every node on the last CPU, mlockall (overrides the
    /// launch file's real-time keys). Realtime only: --speed runs lockstep,
    /// where real-time keys do not apply.
    #[arg(long, conflicts_with = "speed")]
    pub rt: bool,
    /// --speed: the launch file's `cpus` as they are (`capstep launch
    /// --pin`), and the bare simulator on the simulator's CPUs. Without it,
    /// each run leases a free CPU for its chain, as `capstep launch` does in
    /// lockstep, and the bare simulator runs on a leased CPU too.
    #[arg(long, requires = "speed", conflicts_with = "no_pin")]
    pub pin: bool,
    /// --speed: no CPU affinity for any run (`capstep launch --no-pin`).
    #[arg(long, requires = "speed")]
    pub no_pin: bool,
    /// Bus instance [default: bench-<pid>].
    #[arg(long, value_name = "NAME")]
    pub instance: Option<String>,
}

/// `--rt`: SCHED_FIFO priorities, on one CPU, falling along the chain
/// (estimator 80 > balance 75 > motion 70 > simulator 60). Each stage runs to
/// completion before the next: Sensors[k] wake the estimator and (without
/// preempting) the motion node, which then runs once, after the plan, instead
/// of waking for the sensors and again for the plan. One context switch per
/// hop; measured p50 at 1 kHz 110 → 72–90 µs against rising priorities.
/// Putting the simulator on the other CPU (so its physics step does not
/// evict the chain's caches) doubled p50: a cross-CPU wake-up costs more.
pub const CHAIN_PRIORITIES: [(&str, u8); 4] = [
    ("simulator", 60),
    ("estimator", 80),
    ("balance", 75),
    ("motion", 70),
];

/// `--rt` for one process: SCHED_FIFO `priority` on the last CPU, mlockall.
pub fn chain_rt(priority: u8) -> RtSpec {
    RtSpec {
        priority: Some(priority),
        cpus: Some(vec![
            std::thread::available_parallelism().map_or(0, |n| n.get() - 1)
        ]),
        mlock: true,
    }
}

/// The physics rate for control rate `hz`: the smallest whole multiple of
/// `hz` that is at least 1000 Hz (the simulator's default physics rate).
pub fn physics_for(hz: f64) -> f64 {
    let n = (1000.0 / hz - 1e-9).ceil().max(1.0);
    n * hz
}

fn positive(flag: &str, v: f64) -> anyhow::Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        anyhow::bail!("--{flag}: expected a finite number > 0, found {v}")
    }
}

/// The launch arguments of one measured run.
fn launch_args(instance: &str, duration: f64, report: PathBuf, realtime: bool) -> LaunchArgs {
    LaunchArgs {
        launch_file: None,
        scenario: None,
        duration: Some(duration),
        lockstep: !realtime,
        realtime,
        log: None,
        foxglove: None,
        report: Some(report),
        instance: Some(instance.to_owned()),
        robot: None,
        robot_config: None,
        no_standby: false,
        pin: false,
        no_pin: false,
    }
}

/// The launch file, set to walk on the spot (no scenario, V = 0) at `hz`.
fn prepared(args: &BenchArgs, hz: Option<f64>) -> anyhow::Result<LaunchConfig> {
    let mut cfg = launch::load(args.launch_file.as_deref())?;
    if let Some(hz) = hz {
        cfg.control_hz = hz;
        cfg.physics_hz = physics_for(hz);
    }
    cfg.scenario = None;
    cfg.log = None;
    if args.rt {
        for p in cfg.processes.iter_mut() {
            if let Some(&(_, prio)) = CHAIN_PRIORITIES.iter().find(|(n, _)| *n == p.name) {
                p.rt = chain_rt(prio);
            }
        }
    }
    Ok(cfg)
}

/// `/proc/loadavg`'s 1-minute figure: how busy the shared machine was.
pub fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// While it lives, this process's stdout goes to stderr: the launched
/// processes' output (which the launcher forwards to stdout) must not mix
/// with the bench's result.
struct StdoutToStderr(Option<i32>);

impl StdoutToStderr {
    fn new() -> Self {
        use std::io::Write;
        let _ = std::io::stdout().flush();
        // SAFETY: dup/dup2 on the process's own standard descriptors.
        let saved = unsafe { libc::dup(1) };
        if saved >= 0 && unsafe { libc::dup2(2, 1) } >= 0 {
            Self(Some(saved))
        } else {
            Self(None)
        }
    }
}

impl Drop for StdoutToStderr {
    fn drop(&mut self) {
        use std::io::Write;
        let _ = std::io::stdout().flush();
        if let Some(fd) = self.0.take() {
            // SAFETY: `fd` is the descriptor saved by `new`.
            unsafe {
                libc::dup2(fd, 1);
                libc::close(fd);
            }
        }
    }
}

/// Prints the bench's result on the real stdout.
fn print_stdout(text: &str) {
    println!("{text}");
}

/// Runs `capstep bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let rate = args.rate.map(|r| positive("rate", r)).transpose()?;
    let duration = args.duration.map(|d| positive("duration", d)).transpose()?;
    let instance = args
        .instance
        .clone()
        .unwrap_or_else(|| format!("bench-{}", std::process::id()));
    if args.physics {
        let push = parse_push(&args.push)?;
        if args.steps == 0 {
            anyhow::bail!("--steps: expected at least 1");
        }
        physics::run(&args, args.steps, push)
    } else if args.speed {
        speed::run(&args, rate, duration.unwrap_or(20.0), &instance)
    } else {
        realtime::run(
            &args,
            rate.unwrap_or(1000.0),
            duration.unwrap_or(10.0),
            &instance,
        )
    }
}

/// `--push x,y,z`: three finite numbers, N·s.
fn parse_push(s: &str) -> anyhow::Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("--push: {e} in {s:?} (expected x,y,z in N·s)"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|a| a.is_finite()) => Ok([x, y, z]),
        _ => anyhow::bail!("--push: expected three finite numbers x,y,z in N·s, found {s:?}"),
    }
}

/// Runs `f` with stdout sent to stderr (see [`StdoutToStderr`]).
pub fn quiet<T>(f: impl FnOnce() -> T) -> T {
    let _guard = StdoutToStderr::new();
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn physics_rate_is_a_whole_multiple_of_at_least_1000_hz() {
        for (hz, want) in [
            (100.0, 1000.0),
            (200.0, 1000.0),
            (300.0, 1200.0),
            (500.0, 1000.0),
            (1000.0, 1000.0),
            (2000.0, 2000.0),
            (0.5, 1000.0),
        ] {
            let p = physics_for(hz);
            assert_eq!(p, want, "{hz} Hz");
            let ratio = p / hz;
            assert!((ratio - ratio.round()).abs() < 1e-9 && ratio >= 1.0);
        }
    }

    #[test]
    fn a_push_is_three_finite_numbers() {
        assert_eq!(parse_push("0, 1.5,-2").unwrap(), [0.0, 1.5, -2.0]);
        for bad in ["1,2", "1,2,3,4", "a,b,c", "1,inf,0", ""] {
            let e = parse_push(bad).unwrap_err().to_string();
            assert!(e.starts_with("--push:"), "{bad}: {e}");
        }
    }
}

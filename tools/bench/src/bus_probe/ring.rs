//! `capstep bus-probe ring`: the floor of the bus. A ring of `--procs`
//! processes passes one message around at `--rate` Hz with no compute at all;
//! the round trip is the least any one-process-per-layer pipeline on this
//! machine can take from Sensors[k] to JointTargets[k].
//!
//! The ring uses the pipeline's own topics, bus code and waiting: this process
//! is the clock and plays the simulator (sleeps to absolute deadlines, stamps
//! `Sensors[k]` with CLOCK_MONOTONIC, publishes, then waits in its WaitSet for
//! `JointTargets[k]` with [`Subscriber::take_cycle`]); each relay plays a layer
//! (like `capstep node estimator`: [`Waiter::recv`] on its input, then publish
//! the output with the input's header). With 4 processes the topics are the
//! real chain sensors → state → step_plan → joint_targets; with 3,
//! sensors → state → joint_targets; with 2, sensors → joint_targets.
//!
//! The ring runs on a private instance (`ring-<pid>`). Relays get SIGTERM when
//! the run ends or fails, and when this process dies (`PR_SET_PDEATHSIG`).

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use capstep_interfaces::bus::{Bus, HasHeader, InstanceName, Subscriber, Waiter, Wake};
use capstep_interfaces::messages::{Header, JointTargets, Sensors, State, StepPlan};
use capstep_interfaces::Message;
use capstep_simulator::node::monotonic_ns;
use capstep_simulator::report::LatencyReport;
use nix::sys::signal::Signal;
use serde::Serialize;

use crate::{chain_rt, load_average, CHAIN_PRIORITIES};
use capstep_launch::rt::{self, RtSpec, MLOCK_ENV};

/// Exit status when SIGINT/SIGTERM ended the run (as `capstep launch`).
const INTERRUPTED: u8 = 130;
/// How long the relays may take to start and the first message to get round.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(10);
/// A message not back within this time means the ring is broken.
const REPLY_TIMEOUT: Duration = Duration::from_secs(1);
/// How long a relay may take to exit after SIGTERM before it is SIGKILLed.
const STOP_TIMEOUT: Duration = Duration::from_secs(5);

/// `capstep bus-probe ring` options.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Prints p50/p99/p99.9/max of the round trip (nearest rank), the iterations \
and the late ones (round trip > one period); with --json one JSON object \
{procs, topics, rate_hz, duration_s, iterations, late, round_trip_us: \
{samples, p50, p99, p999, max}, tick_lag_us: {...}, rt, warnings, \
load_average, instance, relay_pids}. tick_lag_us is how late the clock \
woke for each tick.

Exit status: 0 measured; 2 bad input or the ring broke; 130 interrupted.")]
pub struct RingArgs {
    /// Messages sent round per second.
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    pub rate: f64,
    /// Seconds to run; rate × duration messages are measured.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub duration: f64,
    /// Processes in the ring, this one included (2 to 4).
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub procs: usize,
    /// As `capstep bench --rt`: SCHED_FIFO falling along the ring (first
    /// relay 80 > 75 > 70), the clock at 60, every process on the last CPU,
    /// mlockall. Refused settings are warnings.
    #[arg(long)]
    pub rt: bool,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Bus instance [default: ring-<pid>].
    #[arg(long, value_name = "NAME")]
    pub instance: Option<InstanceName>,
}

/// `capstep bus-probe ring-relay`: one relay of a ring (spawned by `ring`).
#[derive(Debug, Clone, clap::Args)]
pub struct RelayArgs {
    #[arg(long)]
    pub instance: InstanceName,
    /// Processes in the ring.
    #[arg(long)]
    pub procs: usize,
    /// Position in the ring, 1..procs: reads topic index-1, writes topic index.
    #[arg(long)]
    pub index: usize,
}

/// The topics of a ring of `procs` processes: hop `i` goes from process `i`
/// to process `i + 1` (process 0 and `procs` being the clock).
fn ring_topics(procs: usize) -> anyhow::Result<&'static [&'static str]> {
    Ok(match procs {
        2 => &[Sensors::TOPIC, JointTargets::TOPIC],
        3 => &[Sensors::TOPIC, State::TOPIC, JointTargets::TOPIC],
        4 => &[
            Sensors::TOPIC,
            State::TOPIC,
            StepPlan::TOPIC,
            JointTargets::TOPIC,
        ],
        n => bail!("--procs: expected 2 to 4 processes, found {n}"),
    })
}

fn role(index: usize) -> String {
    format!("ring-relay-{index}")
}

/// Real-time settings of ring process `index` (0: the clock) with `--rt`:
/// the priorities of `capstep bench --rt`, relay `i` taking the place of
/// chain layer `i` (estimator, balance, motion), the clock the simulator's.
fn rt_spec(index: usize) -> RtSpec {
    chain_rt(CHAIN_PRIORITIES[index].1)
}

// ---------------------------------------------------------------------------
// Relay

pub fn relay(args: RelayArgs) -> anyhow::Result<ExitCode> {
    let topics = ring_topics(args.procs)?;
    let i = args.index;
    if !(1..args.procs).contains(&i) {
        bail!("--index: expected 1 to {}, found {i}", args.procs - 1);
    }
    let (from, to) = (topics[i - 1], topics[i]);
    macro_rules! hops {
        ($($a:ty => $b:ty),* $(,)?) => {
            $(if from == <$a>::TOPIC && to == <$b>::TOPIC {
                hop::<$a, $b>(&args.instance, i)?;
                return Ok(ExitCode::SUCCESS);
            })*
        };
    }
    hops!(
        Sensors => State,
        Sensors => JointTargets,
        State => StepPlan,
        State => JointTargets,
        StepPlan => JointTargets,
    );
    bail!("no relay from {from} to {to}")
}

/// The loop of a layer without its compute: wait for `I`, publish an `O`
/// with its header, until SIGTERM.
fn hop<I, O>(instance: &InstanceName, index: usize) -> anyhow::Result<()>
where
    I: Message + HasHeader,
    O: Message + HasHeader,
{
    let bus = Bus::open(instance, &role(index))?;
    let input = bus.subscriber::<I>()?;
    let output = bus.publisher::<O>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&input])?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready")
        .and_then(|()| out.flush())
        .context("write to stdout")?;
    let mut msg = O::default();
    while !bus.should_stop() {
        let Some(m) = waiter.recv(&input, Duration::from_secs(1))? else {
            continue;
        };
        *msg.header_mut() = *m.header();
        output.publish(&msg)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Relay processes, seen from the clock

/// The relay processes; SIGTERMed (then SIGKILLed) and reaped on drop.
struct Relays {
    children: Vec<(String, Child)>,
}

impl Relays {
    /// Starts relays 1..procs, applies `--rt` to each, and waits until every
    /// one has its ports open (prints "ready"). Returns the refused settings.
    fn start(
        instance: &InstanceName,
        procs: usize,
        realtime: bool,
    ) -> anyhow::Result<(Self, Vec<String>)> {
        let exe = std::env::current_exe().context("the path of capstep")?;
        let mut relays = Relays {
            children: Vec::new(),
        };
        let mut warnings = Vec::new();
        let (tx, rx) = mpsc::channel();
        for i in 1..procs {
            let mut cmd = Command::new(&exe);
            cmd.args(["bus-probe", "ring-relay", "--instance", instance.as_str()])
                .args(["--procs", &procs.to_string(), "--index", &i.to_string()])
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::inherit())
                // A Ctrl-C reaches the clock only; the clock stops the relays.
                .process_group(0);
            if realtime {
                cmd.env(MLOCK_ENV, "1");
            }
            let clock = nix::unistd::getpid();
            // SAFETY: between fork and exec the closure makes only
            // async-signal-safe system calls (prctl(2), getppid(2)) and
            // allocates nothing (as the launcher's `child::spawn`).
            unsafe {
                cmd.pre_exec(move || {
                    let gone = || std::io::Error::from_raw_os_error(libc::ESRCH);
                    nix::sys::prctl::set_pdeathsig(Signal::SIGTERM).map_err(|_| gone())?;
                    if nix::unistd::getppid() != clock {
                        return Err(gone());
                    }
                    Ok(())
                });
            }
            let mut child = cmd.spawn().with_context(|| format!("start {}", role(i)))?;
            if realtime {
                for w in rt::apply(&rt_spec(i), child.id()) {
                    warnings.push(format!("{}: {w}", role(i)));
                }
            }
            let stdout = child.stdout.take().expect("piped stdout");
            let tx = tx.clone();
            std::thread::spawn(move || {
                let mut lines = BufReader::new(stdout).lines();
                let first = lines.next().and_then(Result::ok);
                let _ = tx.send((i, first));
                // Drain (a relay prints nothing else) until it exits.
                for _ in lines {}
            });
            relays.children.push((role(i), child));
        }
        drop(tx);
        let deadline = Instant::now() + STARTUP_TIMEOUT;
        for _ in 1..procs {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok((_, Some(line))) if line.trim() == "ready" => {}
                Ok((i, line)) => bail!(
                    "{} did not start: {}",
                    role(i),
                    line.map_or("it exited".to_owned(), |l| format!("it printed {l:?}"))
                ),
                Err(_) => bail!("the relays did not start within {STARTUP_TIMEOUT:?}"),
            }
        }
        Ok((relays, warnings))
    }

    fn pids(&self) -> Vec<u32> {
        self.children.iter().map(|(_, c)| c.id()).collect()
    }

    /// The relays that have exited, with their status (to explain a broken ring).
    fn exited(&mut self) -> Vec<String> {
        self.children
            .iter_mut()
            .filter_map(|(name, c)| {
                let status = c.try_wait().ok()??;
                Some(format!("{name} exited ({status})"))
            })
            .collect()
    }

    /// SIGTERMs every relay, waits for each to exit (SIGKILL after
    /// [`STOP_TIMEOUT`]). Error if any did not exit with status 0.
    fn stop(&mut self) -> anyhow::Result<()> {
        for (_, c) in &self.children {
            if let Ok(pid) = i32::try_from(c.id()) {
                let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), Signal::SIGTERM);
            }
        }
        let deadline = Instant::now() + STOP_TIMEOUT;
        let mut bad = Vec::new();
        for (name, mut c) in self.children.drain(..) {
            let status = loop {
                match c.try_wait() {
                    Ok(Some(s)) => break Some(s),
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(5));
                    }
                    _ => {
                        let _ = c.kill();
                        let _ = c.wait();
                        break None;
                    }
                }
            };
            match status {
                Some(s) if s.success() => {}
                Some(s) => bad.push(format!("{name} exited ({s})")),
                None => bad.push(format!(
                    "{name} did not stop within {STOP_TIMEOUT:?}: killed"
                )),
            }
        }
        if bad.is_empty() {
            Ok(())
        } else {
            bail!("{}", bad.join("; "))
        }
    }
}

impl Drop for Relays {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

// ---------------------------------------------------------------------------
// Clock

/// The result of one ring run (`--json`).
#[derive(Debug, Clone, Serialize)]
pub struct RingResult {
    pub procs: usize,
    pub topics: Vec<&'static str>,
    pub rate_hz: f64,
    pub duration_s: f64,
    /// Messages sent round and measured (rate × duration).
    pub iterations: u64,
    /// Round trips longer than one period.
    pub late: u64,
    /// Sensors[k] published → JointTargets[k] received by the clock, µs.
    pub round_trip_us: LatencyReport,
    /// How late the clock woke for each tick (before publishing), µs.
    pub tick_lag_us: LatencyReport,
    /// Real-time settings asked per process (empty without --rt).
    pub rt: BTreeMap<String, String>,
    /// Settings the system refused.
    pub warnings: Vec<String>,
    /// 1-minute load average before the run (the machine is shared).
    pub load_average: Option<f64>,
    pub instance: String,
    pub relay_pids: Vec<u32>,
}

/// Why the measuring loop ended early.
enum Ended {
    Done,
    Interrupted,
}

pub fn ring(args: RingArgs) -> anyhow::Result<ExitCode> {
    let topics = ring_topics(args.procs)?;
    if !(args.rate.is_finite() && args.rate > 0.0) {
        bail!("--rate: expected a finite number > 0, found {}", args.rate);
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        bail!(
            "--duration: expected a finite number > 0, found {}",
            args.duration
        );
    }
    let iterations = (args.rate * args.duration).round() as u64;
    if iterations == 0 {
        bail!("--rate × --duration is less than one message");
    }
    let instance = match &args.instance {
        Some(i) => i.clone(),
        None => InstanceName::new(&format!("ring-{}", std::process::id()))?,
    };
    let load = load_average();

    let bus = Bus::open(&instance, "ring-clock")?;
    let sensors = bus.publisher::<Sensors>()?;
    let targets = bus.subscriber::<JointTargets>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&targets])?;
    let (mut relays, mut warnings) = Relays::start(&instance, args.procs, args.rt)?;
    let relay_pids = relays.pids();
    let mut rt_asked = BTreeMap::new();
    if args.rt {
        rt_asked.insert("ring-clock".to_owned(), rt_spec(0).describe());
        for i in 1..args.procs {
            rt_asked.insert(role(i), rt_spec(i).describe());
        }
        warnings.extend(rt::apply(&rt_spec(0), std::process::id()));
        warnings.extend(rt::mlock_all());
    }
    for w in &warnings {
        tracing::warn!("{w}");
    }

    let period = Duration::from_secs_f64(1.0 / args.rate);
    let mut round_trip_ns = Vec::with_capacity(iterations as usize);
    let mut tick_lag_ns = Vec::with_capacity(iterations as usize);
    let mut msg = Sensors::default();
    // Cycle 0 is not measured: it connects the ring (each publisher connects
    // its subscribers on its first publish) and shows that it is closed.
    let ended = (|| -> anyhow::Result<Ended> {
        if round_trip(&sensors, &targets, &waiter, &mut msg, 0, STARTUP_TIMEOUT)?.is_none() {
            if bus.should_stop() {
                return Ok(Ended::Interrupted);
            }
            return Err(broken(&mut relays, 0, STARTUP_TIMEOUT));
        }
        let t0 = Instant::now() + period;
        for k in 1..=iterations {
            // Absolute deadlines, as the simulator: tick k at t0 + (k-1)·T.
            let due = t0 + period.mul_f64((k - 1) as f64);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            tick_lag_ns.push(Instant::now().saturating_duration_since(due).as_nanos() as u64);
            msg.header.t = (k - 1) as f64 / args.rate;
            match round_trip(&sensors, &targets, &waiter, &mut msg, k, REPLY_TIMEOUT)? {
                Some(ns) => round_trip_ns.push(ns),
                None if bus.should_stop() => return Ok(Ended::Interrupted),
                None => return Err(broken(&mut relays, k, REPLY_TIMEOUT)),
            }
        }
        Ok(Ended::Done)
    })();
    let stopped = relays.stop();
    drop(relays);
    match ended? {
        Ended::Done => stopped.context("stop the relays")?,
        Ended::Interrupted => {
            eprintln!("capstep bus-probe ring: interrupted");
            return Ok(ExitCode::from(INTERRUPTED));
        }
    }

    let late = round_trip_ns
        .iter()
        .filter(|&&ns| ns > period.as_nanos() as u64)
        .count() as u64;
    let result = RingResult {
        procs: args.procs,
        topics: topics.to_vec(),
        rate_hz: args.rate,
        duration_s: args.duration,
        iterations: round_trip_ns.len() as u64,
        late,
        round_trip_us: LatencyReport::from_ns(&round_trip_ns),
        tick_lag_us: LatencyReport::from_ns(&tick_lag_ns),
        rt: rt_asked,
        warnings,
        load_average: load,
        instance: instance.to_string(),
        relay_pids,
    };
    if args.json {
        println!("{}", serde_json::to_string(&result)?);
    } else {
        print_table(&result);
    }
    Ok(ExitCode::SUCCESS)
}

/// Sends cycle `k` round, as the simulator: stamp, publish Sensors[k], sleep
/// in the WaitSet until JointTargets[k] is there. The round trip in ns;
/// `None` on timeout or stop.
fn round_trip(
    sensors: &capstep_interfaces::bus::Publisher<Sensors>,
    targets: &Subscriber<JointTargets>,
    waiter: &Waiter<'_>,
    msg: &mut Sensors,
    k: u64,
    timeout: Duration,
) -> anyhow::Result<Option<u64>> {
    msg.header = Header {
        k,
        t: msg.header.t,
        stamp_ns: monotonic_ns(),
    };
    sensors.publish(msg)?;
    let deadline = Instant::now() + timeout;
    let mut got = None;
    let wake = waiter.wait_until(deadline, || {
        got = targets.take_cycle(k)?;
        Ok(got.is_some())
    })?;
    Ok(match (wake, got) {
        (Wake::Ready, Some(jt)) => Some(monotonic_ns().saturating_sub(jt.header.stamp_ns)),
        _ => None,
    })
}

/// The error of a ring whose cycle `k` did not come back within `timeout`.
fn broken(relays: &mut Relays, k: u64, timeout: Duration) -> anyhow::Error {
    let exited = relays.exited();
    let why = if exited.is_empty() {
        String::new()
    } else {
        format!(": {}", exited.join("; "))
    };
    anyhow::anyhow!("the ring broke: cycle {k} did not come back within {timeout:?}{why}")
}

fn print_table(r: &RingResult) {
    let us = |v: Option<f64>| v.map_or("-".to_owned(), |x| format!("{x:.1}"));
    let sched = if r.rt.is_empty() {
        "normal scheduling".to_owned()
    } else {
        "--rt".to_owned()
    };
    println!(
        "bus ring: {} processes ({} → clock), {} Hz, {} s, {sched}",
        r.procs,
        r.topics.join(" → "),
        r.rate_hz,
        r.duration_s
    );
    let rt = &r.round_trip_us;
    println!(
        "round trip (µs): p50 {}  p99 {}  p99.9 {}  max {}",
        us(rt.p50),
        us(rt.p99),
        us(rt.p999),
        us(rt.max)
    );
    println!(
        "{} iterations, {} late (> {:.0} µs)",
        r.iterations,
        r.late,
        1e6 / r.rate_hz
    );
    let t = &r.tick_lag_us;
    println!(
        "clock tick lag (µs): p50 {}  p99 {}  max {}",
        us(t.p50),
        us(t.p99),
        us(t.max)
    );
    for (name, spec) in &r.rt {
        println!("  {name}: {spec}");
    }
    if let Some(l) = r.load_average {
        println!("load average (1 min) before the run: {l:.2}");
    }
}

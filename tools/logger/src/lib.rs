//! `capstep node logger`: subscribes to every topic of an instance and writes
//! each message of every cycle to an MCAP file, with log time = sim time
//! (ROS 2 CDR, see [`ros2`]), plus the Foxglove topics (`/tf`, `/markers` at
//! the display rate, `/log`, `/robot_description`, see [`channels`]), and
//! with `--foxglove` serves all of them live ([`live`]).
//!
//! # Nothing dropped in lockstep
//! The bus gives every cycle topic a subscriber buffer of 512 samples
//! ([`capstep_interfaces::bus::TopicOptions::CYCLE`]): 2.56 s of cycles at
//! 200 Hz. The logger spends about 55 µs of CPU per cycle (8 CDR messages,
//! the display messages every 4th cycle, zstd; BENCHMARKS.md) while the
//! pipeline needs about 1.2 ms per lockstep cycle, and drains every
//! [`POLL_EVERY`], so the buffer only has to absorb hiccups (a chunk's
//! compression, the page cache); a logger more than 512 cycles behind would
//! lose the oldest samples
//! (safe overflow never blocks a publisher). Losses are not silent: every
//! topic's cycle numbers are checked for gaps and the gaps are reported as
//! `dropped`, in the file (`capstep.counts`) and on stdout at exit. The
//! launcher starts the logger and waits for its `ready` line before it
//! starts the simulator, so cycle 0 is logged too. On SIGINT/SIGTERM the
//! logger drains what its subscribers still hold, then finalizes the file.
//!
//! # A full disk
//! When a write fails because the file system is full (ENOSPC, or a disk
//! quota), the logger stops writing at once (the file ends after its last
//! complete chunk, unfinalized), prints its counts with `disk_full`, and
//! exits with [`capstep_interfaces::exit::LOG_DISK_FULL`] (3). Its LogAck
//! publisher goes with it, so a lockstep simulator no longer waits for it.

/// How often the logger drains its subscribers (it polls, so that no
/// publisher of the pipeline spends a wake-up on it): 10 cycles at 1 kHz,
/// well within the 512 buffered samples of a topic.
const POLL_EVERY: Duration = Duration::from_millis(10);

pub mod channels;
pub mod console;
pub mod exact;
pub mod foxglove;
pub mod leaves;
pub mod live;
pub mod meta;
pub mod record;
pub mod ros2;
pub mod schema;
pub mod writer;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::Context;
use capstep_interfaces::bus::{Bus, InstanceName, DEFAULT_INSTANCE};
use capstep_interfaces::exit;
use capstep_interfaces::{
    Command, CommandRequest, GroundTruth, JointTargets, LogAck, MotionState, Push, PushRequest,
    Sensors, State, StepPlan,
};
use capstep_model::robot::Robot;
use serde::{Deserialize, Serialize};

use meta::RunFacts;
use record::Recorder;
use writer::LogWriter;

/// The logger's parameters (`[process.logger.params]` of the launch file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoggerParams {
    /// Rate of the display topics `/tf` and `/markers`, Hz (at most the
    /// control rate: every n-th cycle, n = round(control_hz / display_hz)).
    /// The control topics are recorded every cycle.
    pub display_hz: f64,
}

impl Default for LoggerParams {
    fn default() -> Self {
        Self { display_hz: 50.0 }
    }
}

impl LoggerParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.display_hz.is_finite() && self.display_hz > 0.0) {
            return Err(format!(
                "key 'display_hz': expected a finite rate > 0 Hz, found {}",
                self.display_hz
            ));
        }
        Ok(())
    }

    /// Every how many cycles a display message is made at `control_hz`.
    pub fn display_every(&self, control_hz: f64) -> u64 {
        let n = (control_hz / self.display_hz).round();
        if n.is_finite() && n >= 1.0 {
            n as u64
        } else {
            1
        }
    }
}

/// Command line of `capstep node logger`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Bus instance (service-name prefix).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE.mcap", required_unless_present = "foxglove")]
    pub log: Option<PathBuf>,
    /// The robot description (URDF) of the run; the builtin robot without it.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// The robot config completing `--robot`; attached to the log as
    /// `robot.toml` beside `robot.urdf`.
    #[arg(long, requires = "robot")]
    pub robot_config: Option<PathBuf>,
    /// Serve every topic live over the Foxglove WebSocket protocol on HOST:PORT.
    #[arg(long, value_name = "HOST:PORT")]
    pub foxglove: Option<String>,
    /// The logger's parameters as JSON (`display_hz`).
    #[arg(long, value_name = "JSON")]
    pub params_json: Option<String>,
    /// Read the processes' console output from stdin (JSON lines from the
    /// launcher) and record it as `foxglove.Log` on `/log`.
    #[arg(long)]
    pub console_stdin: bool,
    /// The launch file of the run (recorded, and each layer's params taken
    /// from it); `<embedded>/launch.toml` names the built-in one.
    #[arg(long, value_name = "FILE")]
    pub launch_file: Option<PathBuf>,
    /// The scenario file of the run (recorded).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// A layer's parameters as run, `LAYER=JSON` (estimator, balance, motion,
    /// simulator); overrides the launch file's. Repeatable.
    #[arg(long = "params", value_name = "LAYER=JSON", value_parser = meta::parse_layer_params)]
    pub params: Vec<(String, String)>,
    /// Control rate of the run, Hz (recorded; replay --verify motion uses it).
    #[arg(long, default_value_t = 100.0)]
    pub control_hz: f64,
    /// Physics rate of the run, Hz (recorded).
    #[arg(long, default_value_t = 1000.0)]
    pub physics_hz: f64,
    /// The run is in lockstep (recorded).
    #[arg(long, conflicts_with = "realtime")]
    pub lockstep: bool,
    /// The run is in realtime (recorded).
    #[arg(long)]
    pub realtime: bool,
    /// Gravity for the capture-point marker, m/s².
    #[arg(long, default_value_t = 9.81)]
    pub gravity: f64,
    /// Testing: sleep this long after every drain, ms (a logger that falls
    /// behind, to show that lockstep waits for it).
    #[arg(long, default_value_t = 0, hide = true)]
    pub test_delay_ms: u64,
}

/// One cycle's messages the viewer topics are made of.
#[derive(Default)]
struct Partial {
    sensors: Option<Sensors>,
    truth: Option<GroundTruth>,
    plan: Option<StepPlan>,
    tf_done: bool,
}

/// Builds `/tf` as soon as Sensors[k] and GroundTruth[k] are in, `/markers`
/// once StepPlan[k] is in too, or without the plan once a later cycle's
/// ground truth shows it is not coming; for every `every`-th cycle only
/// (the display rate).
struct Viewer {
    robot: Robot,
    gravity: f64,
    every: u64,
    pending: BTreeMap<u64, Partial>,
    /// Newest cycle whose Sensors were drained: Sensors[k] older than it that
    /// never came are lost (one queue, in cycle order), not late.
    newest_sensors: Option<u64>,
    newest_truth: Option<u64>,
}

impl Viewer {
    /// The cycle's entry, if it is displayed.
    fn at(&mut self, k: u64) -> Option<&mut Partial> {
        k.is_multiple_of(self.every)
            .then(|| self.pending.entry(k).or_default())
    }

    fn update(&mut self, rec: &mut Recorder, flush_all: bool) -> anyhow::Result<()> {
        let newest_truth = self.newest_truth;
        let mut done = Vec::new();
        for (k, p) in self.pending.iter_mut() {
            let Some(truth) = p.truth else { continue };
            if !p.tf_done {
                if let Some(s) = &p.sensors {
                    let (v, left_out) = foxglove::frame_transforms(&self.robot, s, &truth);
                    rec.foxglove(foxglove::TF_TOPIC, Some(*k), truth.header.t, &v, left_out)?;
                    p.tf_done = true;
                }
            }
            let later = newest_truth.is_some_and(|n| n > *k + 1);
            // Sensors[k] may still be on its way (the logger drained the
            // sensors before the simulator published them, then the truth
            // and the plan after): /tf waits for it.
            let tf_settled = p.tf_done || flush_all || self.newest_sensors.is_some_and(|n| n > *k);
            if tf_settled && (p.plan.is_some() || later || flush_all) {
                let (v, left_out) = foxglove::scene_update(
                    &truth,
                    p.plan.as_ref(),
                    self.robot.foot(),
                    self.gravity,
                );
                rec.foxglove(
                    foxglove::MARKERS_TOPIC,
                    Some(*k),
                    truth.header.t,
                    &v,
                    left_out,
                )?;
                done.push(*k);
            }
        }
        for k in done {
            self.pending.remove(&k);
        }
        // Cycles whose ground truth never came (logger started late).
        while self.pending.len() > 64 {
            self.pending.pop_first();
        }
        Ok(())
    }
}

/// Runs the logger until SIGINT/SIGTERM or a full disk; prints the counts as
/// one JSON line `{"log": {...}}` on stdout at exit. The exit code: 0, or
/// [`exit::LOG_DISK_FULL`].
pub fn run(args: Args, read_launch: meta::LaunchReader) -> anyhow::Result<ExitCode> {
    let params: LoggerParams = match &args.params_json {
        Some(j) => serde_json::from_str(j).context("--params-json")?,
        None => LoggerParams::default(),
    };
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("--params-json: {e}"))?;
    let mut facts = RunFacts {
        instance: args.instance.clone(),
        mode: if args.realtime {
            "realtime"
        } else if args.lockstep {
            "lockstep"
        } else {
            "unknown"
        }
        .to_owned(),
        control_hz: args.control_hz,
        physics_hz: args.physics_hz,
        display_hz: params.display_hz,
        ..RunFacts::default()
    };
    facts.params.extend(args.params.iter().cloned());
    facts.load_files(
        args.launch_file.as_deref(),
        args.scenario.as_deref(),
        read_launch,
    )?;
    let instance = InstanceName::new(&args.instance)?;
    let bus = Bus::open(&instance, "logger")?;
    // Every topic is polled every POLL_EVERY: no publisher of the pipeline
    // sends the logger a wake-up.
    let sensors = bus.polled_subscriber::<Sensors>()?;
    let command = bus.polled_subscriber::<Command>()?;
    let push = bus.polled_subscriber::<Push>()?;
    let truth = bus.polled_subscriber::<GroundTruth>()?;
    let state = bus.polled_subscriber::<State>()?;
    let plan = bus.polled_subscriber::<StepPlan>()?;
    let targets = bus.polled_subscriber::<JointTargets>()?;
    let motion = bus.polled_subscriber::<MotionState>()?;
    let cmd_req = bus.polled_subscriber::<CommandRequest>()?;
    let push_req = bus.polled_subscriber::<PushRequest>()?;
    // Restarts and swaps, as the launcher saw them: they mark the gaps.
    let events = bus.polled_subscriber::<capstep_interfaces::ProcessEvent>()?;
    let specs = channels::all()?;
    let config_text = args
        .robot_config
        .as_ref()
        .map(|p| {
            std::fs::read_to_string(p).with_context(|| format!("--robot-config {}", p.display()))
        })
        .transpose()?;
    let (robot, urdf_text) = match &args.robot {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("--robot {}", p.display()))?;
            let origin = args.robot_config.as_deref().unwrap_or(p).display();
            let config = capstep_model::robot::RobotConfig::from_text(
                &origin.to_string(),
                config_text.as_deref(),
            )
            .context("--robot-config")?;
            let r = Robot::from_urdf_str_with(&text, &p.display().to_string(), &config)
                .context("--robot")?;
            (r, text)
        }
        None => (
            Robot::builtin(),
            capstep_model::robot::DEFAULT_URDF.to_owned(),
        ),
    };
    let file = match &args.log {
        Some(p) => match LogWriter::create_for(
            p,
            &facts.records(),
            &specs,
            &urdf_text,
            config_text.as_deref(),
        ) {
            Ok(w) => Some(w),
            Err(e) if writer::is_disk_full(&e) => {
                eprintln!("capstep: error: {e:#}");
                return Ok(ExitCode::from(exit::LOG_DISK_FULL));
            }
            Err(e) => return Err(e),
        },
        None => None,
    };
    let urdf = channels::robot_description_of(&urdf_text);
    let live = match &args.foxglove {
        Some(addr) => Some(live::Live::start(addr, &specs, urdf.clone())?),
        None => None,
    };
    let live_port = live.as_ref().map(live::Live::port);
    let mut rec = Recorder::new(file, live, &specs)?;
    let every = params.display_every(args.control_hz);
    for t in [foxglove::TF_TOPIC, foxglove::MARKERS_TOPIC] {
        rec.set_every(t, every);
    }
    rec.raw(channels::ROBOT_DESCRIPTION_TOPIC, &urdf)?;
    let console = if args.console_stdin {
        Some(console::read_stdin().context("read the console from stdin")?)
    } else {
        None
    };
    let mut viewer = Viewer {
        robot,
        gravity: args.gravity,
        every,
        pending: BTreeMap::new(),
        newest_sensors: None,
        newest_truth: None,
    };
    // Before `ready`: the simulator, started after it, finds it at once.
    let ack = bus.publisher::<LogAck>()?;
    println!("ready");
    tracing::info!(
        instance = %instance.as_str(),
        log = %args.log.as_ref().map_or("-".into(), |p| p.display().to_string()),
        foxglove = %args.foxglove.as_deref().unwrap_or("-"),
        port = live_port.unwrap_or(0),
        "logger ready"
    );

    let mut recorded: Option<u64> = None;
    let mut acked: Option<u64> = None;
    // Returns the last cycle whose MotionState (its last message) was drained.
    let mut drain = |rec: &mut Recorder, flush_all: bool| -> anyhow::Result<Option<u64>> {
        let mut last = None;
        // Cycle order; each subscriber drained completely.
        while let Some(m) = sensors.try_recv()? {
            rec.cycle(&m)?;
            viewer.newest_sensors = viewer.newest_sensors.max(Some(m.header.k));
            if let Some(p) = viewer.at(m.header.k) {
                p.sensors = Some(m);
            }
        }
        while let Some(m) = command.try_recv()? {
            rec.cycle(&m)?;
        }
        while let Some(m) = push.try_recv()? {
            rec.cycle(&m)?;
        }
        while let Some(m) = truth.try_recv()? {
            rec.cycle(&m)?;
            viewer.newest_truth = viewer.newest_truth.max(Some(m.header.k));
            if let Some(p) = viewer.at(m.header.k) {
                p.truth = Some(m);
            }
        }
        while let Some(m) = state.try_recv()? {
            rec.cycle(&m)?;
        }
        while let Some(m) = plan.try_recv()? {
            rec.cycle(&m)?;
            if let Some(p) = viewer.at(m.header.k) {
                p.plan = Some(m);
            }
        }
        while let Some(m) = targets.try_recv()? {
            rec.cycle(&m)?;
        }
        while let Some(m) = motion.try_recv()? {
            rec.cycle(&m)?;
            // MotionState[k] is the last message of cycle k.
            last = last.max(Some(m.header.k));
        }
        while let Some(m) = cmd_req.try_recv()? {
            rec.request(&m)?;
        }
        while let Some(m) = push_req.try_recv()? {
            rec.request(&m)?;
        }
        while let Some(m) = events.try_recv()? {
            tracing::info!(process = %m.process_name(), kind = m.kind, k = m.header.k, pid = m.pid, "process event");
            rec.request(&m)?;
        }
        viewer.update(rec, flush_all)?;
        if let Some((lines, _)) = &console {
            let stamp = foxglove::stamp(rec.sim_time());
            while let Ok(line) = lines.try_recv() {
                let log = console::to_log(&line, stamp);
                rec.foxglove(channels::LOG_TOPIC, None, rec.sim_time(), &log, false)?;
            }
        }
        Ok(last)
    };

    loop {
        recorded = recorded.max(drain(&mut rec, false)?);
        if rec.disk_full().is_some() {
            break;
        }
        if args.test_delay_ms > 0 {
            std::thread::sleep(Duration::from_millis(args.test_delay_ms));
        }
        if recorded > acked {
            acked = recorded;
            ack.publish(&LogAck {
                k: recorded.unwrap_or(0),
            })?;
        }
        rec.tick()?;
        if bus.should_stop() || rec.disk_full().is_some() {
            break;
        }
        std::thread::sleep(POLL_EVERY);
        if bus.should_stop() {
            break;
        }
    }
    // What the subscribers still hold belongs to the run (unless nothing
    // more can be written).
    if rec.disk_full().is_none() {
        drain(&mut rec, true)?;
    }
    let stats = rec.stats().clone();
    let counts = rec.finish().context("finalize the log")?;
    for (topic, s) in &stats {
        if s.dropped > 0 {
            tracing::warn!(topic = %topic, dropped = s.dropped, "log is incomplete");
        }
        if s.nonfinite > 0 {
            tracing::warn!(topic = %topic, messages = s.nonfinite, "messages with NaN or ±∞ (logged exactly)");
        }
    }
    if let Some((_, dropped)) = &console {
        let n = dropped.load(Ordering::Relaxed);
        if n > 0 {
            tracing::warn!(lines = n, "console lines not recorded (queue full)");
        }
    }
    tracing::info!(
        path = %counts.path,
        cycles = counts.cycles,
        messages = counts.messages,
        dropped = counts.dropped,
        "log written"
    );
    println!("{}", serde_json::json!({ "log": counts }));
    Ok(match counts.disk_full {
        Some(_) => ExitCode::from(exit::LOG_DISK_FULL),
        None => ExitCode::SUCCESS,
    })
}

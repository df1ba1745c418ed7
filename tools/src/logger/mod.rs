//! `capstep node logger`: subscribes to every topic of an instance and writes
//! each message of every cycle to an MCAP file, with log time = sim time,
//! plus the Foxglove viewer topics (`/tf`, `/markers`).
//!
//! # Nothing dropped in lockstep
//! The bus gives every cycle topic a subscriber buffer of 512 samples
//! ([`capstep_interfaces::bus::TopicOptions::CYCLE`]): 5.12 s of cycles at
//! 100 Hz. The logger spends about 0.3 ms of CPU per cycle (10 messages, 2
//! viewer messages, wake-ups and zstd; measured: 0.57 s for the 2001 cycles
//! of a 20 s lockstep run) while the pipeline needs about 2 ms per lockstep
//! cycle, so the buffer only has to absorb hiccups (a chunk's compression,
//! the page cache); a logger more than 512 cycles behind would lose the
//! oldest samples
//! (safe overflow never blocks a publisher). Losses are not silent: every
//! topic's cycle numbers are checked for gaps and the gaps are reported as
//! `dropped`, in the file (`capstep.counts`) and on stdout at exit. The
//! launcher starts the logger and waits for its `ready` line before it
//! starts the simulator, so cycle 0 is logged too. On SIGINT/SIGTERM the
//! logger drains what its subscribers still hold, then finalizes the file.

/// Longest sleep between drains when no MotionState arrives: well within the
/// 512 buffered samples of a topic even at 1 kHz.
const POLL_EVERY: Duration = Duration::from_millis(50);

pub mod exact;
pub mod foxglove;
pub mod meta;
pub mod schema;
pub mod writer;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use capstep_interfaces::bus::{Bus, InstanceName, Wake, DEFAULT_INSTANCE};
use capstep_interfaces::{
    Command, CommandRequest, GroundTruth, JointTargets, LogAck, MotionState, Push, PushRequest,
    Sensors, State, StepPlan,
};
use capstep_model::robot::Robot;

use meta::RunFacts;
use writer::LogWriter;

/// Command line of `capstep node logger`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Bus instance (service-name prefix).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE.mcap")]
    pub log: PathBuf,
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
/// ground truth shows it is not coming.
struct Viewer {
    robot: Robot,
    gravity: f64,
    pending: BTreeMap<u64, Partial>,
    /// Newest cycle whose Sensors were drained: Sensors[k] older than it that
    /// never came are lost (one queue, in cycle order), not late.
    newest_sensors: Option<u64>,
}

impl Viewer {
    fn update(&mut self, log: &mut LogWriter, flush_all: bool) -> anyhow::Result<()> {
        let newest_truth = self
            .pending
            .iter()
            .rev()
            .find(|(_, p)| p.truth.is_some())
            .map(|(k, _)| *k);
        let mut done = Vec::new();
        for (k, p) in self.pending.iter_mut() {
            let Some(truth) = p.truth else { continue };
            if !p.tf_done {
                if let Some(s) = &p.sensors {
                    let v = foxglove::frame_transforms(&self.robot, s, &truth);
                    log.viewer(foxglove::TF_TOPIC, *k, truth.header.t, &v)?;
                    p.tf_done = true;
                }
            }
            let later = newest_truth.is_some_and(|n| n > *k + 1);
            // Sensors[k] may still be on its way (the logger drained the
            // sensors before the simulator published them, then the truth
            // and the plan after): /tf waits for it.
            let tf_settled = p.tf_done || flush_all || self.newest_sensors.is_some_and(|n| n > *k);
            if tf_settled && (p.plan.is_some() || later || flush_all) {
                let v = foxglove::scene_update(
                    &truth,
                    p.plan.as_ref(),
                    self.robot.foot(),
                    self.gravity,
                );
                log.viewer(foxglove::MARKERS_TOPIC, *k, truth.header.t, &v)?;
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

/// Runs the logger until SIGINT/SIGTERM; prints the counts as one JSON line
/// `{"log": {...}}` on stdout at exit.
pub fn run(args: Args) -> anyhow::Result<()> {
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
        ..RunFacts::default()
    };
    facts.params.extend(args.params.iter().cloned());
    facts.load_files(args.launch_file.as_deref(), args.scenario.as_deref())?;
    let instance = InstanceName::new(&args.instance)?;
    let bus = Bus::open(&instance, "logger")?;
    // The logger wakes once per cycle, on MotionState (the cycle's last
    // message), and drains every topic; the others are polled, so that the
    // pipeline's publishers do not wake it ten times a cycle.
    let sensors = bus.polled_subscriber::<Sensors>()?;
    let command = bus.polled_subscriber::<Command>()?;
    let push = bus.polled_subscriber::<Push>()?;
    let truth = bus.polled_subscriber::<GroundTruth>()?;
    let state = bus.polled_subscriber::<State>()?;
    let plan = bus.polled_subscriber::<StepPlan>()?;
    let targets = bus.polled_subscriber::<JointTargets>()?;
    let motion = bus.subscriber::<MotionState>()?;
    let cmd_req = bus.polled_subscriber::<CommandRequest>()?;
    let push_req = bus.polled_subscriber::<PushRequest>()?;
    // Restarts and swaps, as the launcher saw them: they mark the gaps.
    let events = bus.polled_subscriber::<capstep_interfaces::ProcessEvent>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&motion])?;
    let mut log = LogWriter::create(&args.log, &facts.records())?;
    let mut viewer = Viewer {
        robot: Robot::builtin(),
        gravity: args.gravity,
        pending: BTreeMap::new(),
        newest_sensors: None,
    };
    println!("ready");
    tracing::info!(instance = %instance.as_str(), log = %args.log.display(), "logger ready");

    let ack = bus.publisher::<LogAck>()?;
    let mut recorded: Option<u64> = None;
    let mut acked: Option<u64> = None;
    // Returns the last cycle whose MotionState (its last message) was drained.
    let mut drain = |log: &mut LogWriter, flush_all: bool| -> anyhow::Result<Option<u64>> {
        let mut last = None;
        // Cycle order; each subscriber drained completely.
        while let Some(m) = sensors.try_recv()? {
            log.cycle(&m)?;
            viewer.newest_sensors = viewer.newest_sensors.max(Some(m.header.k));
            viewer.pending.entry(m.header.k).or_default().sensors = Some(m);
        }
        while let Some(m) = command.try_recv()? {
            log.cycle(&m)?;
        }
        while let Some(m) = push.try_recv()? {
            log.cycle(&m)?;
        }
        while let Some(m) = truth.try_recv()? {
            log.cycle(&m)?;
            viewer.pending.entry(m.header.k).or_default().truth = Some(m);
        }
        while let Some(m) = state.try_recv()? {
            log.cycle(&m)?;
        }
        while let Some(m) = plan.try_recv()? {
            log.cycle(&m)?;
            viewer.pending.entry(m.header.k).or_default().plan = Some(m);
        }
        while let Some(m) = targets.try_recv()? {
            log.cycle(&m)?;
        }
        while let Some(m) = motion.try_recv()? {
            log.cycle(&m)?;
            // MotionState[k] is the last message of cycle k.
            last = last.max(Some(m.header.k));
        }
        while let Some(m) = cmd_req.try_recv()? {
            log.request(&m)?;
        }
        while let Some(m) = push_req.try_recv()? {
            log.request(&m)?;
        }
        while let Some(m) = events.try_recv()? {
            tracing::info!(process = %m.process_name(), kind = m.kind, k = m.header.k, pid = m.pid, "process event");
            log.request(&m)?;
        }
        viewer.update(log, flush_all)?;
        Ok(last)
    };

    loop {
        recorded = recorded.max(drain(&mut log, false)?);
        if args.test_delay_ms > 0 {
            std::thread::sleep(Duration::from_millis(args.test_delay_ms));
        }
        if recorded > acked {
            acked = recorded;
            ack.publish(&LogAck {
                k: recorded.unwrap_or(0),
            })?;
        }
        log.flush_if_due()?;
        if bus.should_stop() {
            break;
        }
        // Without MotionState (no motion process, or one that does not
        // publish it) the timeout drains the buffers in time.
        let timeout = log
            .until_flush()
            .min(POLL_EVERY)
            .max(Duration::from_millis(1));
        if waiter.wait(timeout)? == Wake::Stop {
            break;
        }
    }
    // What the subscribers still hold belongs to the run.
    drain(&mut log, true)?;
    let stats = log.stats().clone();
    let counts = log.finish().context("finalize the log")?;
    for (topic, s) in &stats {
        if s.dropped > 0 {
            tracing::warn!(topic = %topic, dropped = s.dropped, "log is incomplete");
        }
        if s.nonfinite > 0 {
            tracing::warn!(topic = %topic, messages = s.nonfinite, "messages with NaN or ±∞ (logged exactly)");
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
    Ok(())
}

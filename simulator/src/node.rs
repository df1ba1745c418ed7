//! `capstep node simulator`: the process shell around [`Sim`]. It owns the
//! clock of the pipeline: every cycle k it publishes Sensors[k], Command[k],
//! Push[k] and GroundTruth[k], then applies JointTargets[k] for one control
//! period.
//!
//! - **Lockstep** (default): steps only when JointTargets[k] has arrived;
//!   gives up with an error after `--target-timeout` seconds.
//! - **Realtime**: paces to the wall clock with absolute deadlines
//!   t₀ + k·T; targets missing at the deadline are a counted missed deadline
//!   and the joints hold their last targets.
//! - **Hold** (`--hold`): runs alone, the joints held at the standing pose.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use capstep_interfaces::bus::{Bus, BusError, InstanceName, Publisher, Subscriber, Waiter, Wake};
use capstep_interfaces::config::ConfigError;
use capstep_interfaces::scenario::Scenario;
use capstep_interfaces::{
    exit, Command, CommandRequest, GroundTruth, JointTargets, LogAck, MotionState, Push,
    PushRequest, Sensors, State, StepPlan, LOG_LAG,
};

use crate::estimate_error::EstimateError;
use crate::evaluate::Evaluator;
use crate::gait::GaitEvaluator;
use crate::logger_watch::{LoggerWatch, LOGGER_TIMEOUT};
use crate::record::Record;
use crate::report::{LatencyReport, PushReport, Report};
use crate::schedule::Schedule;
use crate::sim::default_standing;
use crate::{CycleInput, Observation, Sim, SimConfig, SimError};

/// Lockstep: longest wait for a State[k] or StepPlan[k] still being
/// delivered when JointTargets[k] arrived (a preempted publisher; it is
/// missing for good when its layer is stalled).
const GRADE_WAIT: Duration = Duration::from_millis(20);

/// Flags of `capstep node simulator`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Instance name: the bus prefix `capstep/<instance>/`.
    #[arg(long, default_value = capstep_interfaces::bus::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Physics rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub physics_hz: f64,
    /// Control rate, Hz (the control period must be a whole number of physics steps).
    #[arg(long, default_value_t = 100.0)]
    pub control_hz: f64,
    /// Step only when JointTargets[k] has arrived (the default).
    #[arg(long, conflicts_with = "realtime")]
    pub lockstep: bool,
    /// Pace to the wall clock; late targets are missed deadlines.
    #[arg(long)]
    pub realtime: bool,
    /// Scenario file (velocity commands, pushes).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Run length, s (overrides the scenario's; without either, run until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Write the run report (JSON) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Run alone with the joints held at the standing pose (no JointTargets needed).
    #[arg(long)]
    pub hold: bool,
    /// Seed of the sensor noise generator (overrides `noise.seed` of the params).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulator parameters as JSON ([`SimConfig`]: kp, kd, effort, solver_iterations,
    /// friction, gravity, fall_tilt, fall_height_fraction, noise, ...); the rates
    /// come from --physics-hz and --control-hz.
    #[arg(long)]
    pub params_json: Option<String>,
    /// Lockstep: give up when JointTargets[k] has not arrived within this many seconds.
    #[arg(long, default_value_t = 5.0)]
    pub target_timeout: f64,
    /// Lockstep: how long to wait for the first JointTargets (other processes starting), s.
    #[arg(long, default_value_t = 30.0)]
    pub startup_timeout: f64,
    /// End the run as soon as the robot has fallen.
    #[arg(long)]
    pub stop_on_fall: bool,
}

/// Why the simulator process failed.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("{0}")]
    Input(#[from] ConfigError),
    #[error("{0}")]
    Sim(#[from] SimError),
    #[error("{0}")]
    Bus(#[from] BusError),
    #[error("--{flag}: {message}")]
    Flag { flag: &'static str, message: String },
    #[error("lockstep: no JointTargets for cycle {k} within {timeout} s (is the motion process running?)")]
    TargetsTimeout { k: u64, timeout: f64 },
    #[error("cannot write the report {path}: {reason}")]
    Report { path: String, reason: String },
}

pub use capstep_interfaces::bus::monotonic_ns;

fn seconds(flag: &'static str, v: f64) -> Result<Duration, NodeError> {
    Duration::try_from_secs_f64(v).map_err(|_| NodeError::Flag {
        flag,
        message: format!("expected a duration in seconds >= 0, got {v}"),
    })
}

/// Runs the simulator process; the exit code is 0, or 1 when the robot fell.
pub fn run(args: Args) -> Result<ExitCode, NodeError> {
    let setup = Setup::from_args(&args)?;
    let mut sim = Sim::new(setup.cfg, default_standing())?;
    let instance = InstanceName::new(&args.instance)?;
    let bus = Bus::open(&instance, "simulator")?;
    let ports = Ports::open(&bus)?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&ports.targets, &ports.log_ack])?;
    let mode = match (args.realtime, args.hold) {
        (false, false) => "lockstep",
        (true, false) => "realtime",
        (false, true) => "lockstep+hold",
        (true, true) => "realtime+hold",
    };
    let duration = setup.duration;
    tracing::info!(instance = %instance.as_str(), mode, duration, "simulator ready");

    let timing = Timing {
        realtime: args.realtime,
        hold: args.hold,
        stop_on_fall: args.stop_on_fall,
        duration,
        target_timeout: setup.target_timeout,
        startup_timeout: setup.startup_timeout,
        t0: Instant::now(),
    };
    let mut tally = Tally::default();
    // Whatever ends the loop, the report is written.
    let outcome = Driver {
        sim: &mut sim,
        schedule: Schedule::new(setup.scenario),
        tally: &mut tally,
        ports: &ports,
        waiter: &waiter,
        bus: &bus,
        timing: &timing,
    }
    .cycles();
    let stopped_by = match &outcome {
        Ok(why) => why,
        Err(NodeError::TargetsTimeout { .. }) => "timeout",
        Err(_) => "error",
    };
    let report = report(&args, &instance, mode, &sim, tally, timing.t0, stopped_by);
    tracing::info!(
        sim_time = report.sim_time,
        cycles = report.cycles,
        fell = report.fell,
        missed = report.missed_deadlines,
        stopped_by = %report.stopped_by,
        "simulator stopped"
    );
    if let Some(path) = &args.report {
        write_report(path, &report)?;
    }
    outcome?;
    Ok(ExitCode::from(if report.fell {
        exit::FAILED
    } else {
        exit::OK
    }))
}

/// What the flags resolve to.
struct Setup {
    scenario: Scenario,
    /// Run length, s.
    duration: f64,
    target_timeout: Duration,
    startup_timeout: Duration,
    cfg: SimConfig,
}

impl Setup {
    /// Loads the scenario and checks the flags, in the order of the flags.
    fn from_args(args: &Args) -> Result<Self, NodeError> {
        let scenario = match &args.scenario {
            Some(p) => Scenario::load(p)?,
            None => Scenario::standing(f64::INFINITY),
        };
        let duration = match args.duration {
            Some(d) if d.is_finite() && d > 0.0 => d,
            Some(d) => {
                return Err(NodeError::Flag {
                    flag: "duration",
                    message: format!("expected > 0 s, got {d}"),
                })
            }
            None => scenario.duration,
        };
        let target_timeout = seconds("target-timeout", args.target_timeout)?;
        let startup_timeout = seconds("startup-timeout", args.startup_timeout)?;
        let mut cfg: SimConfig = match &args.params_json {
            Some(j) => serde_json::from_str(j).map_err(|e| NodeError::Flag {
                flag: "params-json",
                message: e.to_string(),
            })?,
            None => SimConfig::default(),
        };
        cfg.physics_hz = args.physics_hz;
        cfg.control_hz = args.control_hz;
        if let Some(seed) = args.seed {
            cfg.noise.seed = seed;
        }
        Ok(Self {
            scenario,
            duration,
            target_timeout,
            startup_timeout,
            cfg,
        })
    }
}

/// The run report, from what the loop counted and the simulator's end state.
fn report(
    args: &Args,
    instance: &InstanceName,
    mode: &str,
    sim: &Sim,
    tally: Tally,
    t0: Instant,
    stopped_by: &str,
) -> Report {
    let wall = t0.elapsed().as_secs_f64();
    let evaluation = tally.eval.finish();
    let gait = tally.gait.finish(&evaluation, tally.fall_time);
    Report {
        instance: instance.as_str().to_owned(),
        mode: mode.to_owned(),
        scenario: args.scenario.as_ref().map(|p| p.display().to_string()),
        physics_hz: args.physics_hz,
        control_hz: args.control_hz,
        fell: tally.fall_time.is_some(),
        fall_time: tally.fall_time,
        sim_time: sim.time(),
        cycles: sim.k(),
        wall_time: wall,
        sim_speed: if wall > 0.0 { sim.time() / wall } else { 0.0 },
        step_time: tally.step_ns as f64 * 1e-9,
        missed_deadlines: tally.missed,
        missed_cycles: tally.missed_cycles.clone(),
        bad_targets: tally.bad_targets,
        trunk_drift: tally.drift,
        latency_us: LatencyReport::from_ns(&tally.latency_ns.to_vec()),
        pushes: sim
            .pushes()
            .iter()
            .zip(
                evaluation
                    .pushes
                    .iter()
                    .map(Some)
                    .chain(std::iter::repeat(None)),
            )
            .map(|(m, graded)| PushReport::graded(m, graded))
            .collect(),
        steps: evaluation.steps,
        footsteps: evaluation.footsteps,
        velocity: evaluation.velocity,
        estimator: tally.estimate.finish(),
        gait,
        flight: crate::report::FlightReport::of(&evaluation.flights),
        stopped_by: stopped_by.to_owned(),
        logger: tally.logger.report(),
    }
}

/// Writes `report` as pretty JSON.
fn write_report(path: &Path, report: &Report) -> Result<(), NodeError> {
    let error = |reason: String| NodeError::Report {
        path: path.display().to_string(),
        reason,
    };
    let json = serde_json::to_string_pretty(report).map_err(|e| error(e.to_string()))?;
    std::fs::write(path, json + "\n").map_err(|e| error(e.to_string()))
}

/// The simulator's bus ports.
struct Ports {
    sensors: Publisher<Sensors>,
    command: Publisher<Command>,
    push: Publisher<Push>,
    truth: Publisher<GroundTruth>,
    targets: Subscriber<JointTargets>,
    command_requests: Subscriber<CommandRequest>,
    push_requests: Subscriber<PushRequest>,
    /// The logger's progress: in lockstep, stay within LOG_LAG cycles of it.
    log_ack: Subscriber<LogAck>,
    /// The estimator's output, graded against the truth.
    state: Subscriber<State>,
    /// The balance layer's plan and the motion layer's state, for the gait.
    plan: Subscriber<StepPlan>,
    motion: Subscriber<MotionState>,
}

impl Ports {
    fn open(bus: &Bus) -> Result<Self, BusError> {
        Ok(Self {
            sensors: bus.publisher()?,
            command: bus.publisher()?,
            push: bus.publisher()?,
            truth: bus.publisher()?,
            targets: bus.subscriber()?,
            command_requests: bus.subscriber()?,
            push_requests: bus.subscriber()?,
            log_ack: bus.subscriber()?,
            state: bus.polled_subscriber()?,
            plan: bus.polled_subscriber()?,
            motion: bus.polled_subscriber()?,
        })
    }
}

/// How the loop is paced and when it ends.
struct Timing {
    realtime: bool,
    hold: bool,
    stop_on_fall: bool,
    /// Run length, s.
    duration: f64,
    target_timeout: Duration,
    startup_timeout: Duration,
    /// Wall-clock start: cycle k is due at t₀ + k·T (realtime).
    t0: Instant,
}

/// What the report counts.
#[derive(Default)]
struct Tally {
    pushes_applied: u32,
    /// One per cycle whose targets arrived: a [`Record`], which a push
    /// never copies (a `Vec` doubling in the loop stalled it).
    latency_ns: Record<u64>,
    missed: u64,
    missed_cycles: Vec<u64>,
    bad_targets: u64,
    fall_time: Option<f64>,
    /// Largest horizontal trunk distance from the start, m.
    drift: f64,
    /// Wall time in `Sim::step`, ns.
    step_ns: u64,
    /// Footsteps, velocity tracking and push recovery, from ground truth.
    eval: Evaluator,
    /// The logger's last acknowledged cycle.
    log_acked: u64,
    /// Whether the logger is still waited for.
    logger: LoggerWatch,
    /// Footsteps of `eval` already passed to the schedule.
    footsteps_seen: usize,
    /// The estimator's error, and when the last push was applied, s.
    estimate: EstimateError,
    /// How closely the robot walks its plan.
    gait: GaitEvaluator,
    last_push_at: Option<f64>,
}

/// Lockstep: while a logger is connected, wait before cycle `k` (at sim
/// time `t`) until it has recorded cycle `k − LOG_LAG`, so that it never
/// loses a sample; at most [`LOGGER_TIMEOUT`], after which (or once it has
/// exited) it is declared dead and not waited for again.
fn wait_for_logger(
    ports: &Ports,
    waiter: &Waiter<'_>,
    k: u64,
    t: f64,
    tally: &mut Tally,
) -> Result<(), NodeError> {
    if k < LOG_LAG || !tally.logger.waits() {
        return Ok(());
    }
    let need = k - LOG_LAG;
    let deadline = Instant::now() + LOGGER_TIMEOUT;
    let wake = waiter.wait_for_log_ack(&ports.log_ack, need, deadline, &mut tally.log_acked)?;
    if wake == Wake::Stop || tally.log_acked >= need {
        return Ok(());
    }
    let publishers = ports.log_ack.publisher_count();
    if let Some(r) = tally
        .logger
        .after_wait(k, t, need, tally.log_acked, publishers)
    {
        tracing::warn!(
            k,
            t,
            cause = ?r.cause,
            last_ack = r.last_ack,
            timeout_s = LOGGER_TIMEOUT.as_secs_f64(),
            "the logger is declared dead: the run goes on without waiting for it"
        );
    }
    Ok(())
}

/// Lockstep: waits at most `timeout` for JointTargets[k]. A motion process
/// restarted meanwhile (its predecessor died in cycle k) subscribed after
/// Sensors[k] was sent, and a publisher hands its last sample (history) to a
/// new subscriber only when it publishes or connects: so every 50 ms of
/// waiting, the cycle's publishers connect late subscribers.
fn recv_targets(
    ports: &Ports,
    waiter: &Waiter<'_>,
    k: u64,
    timeout: Duration,
) -> Result<Option<JointTargets>, NodeError> {
    let deadline = Instant::now() + timeout;
    loop {
        let slice = (deadline - Instant::now().min(deadline)).min(Duration::from_millis(50));
        if let Some(g) = waiter.recv_cycle(&ports.targets, k, slice)? {
            return Ok(Some(g));
        }
        if capstep_interfaces::bus::stop_requested() || Instant::now() >= deadline {
            return Ok(None);
        }
        ports.command.connect_late_subscribers()?;
        ports.push.connect_late_subscribers()?;
        ports.sensors.connect_late_subscribers()?;
    }
}

/// The cycle loop and what it works on.
struct Driver<'a, 'w> {
    sim: &'a mut Sim,
    schedule: Schedule,
    tally: &'a mut Tally,
    ports: &'a Ports,
    waiter: &'a Waiter<'w>,
    bus: &'a Bus,
    timing: &'a Timing,
}

impl Driver<'_, '_> {
    /// Runs cycles until the duration, a stop request or (with
    /// `stop_on_fall`) a fall; returns why it stopped.
    fn cycles(&mut self) -> Result<&'static str, NodeError> {
        let period = self.sim.period();
        let mut last = CycleInput {
            q: self.sim.standing(),
            ..Default::default()
        };
        let mut obs = self.sim.observe();
        let start = obs.truth.trunk_pos;
        loop {
            let k = self.sim.k();
            let t = self.sim.time();
            self.pace(k, t)?;
            self.take_requests(t)?;
            let (command, push) = self.publish(&mut obs, start, k, t, period)?;
            if let Some(why) = self.end(t, period) {
                return Ok(why);
            }
            let mut input = last;
            if !self.timing.hold {
                let got = match self.targets(k, t, period)? {
                    ControlFlow::Continue(got) => got,
                    ControlFlow::Break(why) => return Ok(why),
                };
                if let Some(jt) = got {
                    self.tally
                        .latency_ns
                        .push(monotonic_ns().saturating_sub(jt.header.stamp_ns));
                    input.q = jt.q;
                    input.qd = jt.qd;
                    input.tau = jt.tau;
                }
                self.grade(&obs, command.v, k, t, period);
            }
            input.push = push;
            obs = self.step(input, &mut last)?;
        }
    }

    /// Realtime: sleeps until cycle k is due. Lockstep: waits for the logger.
    fn pace(&mut self, k: u64, t: f64) -> Result<(), NodeError> {
        if self.timing.realtime {
            // Absolute deadlines: cycle k is published at t₀ + k·T, no drift.
            let due = self.timing.t0 + Duration::from_secs_f64(t);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        } else {
            wait_for_logger(self.ports, self.waiter, k, t, self.tally)?;
        }
        Ok(())
    }

    /// The push and velocity requests that arrived (`capstep push`, `cmd`).
    fn take_requests(&mut self, t: f64) -> Result<(), NodeError> {
        while let Some(r) = self.ports.push_requests.try_recv()? {
            self.schedule.request_push(r.impulse);
        }
        if let Some(r) = self.ports.command_requests.latest()? {
            self.schedule.request_command(t, r.v);
        }
        Ok(())
    }

    /// Publishes cycle k (Command, Push, GroundTruth, then Sensors) and
    /// tallies its truth; returns the command and the push applied.
    fn publish(
        &mut self,
        obs: &mut Observation,
        start: [f64; 3],
        k: u64,
        t: f64,
        period: f64,
    ) -> Result<(Command, Option<[f64; 3]>), NodeError> {
        let (ports, tally, schedule) = (self.ports, &mut *self.tally, &mut self.schedule);
        let heading = capstep_model::angle::yaw(&obs.truth.trunk_quat);
        let push = schedule.take_push(t, period, heading);
        if push.is_some() {
            tally.pushes_applied += 1;
            tally.last_push_at = Some(t);
        }
        obs.truth.header.stamp_ns = monotonic_ns();
        let header = obs.sensors.header;
        let command = Command {
            header,
            v: schedule.command(t),
        };
        let push_msg = Push {
            header,
            impulse: push.unwrap_or([0.0; 3]),
            active: push.is_some(),
            count: tally.pushes_applied,
        };
        // Command[k] and Push[k] before Sensors[k]: a layer woken by the
        // sensors (or by what follows from them) finds its cycle's command.
        ports.command.publish(&command)?;
        ports.push.publish(&push_msg)?;
        ports.truth.publish(&obs.truth)?;
        tally.eval.observe(&obs.truth, &command, &push_msg);
        // Touch-downs time the phase-triggered pushes.
        let seen = tally.eval.footsteps_so_far();
        for s in &seen[tally.footsteps_seen.min(seen.len())..] {
            schedule.touchdown(s.t, s.foot);
        }
        tally.footsteps_seen = seen.len();
        let p = obs.truth.trunk_pos;
        tally.drift = tally
            .drift
            .max(((p[0] - start[0]).powi(2) + (p[1] - start[1]).powi(2)).sqrt());
        if obs.truth.fallen && tally.fall_time.is_none() {
            tally.fall_time = Some(t);
            tracing::warn!(t, "the robot fell");
        }
        // Sensors[k] last, stamped as they leave: the latency runs from here
        // to JointTargets[k], and the bookkeeping above is not part of it.
        // Scenario sensor faults corrupt what is published, not the physics.
        let mut sensors = obs.sensors;
        sensors.header.stamp_ns = monotonic_ns();
        for f in schedule.scenario().sensor_faults.iter() {
            if f.active(k, period) {
                f.apply(&mut sensors);
            }
        }
        ports.sensors.publish(&sensors)?;
        Ok((command, push))
    }

    /// Why the run ends after publishing cycle k at time `t`, if it does.
    fn end(&self, t: f64, period: f64) -> Option<&'static str> {
        if self.bus.should_stop() {
            return Some("signal");
        }
        if t + 0.5 * period >= self.timing.duration {
            return Some("duration");
        }
        let graded = self.schedule.scenario().end_after_recovery;
        if (self.timing.stop_on_fall || graded.is_some()) && self.tally.fall_time.is_some() {
            return Some("fell");
        }
        if let Some(margin) = graded.filter(|_| self.schedule.pushes_done()) {
            let by = self.tally.eval.recovered_by();
            if by.is_some_and(|r| t + 0.5 * period >= r + margin) {
                return Some("recovered");
            }
        }
        None
    }

    /// JointTargets[k]: by the end of the cycle (realtime; missing ones are
    /// missed deadlines) or within the timeout (lockstep; missing ones end
    /// the run with an error). Break: the run ends.
    fn targets(
        &mut self,
        k: u64,
        t: f64,
        period: f64,
    ) -> Result<ControlFlow<&'static str, Option<JointTargets>>, NodeError> {
        if self.timing.realtime {
            let deadline = self.timing.t0 + Duration::from_secs_f64(t + period);
            let mut got = None;
            let wake = self.waiter.wait_until(deadline, || {
                got = self.ports.targets.take_cycle(k)?;
                Ok(got.is_some())
            })?;
            if wake == Wake::Stop {
                return Ok(ControlFlow::Break("signal"));
            }
            if got.is_none() {
                self.tally.missed += 1;
                if self.tally.missed_cycles.len() < crate::report::MISSED_LISTED {
                    self.tally.missed_cycles.push(k);
                }
            }
            return Ok(ControlFlow::Continue(got));
        }
        let timeout = if k == 0 {
            self.timing.startup_timeout
        } else {
            self.timing.target_timeout
        };
        match recv_targets(self.ports, self.waiter, k, timeout)? {
            Some(g) => Ok(ControlFlow::Continue(Some(g))),
            None if self.bus.should_stop() => Ok(ControlFlow::Break("signal")),
            None => Err(NodeError::TargetsTimeout {
                k,
                timeout: timeout.as_secs_f64(),
            }),
        }
    }

    /// Grades cycle k's estimate and gait against the truth `obs`.
    fn grade(&mut self, obs: &Observation, v: [f64; 3], k: u64, t: f64, period: f64) {
        // State[k] and StepPlan[k] came before JointTargets[k] (or not at
        // all). In lockstep, wait a little for one still being delivered
        // (Subscriber::take_cycle_sent), so that the report does not depend
        // on timing; in realtime the next cycle cannot wait.
        let until = Instant::now()
            + if self.timing.realtime {
                Duration::ZERO
            } else {
                GRADE_WAIT
            };
        let st = self.ports.state.take_cycle_sent(k, until).ok().flatten();
        let since = self.tally.last_push_at.map(|p| t - p);
        self.tally
            .estimate
            .observe(&obs.truth, st.as_ref(), since, period);
        let plan = self.ports.plan.take_cycle_sent(k, until).ok().flatten();
        // MotionState[k] was published before JointTargets[k].
        let motion = self.ports.motion.take_cycle(k).ok().flatten();
        self.tally
            .gait
            .observe(t, v, &obs.truth, plan.as_ref(), motion.as_ref());
    }

    /// One control period of physics; non-finite targets are rejected and
    /// the previous ones (`last`) held.
    fn step(&mut self, input: CycleInput, last: &mut CycleInput) -> Result<Observation, NodeError> {
        let t0 = Instant::now();
        let out = self.step_untimed(input, last);
        self.tally.step_ns += t0.elapsed().as_nanos() as u64;
        out
    }

    fn step_untimed(
        &mut self,
        input: CycleInput,
        last: &mut CycleInput,
    ) -> Result<Observation, NodeError> {
        match self.sim.step(&input) {
            Ok(o) => {
                *last = CycleInput {
                    push: None,
                    ..input
                };
                Ok(o)
            }
            Err(SimError::BadTargets(bad_k)) => {
                self.tally.bad_targets += 1;
                tracing::warn!(
                    k = bad_k,
                    "non-finite joint targets rejected; holding the previous ones"
                );
                Ok(self.sim.step(&CycleInput {
                    push: input.push,
                    ..*last
                })?)
            }
            Err(e) => Err(e.into()),
        }
    }
}

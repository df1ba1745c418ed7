//! `capstep node motion`: the process shell around [`MotionCore`]. Each cycle
//! it waits for Sensors[k] (which starts cycle k), takes Command[k], State[k]
//! and StepPlan[k], steps the core, and publishes MotionState[k] and
//! JointTargets[k]. A StepPlan that misses its deadline (balance missing or
//! late) is replaced by the in-process balance law: the paper's inner loop.
//! Without an estimator or a balance process on the bus (one died and is
//! being restarted) it does not wait for the plan at all. While both run it
//! sleeps on StepPlan[k] alone, which comes after Sensors[k]: one wake-up
//! per cycle ([`Motion::next_sensors`]).
//!
//! Takeover: `--takeover` joins a running motion process as its hot-swap
//! successor (see [`crate::handover`]); `--takeover-state JSON` restarts
//! from the last MotionState of a motion process that died, stepping the
//! cycles it missed in the inner loop first. `--standby PID` shadows the
//! running process PID like a successor but never asks to take over: it
//! publishes in PID's place from the cycle PID has died in (see
//! [`crate::standby`]). A standby polls and sleeps on the clock
//! ([`Motion::quiet`]) until it takes over.
//!
//! What the process does with a cycle's output is its [`Mode`]:
//!
//! ```text
//! Normal ──READY──▶ HandingOver ──ACTIVE at K──▶ exit
//!   ▲                   │
//!   └───successor gone──┘
//! Shadowing ──ACCEPT, at K──▶ Normal        (--takeover)
//! StandingBy ──outputs missing, PID dead──▶ Normal   (--standby PID)
//! ```

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use capstep_balance::controller::Balance;
use capstep_balance::params::Params as BalanceParams;
use capstep_interfaces::bus::monotonic_ns;
use capstep_interfaces::bus::node::{self, next_input};
use capstep_interfaces::bus::{
    poll_until, Bus, BusError, InstanceName, Publisher, Subscriber, WaitSet, Waiter, Wake,
    DEFAULT_INSTANCE,
};
use capstep_interfaces::config::params_from_json;
use capstep_interfaces::messages::{
    Command, Handover, JointTargets, LogAck, MotionState, Sensors, State, StepPlan, HANDOVER_ABORT,
    HANDOVER_ACCEPT, HANDOVER_ACTIVE, HANDOVER_FENCED,
};
use capstep_interfaces::scenario::DelayFaults;
use capstep_model::robot::Robot;

use crate::handover::{self, Answer, Release, Shadow, Successor};
use crate::standby;

mod peer;
mod quiet;
use crate::{MotionCore, MotionInput, MotionOutput, MotionParams};
use peer::{Running, Shadowing, StandingBy};
use quiet::sent_at;

/// Most missed cycles a restarted process steps through to catch up.
const MAX_CATCH_UP: u64 = 200;

/// Command line of `capstep node motion`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Bus instance (service-name prefix).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// Control rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub control_hz: f64,
    /// Motion parameters as JSON (the launch file's `[process.motion.params]`).
    #[arg(long)]
    pub params_json: Option<String>,
    /// Balance parameters as JSON, for the in-process inner loop.
    #[arg(long)]
    pub balance_params_json: Option<String>,
    /// The robot description (URDF); the builtin robot without it.
    #[arg(long)]
    pub robot: Option<std::path::PathBuf>,
    /// The robot config completing `--robot` (`capstep robot --config`).
    #[arg(long, requires = "robot")]
    pub robot_config: Option<std::path::PathBuf>,
    /// Hot-swap successor: initialize from the running motion process's
    /// MotionState, shadow it, and take over at a cycle boundary.
    #[arg(long)]
    pub takeover: bool,
    /// Restart from this MotionState (JSON; the last one a motion process
    /// that died published) instead of the standing pose.
    #[arg(long, value_name = "JSON", conflicts_with = "takeover")]
    pub takeover_state: Option<String>,
    /// Hot standby of the running motion process PID: shadow it, and
    /// publish in its place the cycle it has died in.
    #[arg(long, value_name = "PID", conflicts_with_all = ["takeover", "takeover_state"])]
    pub standby: Option<u32>,
    /// Realtime: wait for StepPlan[k] at most `--plan-deadline` control
    /// periods, then run the inner loop for cycle k.
    #[arg(long, conflicts_with = "lockstep")]
    pub realtime: bool,
    /// Lockstep (the default): wait for StepPlan[k] while a balance process
    /// is connected (at most `--lockstep-timeout` s); without one, run the
    /// inner loop at once.
    #[arg(long)]
    pub lockstep: bool,
    /// Realtime deadline for StepPlan[k], in control periods.
    #[arg(long, default_value_t = 0.5)]
    pub plan_deadline: f64,
    /// Lockstep: longest wait for StepPlan[k], s.
    #[arg(long, default_value_t = 2.0)]
    pub lockstep_timeout: f64,
}

/// Runs the motion process until stopped (SIGINT/SIGTERM).
pub fn run(args: Args) -> anyhow::Result<()> {
    let (params, balance) = check(&args)?;
    let dt = 1.0 / args.control_hz;
    let instance = InstanceName::new(&args.instance)?;
    let bus = Bus::open(&instance, "motion")?;
    // A standby sleeps on the clock: no publisher on the chain notifies it
    // (see [`Motion::quiet`]).
    let quiet = args.standby.is_some();
    let ports = Ports::open(&bus, quiet)?;
    let started = start(&args, &bus, params, balance, dt, quiet);
    if started.is_err() && capstep_interfaces::bus::stop_requested() {
        // Stopped (the run ended) before a MotionState came to join from.
        tracing::info!("stopped before joining the running motion process");
        return Ok(());
    }
    let Start {
        core,
        from,
        running,
    } = started?;
    let generation = core.generation();
    // The wait sets outlive every waiter: one for Handover, one for the
    // running process's MotionState (shadowing), one for Sensors and
    // StepPlan, one for StepPlan alone.
    let (hws, rws, ws) = (bus.waitset()?, bus.waitset()?, bus.waitset()?);
    let pws = bus.waitset()?;
    let handover_waiter = hws.waiter(&[&ports.handover_sub])?;
    let standby_wait = if args.realtime {
        standby::wait(dt, args.plan_deadline)
    } else {
        let t = Duration::from_secs_f64(args.lockstep_timeout);
        (t, t)
    };
    let mode = match (&running, args.standby) {
        (Some(running), None) => Mode::Shadowing(Shadowing {
            shadow: Shadow::default(),
            running,
            waiter: rws.waiter(&[&running.state])?,
        }),
        (Some(running), Some(pid)) => Mode::StandingBy(StandingBy {
            shadow: Shadow::default(),
            running,
            watch: standby::Watch::new(pid),
            generation: generation.saturating_sub(1),
            fence: args.realtime,
            poll: standby::poll(dt, args.realtime),
            wait: standby_wait,
        }),
        (None, _) => Mode::Normal,
    };
    let mut motion = Motion {
        ports: &ports,
        waiter: (!quiet)
            .then(|| ws.waiter(&[&ports.sensors, &ports.plan]))
            .transpose()?,
        plan_waiter: (!quiet).then(|| pws.waiter(&[&ports.plan])).transpose()?,
        wait_sets: (&ws, &pws),
        quiet: quiet.then(|| standby::poll(dt, args.realtime)),
        paced: args.realtime,
        handover_waiter,
        core,
        generation,
        open_loop: params.open_loop,
        plan_wait: Duration::from_secs_f64(if args.realtime {
            dt * args.plan_deadline
        } else {
            args.lockstep_timeout
        }),
        period: Duration::from_secs_f64(dt),
        v: [0.0; 3],
        late_plans: 0,
        nonfinite: 0,
        last_k: from,
        restarted_from: args.takeover_state.as_ref().and(from),
        sensors_sent: Instant::now(),
        last_stamp_ns: None,
        delay: DelayFaults::from_env().map_err(|e| anyhow::anyhow!(e))?,
    };
    tracing::info!(instance = %instance.as_str(), open_loop = params.open_loop, generation, "motion ready");
    motion.run(mode)
}

/// The flags and parameters, checked: the motion parameters and the
/// in-process balance law.
fn check(args: &Args) -> anyhow::Result<(MotionParams, Balance)> {
    if !(args.control_hz.is_finite() && args.control_hz > 0.0) {
        bail!(
            "--control-hz must be a finite number > 0, got {}",
            args.control_hz
        );
    }
    if !(args.plan_deadline.is_finite() && args.plan_deadline >= 0.0) {
        bail!("--plan-deadline must be a finite number >= 0");
    }
    if !(args.lockstep_timeout.is_finite() && args.lockstep_timeout >= 0.0) {
        bail!("--lockstep-timeout must be a finite number >= 0");
    }
    let params: MotionParams =
        params_from_json(args.params_json.as_deref()).context("--params-json")?;
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("motion params: {e}"))?;
    let balance_params: BalanceParams =
        params_from_json(args.balance_params_json.as_deref()).context("--balance-params-json")?;
    let balance =
        Balance::new(balance_params).map_err(|e| anyhow::anyhow!("balance params: {e}"))?;
    Ok((params, balance))
}

/// The motion process's own ports.
struct Ports {
    /// Polled while [`Motion::quiet`].
    sensors: Subscriber<Sensors>,
    // Polled, never waited on: their publishers need not wake this process.
    command: Subscriber<Command>,
    state: Subscriber<State>,
    /// Polled while [`Motion::quiet`].
    plan: Subscriber<StepPlan>,
    targets_pub: Publisher<JointTargets>,
    state_pub: Publisher<MotionState>,
    handover_sub: Subscriber<Handover>,
    handover_pub: Publisher<Handover>,
    log_ack: Subscriber<LogAck>,
}

impl Ports {
    /// `quiet`: Sensors and StepPlan polled ([`Motion::quiet`]).
    fn open(bus: &Bus, quiet: bool) -> Result<Self, BusError> {
        let sensors = bus.polled_subscriber()?;
        let plan = bus.polled_subscriber()?;
        if !quiet {
            sensors.make_wakeable()?;
            plan.make_wakeable()?;
        }
        Ok(Self {
            sensors,
            command: bus.polled_subscriber()?,
            state: bus.polled_subscriber()?,
            plan,
            targets_pub: bus.publisher()?,
            state_pub: bus.publisher()?,
            handover_sub: bus.subscriber()?,
            handover_pub: bus.publisher()?,
            log_ack: bus.polled_subscriber()?,
        })
    }
}

/// The core a process starts with.
struct Start {
    core: MotionCore,
    /// The cycle of the MotionState it starts from, if any.
    from: Option<u64>,
    /// `--takeover`: the running process's outputs.
    running: Option<Running>,
}

/// The standing pose, or `--takeover-state`, or the running process's
/// MotionState (`--takeover`).
fn start(
    args: &Args,
    bus: &Bus,
    params: MotionParams,
    balance: Balance,
    dt: f64,
    quiet: bool,
) -> anyhow::Result<Start> {
    let robot =
        Robot::from_args(args.robot.as_deref(), args.robot_config.as_deref()).context("--robot")?;
    let (s, running) = if let Some(json) = &args.takeover_state {
        let s: MotionState = serde_json::from_str(json).context("--takeover-state")?;
        tracing::info!(
            k = s.header.k,
            generation = s.generation + 1,
            "restarting from the last MotionState"
        );
        (s, None)
    } else if args.takeover || args.standby.is_some() {
        let (running, s) = Running::join(bus, quiet)?;
        tracing::info!(
            k = s.header.k,
            generation = s.generation + 1,
            standby_for = args.standby,
            "shadowing the running motion process"
        );
        (s, Some(running))
    } else {
        return Ok(Start {
            core: MotionCore::new(params, balance, dt, robot),
            from: None,
            running: None,
        });
    };
    Ok(Start {
        core: MotionCore::from_state(params, balance, dt, robot, &s),
        from: Some(s.header.k),
        running,
    })
}

/// What the process does with a cycle's output. Whether the cycle had its
/// StepPlan or ran the inner loop is decided per cycle, in every mode.
enum Mode<'a> {
    /// Publishes every cycle; a successor's READY is answered with ACCEPT
    /// (→ HandingOver).
    Normal,
    /// Publishes through cycle K − 1 of the accepted successor; at K waits
    /// for its ACTIVE and exits, or resumes (→ Normal) if it is gone.
    HandingOver(Release),
    /// A successor (`--takeover`): steps without publishing, in step with
    /// the running process, until it takes over at K (→ Normal).
    Shadowing(Shadowing<'a>),
    /// A standby (`--standby PID`): shadows like a successor; publishes a
    /// cycle whose outputs have not come once PID has died (→ Normal).
    StandingBy(StandingBy<'a>),
}

/// After a cycle: the mode of the next one, or the end of the process.
type Next<'a> = ControlFlow<(), Mode<'a>>;

/// The motion process: its core and what it keeps between cycles.
struct Motion<'a> {
    ports: &'a Ports,
    /// Woken by Sensors and StepPlan; `None` while quiet.
    waiter: Option<Waiter<'a>>,
    /// Woken by StepPlan alone (see [`Motion::next_sensors`]); `None` while
    /// quiet.
    plan_waiter: Option<Waiter<'a>>,
    /// The wait sets of the two, for a quiet standby that takes over.
    wait_sets: (&'a WaitSet, &'a WaitSet),
    /// A standby is quiet: it polls Sensors, StepPlan and the running
    /// process's outputs (and its death) every this long while it waits for
    /// one of them, and sleeps on the clock in between. So the chain's
    /// publishers do not notify it, which would wake the other CPU on the
    /// chain's critical path. It becomes wakeable when it takes over.
    quiet: Option<Duration>,
    /// Realtime: the cycles follow the clock, so a quiet standby looks for
    /// the next Sensors only from when they are due.
    paced: bool,
    /// Woken by Handover.
    handover_waiter: Waiter<'a>,
    core: MotionCore,
    generation: u64,
    open_loop: bool,
    /// Longest wait for StepPlan[k].
    plan_wait: Duration,
    /// The control period.
    period: Duration,
    /// The velocity command in force.
    v: [f64; 3],
    late_plans: u64,
    nonfinite: u64,
    /// The last cycle handled (or started from).
    last_k: Option<u64>,
    /// `--takeover-state`: the cycle of that MotionState.
    restarted_from: Option<u64>,
    /// When this cycle's Sensors were published ([`sent_at`]).
    sensors_sent: Instant,
    /// When the last Sensors were published (`header.stamp_ns`), if stamped.
    last_stamp_ns: Option<u64>,
    /// A scenario's `delay` faults of this process.
    delay: DelayFaults,
}

impl<'a> Motion<'a> {
    /// Runs cycles until a stop request or the end of a handover.
    fn run(&mut self, mut mode: Mode<'a>) -> anyhow::Result<()> {
        while let Some(s) = self.next_sensors()? {
            match self.cycle(mode, &s)? {
                ControlFlow::Continue(next) => mode = next,
                ControlFlow::Break(()) => break,
            }
        }
        Ok(())
    }

    /// The next cycle's Sensors. While an estimator and a balance process
    /// run, it sleeps on StepPlan alone until the plan's deadline: StepPlan[k]
    /// comes after Sensors[k], so a wake-up by Sensors[k] would be a second
    /// one per cycle, once the chain had run (the simulator notifies the
    /// estimator first). Without the plan by then, it sleeps on Sensors.
    fn next_sensors(&mut self) -> Result<Option<Sensors>, BusError> {
        let sensors = &self.ports.sensors;
        let (Some(waiter), Some(plan_waiter)) = (&self.waiter, &self.plan_waiter) else {
            return self.next_sensors_quiet();
        };
        if let Some(due_ns) = self.plan_due_ns() {
            sensors.clear_notifications()?;
            loop {
                if let Some(s) = sensors.try_recv()? {
                    return Ok(Some(s));
                }
                let now = monotonic_ns();
                if now >= due_ns {
                    break;
                }
                // Re-check the publishers every 10 ms (`plan_due_ns` checked
                // them before the first wait): one that dies does not notify.
                let slice = Duration::from_nanos(due_ns - now).min(Duration::from_millis(10));
                match plan_waiter.wait(slice)? {
                    Wake::Stop => return Ok(None),
                    Wake::Timeout if self.no_plan_coming() => break,
                    Wake::Timeout => {}
                    // The plan came before its Sensors landed here (the
                    // simulator was preempted while sending): wait for them.
                    Wake::Ready => match sensors.try_recv()? {
                        Some(s) => return Ok(Some(s)),
                        None => break,
                    },
                }
            }
        }
        next_input(waiter, sensors)
    }

    /// The deadline of the next cycle's StepPlan, as [`monotonic_ns`], when
    /// one is expected: the last Sensors' stamp, one period, and the plan's
    /// wait. `None` open loop, after a restart, or without estimator or
    /// balance.
    fn plan_due_ns(&self) -> Option<u64> {
        let stamp = self.last_stamp_ns?;
        let restarting = self.restarted_from.is_some() && self.last_k == self.restarted_from;
        if self.open_loop || restarting || self.no_plan_coming() {
            return None;
        }
        let wait = self.plan_wait.as_nanos() as u64;
        let period = self.period.as_nanos() as u64;
        Some(stamp.saturating_add(period).saturating_add(wait))
    }

    /// No balance or no estimator process: no plan will come.
    fn no_plan_coming(&self) -> bool {
        self.ports.plan.publisher_count() == 0 || self.ports.state.publisher_count() == 0
    }

    /// Cycle k: its inputs, the core's step, then what `mode` does with the
    /// output.
    fn cycle(&mut self, mode: Mode<'a>, s: &Sensors) -> anyhow::Result<Next<'a>> {
        let k = s.header.k;
        self.sensors_sent = sent_at(s);
        self.last_stamp_ns = (s.header.stamp_ns > 0).then_some(s.header.stamp_ns);
        // History and a successor's start can repeat a cycle already handled.
        if self.last_k.is_some_and(|l| k <= l) {
            return Ok(ControlFlow::Continue(mode));
        }
        let Some(input) = self.inputs(s)? else {
            return Ok(ControlFlow::Break(()));
        };
        if !matches!(mode, Mode::Shadowing(_) | Mode::StandingBy(_)) {
            self.catch_up(s);
        }
        self.last_k = Some(k);
        let out = self.step(&input);
        match mode {
            Mode::Normal => self.normal(k, &out),
            Mode::HandingOver(r) => self.handing_over(r, k, &out),
            Mode::Shadowing(sh) => self.shadowing(sh, k, &out),
            Mode::StandingBy(sb) => self.standing_by(sb, k, &out),
        }
    }

    /// Cycle k's inputs: the velocity command, StepPlan[k] if it comes in
    /// time, and State[k]. `None` on a stop request.
    fn inputs(&mut self, s: &Sensors) -> anyhow::Result<Option<MotionInput>> {
        let k = s.header.k;
        if let Some(c) = self.ports.command.take_cycle(k).ok().flatten() {
            self.v = c.v;
        }
        // The first cycle after a restart: its plan (if any) was published
        // before this process subscribed and will not come again.
        let first_after_restart =
            self.restarted_from.is_some() && self.last_k == self.restarted_from;
        if self.open_loop {
            return Ok(Some(MotionInput {
                header: s.header,
                plan: None,
                measured: None,
                v: self.v,
                foot_force: s.foot_force,
            }));
        }
        let deadline = if first_after_restart {
            Instant::now()
        } else {
            self.plan_deadline()
        };
        let (wake, plan) = self.wait_for_plan(k, deadline)?;
        if wake == Wake::Stop {
            return Ok(None);
        }
        // StepPlan[k] was made from State[k], so State[k] was sent: wait
        // for it to land (else the cycle's output would depend on timing).
        let state = &self.ports.state;
        let measured = match plan {
            Some(_) => state.take_cycle_sent(k, deadline),
            None => state.take_cycle(k),
        }
        .unwrap_or(None);
        Ok(Some(MotionInput {
            header: s.header,
            plan,
            measured,
            v: self.v,
            foot_force: s.foot_force,
        }))
    }

    /// StepPlan[k]'s deadline: `plan_wait` after Sensors[k] were published
    /// (or, unstamped, received): [`Motion::sensors_sent`].
    fn plan_deadline(&self) -> Instant {
        self.sensors_sent + self.plan_wait
    }

    /// Waits for StepPlan[k] until `deadline`.
    fn wait_for_plan(
        &self,
        k: u64,
        deadline: Instant,
    ) -> Result<(Wake, Option<StepPlan>), BusError> {
        let (plan, state) = (&self.ports.plan, &self.ports.state);
        let mut got = None;
        let wake = loop {
            // Re-check the publishers every 10 ms: one that dies does
            // not notify.
            let slice = deadline.min(Instant::now() + Duration::from_millis(10));
            let ready = || {
                // A cycle-ahead plan is kept for the next cycle: none for this one.
                got = plan.take_cycle(k).unwrap_or(None);
                // No balance or no estimator process: no plan will come.
                Ok(got.is_some() || plan.publisher_count() == 0 || state.publisher_count() == 0)
            };
            let w = match &self.waiter {
                Some(w) => w.wait_until(slice, ready)?,
                None => poll_until(slice, self.quiet.unwrap_or(self.period), ready)?,
            };
            if w != Wake::Timeout || Instant::now() >= deadline {
                break w;
            }
        };
        Ok((wake, got))
    }

    /// A restart from a stale MotionState: steps the missed cycles in the
    /// inner loop so that the gait's phase keeps up with the robot.
    fn catch_up(&mut self, s: &Sensors) {
        let Some(from) = self.last_k else { return };
        let k = s.header.k;
        let missed = k.saturating_sub(from + 1).min(MAX_CATCH_UP);
        if missed > 0 {
            tracing::warn!(k, missed, "catching up on missed cycles in the inner loop");
        }
        for _ in 0..missed {
            self.core.step(&MotionInput {
                header: s.header,
                plan: None,
                measured: None,
                v: self.v,
                foot_force: s.foot_force,
            });
        }
    }

    /// Steps the core: without StepPlan[k] (and not open loop), the inner
    /// loop.
    fn step(&mut self, input: &MotionInput) -> MotionOutput {
        let k = input.header.k;
        let late = !self.open_loop && input.plan.is_none();
        if crate::guard::screen(input).1.any() {
            self.nonfinite += 1;
            if self.nonfinite.is_power_of_two() {
                tracing::warn!(
                    k,
                    nonfinite = self.nonfinite,
                    "NaN or infinite input removed (held, inner loop)"
                );
            }
        }
        let out = self.core.step(input);
        if late {
            self.late_plans += 1;
            if self.late_plans.is_power_of_two() {
                tracing::warn!(
                    k,
                    late_plans = self.late_plans,
                    "no StepPlan in time: inner loop"
                );
            }
        }
        out
    }

    /// Normal: publishes; a successor's READY → HandingOver.
    fn normal(&mut self, k: u64, out: &MotionOutput) -> anyhow::Result<Next<'a>> {
        let next = match handover::poll_ready(&self.ports.handover_sub, self.generation + 1) {
            Some(ready) => Mode::HandingOver(self.accept(k, &ready)?),
            None => Mode::Normal,
        };
        self.publish(out)?;
        Ok(ControlFlow::Continue(next))
    }

    /// Answers `ready` with ACCEPT: the successor publishes from cycle
    /// k + [`handover::ACCEPT_MARGIN`] on.
    fn accept(&self, k: u64, ready: &Handover) -> anyhow::Result<Release> {
        let first = k + handover::ACCEPT_MARGIN;
        let release = Release {
            k: first,
            generation: ready.generation,
            successor_pid: ready.pid,
        };
        handover::send(
            &self.ports.handover_pub,
            &handover::message(HANDOVER_ACCEPT, self.generation + 1, first),
        )?;
        tracing::info!(
            k,
            first,
            successor = ready.pid,
            shadowed = ready.shadowed,
            matched = ready.matched,
            dq_max = ready.dq_max,
            "handing over"
        );
        Ok(release)
    }

    /// Handing over: publishes before K; at K, exits once the successor is
    /// active, or resumes (→ Normal).
    fn handing_over(&mut self, r: Release, k: u64, out: &MotionOutput) -> anyhow::Result<Next<'a>> {
        if k < r.k {
            self.publish(out)?;
            return Ok(ControlFlow::Continue(Mode::HandingOver(r)));
        }
        match handover::wait_active(&self.handover_waiter, &self.ports.handover_sub, &r)? {
            Successor::Active => {
                wait_for_logger(
                    &self.handover_waiter,
                    &self.ports.log_ack,
                    r.k.saturating_sub(1),
                )?;
                tracing::info!(k = r.k, successor = r.successor_pid, "handed over: exiting");
                Ok(ControlFlow::Break(()))
            }
            Successor::Stop => Ok(ControlFlow::Break(())),
            Successor::Gone => {
                tracing::warn!(
                    k,
                    successor = r.successor_pid,
                    "the successor did not take over: resuming"
                );
                handover::send(
                    &self.ports.handover_pub,
                    &handover::message(HANDOVER_ABORT, r.generation, k),
                )?;
                self.publish(out)?;
                Ok(ControlFlow::Continue(Mode::Normal))
            }
        }
    }

    /// Shadowing: takes over at the accepted cycle (→ Normal); before, checks
    /// its output against the running process's.
    fn shadowing(
        &mut self,
        mut sh: Shadowing<'a>,
        k: u64,
        out: &MotionOutput,
    ) -> anyhow::Result<Next<'a>> {
        match sh.shadow.poll(&self.ports.handover_sub, self.generation) {
            Answer::Aborted(at) => {
                bail!("the running motion process resumed at cycle {at}: no takeover")
            }
            Answer::Accepted(first) if k >= first => {
                self.take_over(&sh.shadow, k, first, out)?;
                return Ok(ControlFlow::Continue(Mode::Normal));
            }
            _ => {}
        }
        let (ms, jt) = sh.running_outputs(k, self.plan_wait)?;
        sh.shadow
            .compare(&mut self.core, out, ms.as_ref(), jt.as_ref());
        if sh.shadow.ready() {
            sh.shadow.ready_sent = true;
            handover::send(
                &self.ports.handover_pub,
                &sh.shadow.ready_message(self.generation, k),
            )?;
            tracing::info!(
                k,
                shadowed = sh.shadow.shadowed,
                matched = sh.shadow.matched,
                dq_max = sh.shadow.dq_max,
                "ready to take over"
            );
        }
        Ok(ControlFlow::Continue(Mode::Shadowing(sh)))
    }

    /// Takes over at cycle k (agreed: `first`): ACTIVE, then this cycle's
    /// outputs.
    fn take_over(&self, sh: &Shadow, k: u64, first: u64, out: &MotionOutput) -> anyhow::Result<()> {
        if k > first {
            tracing::warn!(k, first, "taking over later than agreed");
        }
        handover::send(
            &self.ports.handover_pub,
            &handover::message(HANDOVER_ACTIVE, self.generation, k),
        )?;
        self.publish(out)?;
        tracing::info!(
            k,
            generation = self.generation,
            shadowed = sh.shadowed,
            matched = sh.matched,
            dq_max = sh.dq_max,
            "took over"
        );
        Ok(())
    }

    /// Standing by: adopts the running process's state; publishes what of
    /// cycle k has not come if the watched process has died (→ Normal).
    fn standing_by(
        &mut self,
        mut sb: StandingBy<'a>,
        k: u64,
        out: &MotionOutput,
    ) -> anyhow::Result<Next<'a>> {
        while let Ok(Some(h)) = self.ports.handover_sub.try_recv() {
            sb.watch.follow(&h);
        }
        let (ms, jt, fenced) = sb.running_outputs(k, self.sensors_sent)?;
        if let Some(m) = &ms {
            sb.generation = m.generation;
        }
        if (ms.is_none() || jt.is_none()) && sb.watch.dead() {
            // One generation after the process it stood in for; what that
            // process did publish of cycle k stands.
            let generation = ms.map_or(sb.generation, |m| m.generation) + 1;
            self.generation = generation;
            self.core.set_generation(generation);
            if ms.is_none() {
                let state = MotionState {
                    generation,
                    ..out.state
                };
                self.ports.state_pub.publish(&state)?;
            }
            if jt.is_none() {
                let targets = JointTargets {
                    generation,
                    ..out.targets
                };
                self.ports.targets_pub.publish(&targets)?;
            }
            tracing::warn!(
                k,
                dead = sb.watch.pid,
                generation,
                shadowed = sb.shadow.shadowed,
                matched = sb.shadow.matched,
                its_state_came = ms.is_some(),
                its_targets_came = jt.is_some(),
                "standby: the running process has died: took over"
            );
            // Its listeners after the cycle's outputs: their making takes
            // time the cycle may not have.
            self.wake_up()?;
            if let Some(late) = fenced {
                // For the supervisor's record: why motion died.
                handover::send(
                    &self.ports.handover_pub,
                    &Handover {
                        late_s: late.as_secs_f64(),
                        ..handover::message(HANDOVER_FENCED, generation, k)
                    },
                )?;
            }
            return Ok(ControlFlow::Continue(Mode::Normal));
        }
        sb.shadow
            .compare(&mut self.core, out, ms.as_ref(), jt.as_ref());
        Ok(ControlFlow::Continue(Mode::StandingBy(sb)))
    }

    /// MotionState[k], then JointTargets[k]: whoever waits for
    /// JointTargets[k] (the lockstep simulator, for the gait report) then
    /// finds MotionState[k] too.
    fn publish(&self, out: &MotionOutput) -> anyhow::Result<()> {
        node::hold(&self.delay, &out.targets.header);
        self.ports.state_pub.publish(&out.state)?;
        self.ports.targets_pub.publish(&out.targets)?;
        Ok(())
    }
}

/// Waits (at most [`handover::LOGGER_WAIT`]) until a connected logger has
/// acknowledged cycle `k`: this process's samples vanish when it exits.
fn wait_for_logger(
    waiter: &Waiter<'_>,
    log_ack: &Subscriber<LogAck>,
    k: u64,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + handover::LOGGER_WAIT;
    waiter.wait_for_log_ack(log_ack, k, deadline, &mut 0)?;
    Ok(())
}

//! `capstep node motion`: the process shell around [`MotionCore`]. Each cycle
//! it waits for Sensors[k] (which starts cycle k), takes Command[k], State[k]
//! and StepPlan[k], steps the core, and publishes JointTargets[k] and
//! MotionState[k]. A StepPlan that misses its deadline (balance missing or
//! late) is replaced by the in-process balance law: the paper's inner loop.
//! Without an estimator or a balance process on the bus (one died and is
//! being restarted) it does not wait for the plan at all.
//!
//! Takeover: `--takeover` joins a running motion process as its hot-swap
//! successor (see [`crate::handover`]); `--takeover-state JSON` restarts
//! from the last MotionState of a motion process that died, stepping the
//! cycles it missed in the inner loop first.

use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use capstep_balance::controller::Balance;
use capstep_balance::params::Params as BalanceParams;
use capstep_interfaces::bus::{Bus, InstanceName, Wake, DEFAULT_INSTANCE};
use capstep_interfaces::config::params_from_json;
use capstep_interfaces::messages::{
    Command, Handover, JointTargets, LogAck, MotionState, Sensors, State, StepPlan, HANDOVER_ABORT,
    HANDOVER_ACCEPT, HANDOVER_ACTIVE,
};
use capstep_model::robot::Robot;

use crate::handover::{self, Answer, Release, Shadow, Successor};
use crate::{MotionCore, MotionInput, MotionParams};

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
    /// Hot-swap successor: initialize from the running motion process's
    /// MotionState, shadow it, and take over at a cycle boundary.
    #[arg(long)]
    pub takeover: bool,
    /// Restart from this MotionState (JSON; the last one a motion process
    /// that died published) instead of the standing pose.
    #[arg(long, value_name = "JSON", conflicts_with = "takeover")]
    pub takeover_state: Option<String>,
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
    let dt = 1.0 / args.control_hz;
    let instance = InstanceName::new(&args.instance)?;
    let bus = Bus::open(&instance, "motion")?;
    let sensors = bus.subscriber::<Sensors>()?;
    // Polled, never waited on: their publishers need not wake this process.
    let command = bus.polled_subscriber::<Command>()?;
    let state = bus.polled_subscriber::<State>()?;
    let plan = bus.subscriber::<StepPlan>()?;
    let targets_pub = bus.publisher::<JointTargets>()?;
    let state_pub = bus.publisher::<MotionState>()?;
    let robot = Robot::builtin();

    let handover_sub = bus.subscriber::<Handover>()?;
    let handover_pub = bus.publisher::<Handover>()?;
    let log_ack = bus.polled_subscriber::<LogAck>()?;
    // A successor compares itself with the running process's outputs.
    let mut running_ports = None;
    let mut catch_up_from = None;
    let mut core = if let Some(json) = &args.takeover_state {
        let s: MotionState = serde_json::from_str(json).context("--takeover-state")?;
        tracing::info!(
            k = s.header.k,
            generation = s.generation + 1,
            "restarting from the last MotionState"
        );
        catch_up_from = Some(s.header.k);
        MotionCore::from_state(params, balance, dt, robot, &s)
    } else if args.takeover {
        let last = bus.subscriber::<MotionState>()?;
        let running_targets = bus.subscriber::<JointTargets>()?;
        let s = {
            let ws = bus.waitset()?;
            let waiter = ws.waiter(&[&last])?;
            let s = waiter
                .recv(&last, Duration::from_secs(2))?
                .context("--takeover: no MotionState published within 2 s")?;
            last.latest()?.unwrap_or(s)
        };
        tracing::info!(
            k = s.header.k,
            generation = s.generation + 1,
            "shadowing the running motion process"
        );
        catch_up_from = Some(s.header.k);
        running_ports = Some((last, running_targets));
        MotionCore::from_state(params, balance, dt, robot, &s)
    } else {
        MotionCore::new(params, balance, dt, robot)
    };
    let generation = core.generation();
    let mut shadow = running_ports.as_ref().map(|_| Shadow::default());
    let mut release: Option<Release> = None;
    let hws = bus.waitset()?;
    let handover_waiter = hws.waiter(&[&handover_sub])?;
    // While shadowing: woken by the running process's MotionState.
    let rws = bus.waitset()?;
    let running_waiter = match &running_ports {
        Some((ms, _)) => Some(rws.waiter(&[ms])?),
        None => None,
    };

    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&sensors, &plan])?;
    let plan_wait = Duration::from_secs_f64(if args.realtime {
        dt * args.plan_deadline
    } else {
        args.lockstep_timeout
    });
    let mut v = [0.0; 3];
    let mut late_plans = 0u64;
    let mut nonfinite = 0u64;
    let mut last_k = catch_up_from;
    tracing::info!(instance = %instance.as_str(), open_loop = params.open_loop, generation, "motion ready");
    while !bus.should_stop() {
        let Some(s) = waiter.recv(&sensors, Duration::from_secs(1))? else {
            continue;
        };
        let k = s.header.k;
        // History and a successor's start can repeat a cycle already handled.
        if last_k.is_some_and(|l| k <= l) {
            continue;
        }
        if let Some(c) = command.take_cycle(k).ok().flatten() {
            v = c.v;
        }
        // The first cycle after a restart: its plan (if any) was published
        // before this process subscribed and will not come again.
        let first_after_restart = args.takeover_state.is_some() && last_k == catch_up_from;
        let step_plan = if params.open_loop {
            None
        } else {
            let mut got = None;
            let deadline = Instant::now()
                + if first_after_restart {
                    Duration::ZERO
                } else {
                    plan_wait
                };
            let wake = loop {
                // Re-check the publishers every 10 ms: one that dies does
                // not notify.
                let slice = deadline.min(Instant::now() + Duration::from_millis(10));
                let w =
                    waiter.wait_until(slice, || {
                        // A cycle-ahead plan is kept for the next cycle: none for this one.
                        got = plan.take_cycle(k).unwrap_or(None);
                        // No balance or no estimator process: no plan will come.
                        Ok(got.is_some()
                            || plan.publisher_count() == 0
                            || state.publisher_count() == 0)
                    })?;
                if w != Wake::Timeout || Instant::now() >= deadline {
                    break w;
                }
            };
            if wake == Wake::Stop {
                break;
            }
            got
        };
        // State[k] precedes StepPlan[k] on the bus: read it after the plan.
        let measured = if params.open_loop {
            None
        } else {
            state.take_cycle(k).unwrap_or(None)
        };
        // A restart from a stale MotionState: step the missed cycles in the
        // inner loop so that the gait's phase keeps up with the robot.
        if let (Some(from), None) = (last_k, &shadow) {
            let missed = k.saturating_sub(from + 1).min(MAX_CATCH_UP);
            if missed > 0 {
                tracing::warn!(k, missed, "catching up on missed cycles in the inner loop");
            }
            for _ in 0..missed {
                core.step(&MotionInput {
                    header: s.header,
                    plan: None,
                    measured: None,
                    v,
                    foot_force: s.foot_force,
                });
            }
        }
        last_k = Some(k);
        let late = !params.open_loop && step_plan.is_none();
        let input = MotionInput {
            header: s.header,
            plan: step_plan,
            measured,
            v,
            foot_force: s.foot_force,
        };
        if crate::guard::screen(&input).1.any() {
            nonfinite += 1;
            if nonfinite.is_power_of_two() {
                tracing::warn!(
                    k,
                    nonfinite,
                    "NaN or infinite input removed (held, inner loop)"
                );
            }
        }
        let out = core.step(&input);
        if late {
            late_plans += 1;
            if late_plans.is_power_of_two() {
                tracing::warn!(k, late_plans, "no StepPlan in time: inner loop");
            }
        }
        if let Some(sh) = shadow.as_mut() {
            match sh.poll(&handover_sub, generation) {
                Answer::Aborted(at) => {
                    bail!("the running motion process resumed at cycle {at}: no takeover")
                }
                Answer::Accepted(first) if k >= first => {
                    if k > first {
                        tracing::warn!(k, first, "taking over later than agreed");
                    }
                    handover::send(
                        &handover_pub,
                        &handover::message(HANDOVER_ACTIVE, generation, k),
                    )?;
                    // The state first: whoever waits for JointTargets[k]
                    // (the lockstep simulator) then finds MotionState[k] too.
                    state_pub.publish(&out.state)?;
                    targets_pub.publish(&out.targets)?;
                    tracing::info!(
                        k,
                        generation,
                        shadowed = sh.shadowed,
                        matched = sh.matched,
                        dq_max = sh.dq_max,
                        "took over"
                    );
                    shadow = None;
                    continue;
                }
                _ => {}
            }
            // The running process's outputs of this cycle.
            let (Some((running_state, running_targets)), Some(rw)) =
                (running_ports.as_ref(), running_waiter.as_ref())
            else {
                bail!("shadowing without the running process's ports");
            };
            let mut ms = None;
            let mut jt = None;
            rw.wait_until(
                Instant::now() + plan_wait.max(Duration::from_millis(20)),
                || {
                    if ms.is_none() {
                        ms = running_state.take_cycle(k).unwrap_or(None);
                    }
                    if jt.is_none() {
                        jt = running_targets.take_cycle(k).unwrap_or(None);
                    }
                    Ok(ms.is_some() && jt.is_some())
                },
            )?;
            sh.compare(&mut core, &out, ms.as_ref(), jt.as_ref());
            if sh.ready() {
                sh.ready_sent = true;
                handover::send(&handover_pub, &sh.ready_message(generation, k))?;
                tracing::info!(
                    k,
                    shadowed = sh.shadowed,
                    matched = sh.matched,
                    dq_max = sh.dq_max,
                    "ready to take over"
                );
            }
            continue;
        }
        if release.is_none() {
            if let Some(r) = handover::poll_ready(&handover_sub, generation + 1) {
                let first = k + handover::ACCEPT_MARGIN;
                release = Some(Release {
                    k: first,
                    generation: r.generation,
                    successor_pid: r.pid,
                });
                handover::send(
                    &handover_pub,
                    &handover::message(HANDOVER_ACCEPT, generation + 1, first),
                )?;
                tracing::info!(
                    k,
                    first,
                    successor = r.pid,
                    shadowed = r.shadowed,
                    matched = r.matched,
                    dq_max = r.dq_max,
                    "handing over"
                );
            }
        }
        if let Some(r) = release.filter(|r| k >= r.k) {
            match handover::wait_active(&handover_waiter, &handover_sub, &r)? {
                Successor::Active => {
                    wait_for_logger(&handover_waiter, &log_ack, r.k.saturating_sub(1))?;
                    tracing::info!(k = r.k, successor = r.successor_pid, "handed over: exiting");
                    return Ok(());
                }
                Successor::Stop => break,
                Successor::Gone => {
                    tracing::warn!(
                        k,
                        successor = r.successor_pid,
                        "the successor did not take over: resuming"
                    );
                    handover::send(
                        &handover_pub,
                        &handover::message(HANDOVER_ABORT, r.generation, k),
                    )?;
                    release = None;
                }
            }
        }
        // The state first: whoever waits for JointTargets[k] (the lockstep
        // simulator, for the gait report) then finds MotionState[k] too.
        state_pub.publish(&out.state)?;
        targets_pub.publish(&out.targets)?;
    }
    Ok(())
}

/// Waits (at most [`handover::LOGGER_WAIT`]) until a connected logger has
/// acknowledged cycle `k`: this process's samples vanish when it exits.
fn wait_for_logger(
    waiter: &capstep_interfaces::bus::Waiter<'_>,
    log_ack: &capstep_interfaces::bus::Subscriber<LogAck>,
    k: u64,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + handover::LOGGER_WAIT;
    waiter.wait_for_log_ack(log_ack, k, deadline, &mut 0)?;
    Ok(())
}

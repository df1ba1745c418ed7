//! `capstep node motion`: the process shell around [`MotionCore`]. Each cycle
//! it waits for Sensors[k] (which starts cycle k), takes Command[k], State[k]
//! and StepPlan[k], steps the core, and publishes JointTargets[k] and
//! MotionState[k]. A StepPlan that misses its deadline (balance missing or
//! late) is replaced by the in-process balance law: the paper's inner loop.

use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use capstep_balance::controller::Balance;
use capstep_balance::params::Params as BalanceParams;
use capstep_interfaces::bus::{Bus, InstanceName, Wake, DEFAULT_INSTANCE};
use capstep_interfaces::config::params_from_json;
use capstep_interfaces::messages::{Command, JointTargets, MotionState, Sensors, State, StepPlan};
use capstep_model::robot::Robot;

use crate::{MotionCore, MotionInput, MotionParams};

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
    /// Initialize from the last published MotionState and take over (hot-swap,
    /// restart) instead of starting from the standing pose.
    #[arg(long)]
    pub takeover: bool,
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
    let command = bus.subscriber::<Command>()?;
    let state = bus.subscriber::<State>()?;
    let plan = bus.subscriber::<StepPlan>()?;
    let targets_pub = bus.publisher::<JointTargets>()?;
    let state_pub = bus.publisher::<MotionState>()?;
    let robot = Robot::builtin();

    let mut core = if args.takeover {
        let last = bus.subscriber::<MotionState>()?;
        let ws = bus.waitset()?;
        let waiter = ws.waiter(&[&last])?;
        let s = waiter
            .recv(&last, Duration::from_secs(2))?
            .context("--takeover: no MotionState published within 2 s")?;
        let s = last.latest()?.unwrap_or(s);
        tracing::info!(k = s.header.k, generation = s.generation + 1, "taking over");
        MotionCore::from_state(params, balance, dt, robot, &s)
    } else {
        MotionCore::new(params, balance, dt, robot)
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
    tracing::info!(instance = %instance.as_str(), open_loop = params.open_loop, "motion ready");
    while !bus.should_stop() {
        let Some(s) = waiter.recv(&sensors, Duration::from_secs(1))? else {
            continue;
        };
        let k = s.header.k;
        if let Some(c) = command.take_cycle(k).ok().flatten() {
            v = c.v;
        }
        let step_plan = if params.open_loop {
            None
        } else {
            let mut got = None;
            let wake = waiter.wait_until(Instant::now() + plan_wait, || {
                // A cycle-ahead plan is kept for the next cycle: none for this one.
                got = plan.take_cycle(k).unwrap_or(None);
                // No balance process connected: do not wait for it.
                Ok(got.is_some() || plan.publisher_count() == 0)
            })?;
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
        let late = !params.open_loop && step_plan.is_none();
        let out = core.step(&MotionInput {
            header: s.header,
            plan: step_plan,
            measured,
            v,
            foot_force: s.foot_force,
        });
        if late {
            late_plans += 1;
            if late_plans.is_power_of_two() {
                tracing::warn!(k, late_plans, "no StepPlan in time: inner loop");
            }
        }
        targets_pub.publish(&out.targets)?;
        state_pub.publish(&out.state)?;
    }
    Ok(())
}

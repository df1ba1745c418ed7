//! `capstep node estimator`: the process shell around [`Estimator`]. Each
//! cycle it waits for Sensors[k] and publishes State[k].

use std::time::Duration;

use anyhow::{anyhow, Context};
use capstep_interfaces::bus::{Bus, InstanceName, DEFAULT_INSTANCE};
use capstep_interfaces::config::params_from_json;
use capstep_interfaces::messages::{Sensors, State};
use capstep_model::robot::Robot;

use crate::{Estimator, Params};

/// Command line of `capstep node estimator`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Bus instance (service-name prefix).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// Estimator parameters as JSON (the launch file's `[process.estimator.params]`).
    #[arg(long)]
    pub params_json: Option<String>,
}

/// Runs the estimator process until stopped (SIGINT/SIGTERM).
pub fn run(args: Args) -> anyhow::Result<()> {
    let params: Params = params_from_json(args.params_json.as_deref()).context("--params-json")?;
    let mut estimator =
        Estimator::new(Robot::builtin(), params).map_err(|e| anyhow!("estimator params: {e}"))?;
    let bus = Bus::open(&InstanceName::new(&args.instance)?, "estimator")?;
    let sensors = bus.subscriber::<Sensors>()?;
    let state = bus.publisher::<State>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&sensors])?;
    tracing::info!(instance = %args.instance, "estimator ready");
    while !bus.should_stop() {
        let Some(s) = waiter.recv(&sensors, Duration::from_secs(1))? else {
            continue;
        };
        let before = estimator.rejected_inputs();
        let out = estimator.step(&s);
        let held = estimator.rejected_inputs();
        if held > before && held.is_power_of_two() {
            tracing::warn!(
                k = s.header.k,
                held,
                "invalid sensors (NaN, ±∞, bad attitude or time): holding the last state"
            );
        }
        state.publish(&out)?;
    }
    Ok(())
}

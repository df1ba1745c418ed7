//! `capstep node balance`: the process shell around [`BalanceLayer`]. Each
//! cycle it waits for State[k], takes Command[k], and publishes StepPlan[k].

use std::time::Duration;

use anyhow::{anyhow, Context};
use capstep_interfaces::bus::{Bus, InstanceName, DEFAULT_INSTANCE};
use capstep_interfaces::config::params_from_json;
use capstep_interfaces::messages::{Command, State, StepPlan};

use crate::controller::Balance;
use crate::layer::BalanceLayer;
use crate::params::Params;

/// Command line of `capstep node balance`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Bus instance (service-name prefix).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// Balance parameters as JSON (the launch file's `[process.balance.params]`).
    #[arg(long)]
    pub params_json: Option<String>,
}

/// Runs the balance process until stopped (SIGINT/SIGTERM).
pub fn run(args: Args) -> anyhow::Result<()> {
    let params: Params = params_from_json(args.params_json.as_deref()).context("--params-json")?;
    let balance = Balance::new(params).map_err(|e| anyhow!("balance params: {e}"))?;
    let mut layer = BalanceLayer::new(balance);
    let bus = Bus::open(&InstanceName::new(&args.instance)?, "balance")?;
    let state = bus.subscriber::<State>()?;
    let command = bus.polled_subscriber::<Command>()?; // read with each State
    let plan = bus.publisher::<StepPlan>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&state])?;
    tracing::info!(instance = %args.instance, law = ?params.law, "balance ready");
    while !bus.should_stop() {
        let Some(s) = waiter.recv(&state, Duration::from_secs(1))? else {
            continue;
        };
        let cmd = command.take_cycle(s.header.k).ok().flatten();
        let before = layer.nonfinite_inputs();
        plan.publish(&layer.step(&s, cmd.as_ref()))?;
        let n = layer.nonfinite_inputs();
        if n > before && n.is_power_of_two() {
            tracing::warn!(
                k = s.header.k,
                nonfinite = n,
                "NaN or infinite input: holding the last plan (or V)"
            );
        }
    }
    Ok(())
}

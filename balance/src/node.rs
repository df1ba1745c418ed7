//! `capstep node balance`: the process shell around [`BalanceLayer`]. Each
//! cycle it waits for State[k], takes Command[k], and publishes StepPlan[k].

use anyhow::{anyhow, Context};
use capstep_interfaces::bus::node::{self, Task};
use capstep_interfaces::bus::{Bus, BusError, InstanceName, Subscriber, DEFAULT_INSTANCE};
use capstep_interfaces::config::params_from_json;
use capstep_interfaces::messages::{Command, State, StepPlan};
use capstep_interfaces::scenario::DelayFaults;

use crate::controller::Balance;
use crate::layer::BalanceLayer;
use crate::params::{Law, Params};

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
    let layer = BalanceLayer::new(balance);
    let delay = DelayFaults::from_env().map_err(|e| anyhow!(e))?;
    let bus = Bus::open(&InstanceName::new(&args.instance)?, "balance")?;
    node::run(
        &bus,
        &mut Node {
            layer,
            law: params.law,
        },
        &delay,
    )?;
    Ok(())
}

/// The balance layer on the bus.
struct Node {
    layer: BalanceLayer,
    /// For the `ready` line.
    law: Law,
}

impl Task for Node {
    type Input = State;
    type Output = StepPlan;
    /// Command, read with each State.
    type Ports = Subscriber<Command>;

    fn start(&mut self, bus: &Bus) -> Result<Self::Ports, BusError> {
        bus.polled_subscriber::<Command>()
    }

    fn ready(&self, bus: &Bus) {
        tracing::info!(instance = %bus.instance(), law = ?self.law, "balance ready");
    }

    fn process(&mut self, command: &Self::Ports, s: &State) -> StepPlan {
        let cmd = command.take_cycle(s.header.k).ok().flatten();
        let before = self.layer.nonfinite_inputs();
        let plan = self.layer.step(s, cmd.as_ref());
        let n = self.layer.nonfinite_inputs();
        if n > before && n.is_power_of_two() {
            tracing::warn!(
                k = s.header.k,
                nonfinite = n,
                "NaN or infinite input: holding the last plan (or V)"
            );
        }
        plan
    }
}

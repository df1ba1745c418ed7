//! `capstep node estimator`: the process shell around [`Estimator`]. Each
//! cycle it waits for Sensors[k] and publishes State[k].

use anyhow::{anyhow, Context};
use capstep_interfaces::bus::node::{self, Task};
use capstep_interfaces::bus::{Bus, BusError, InstanceName, DEFAULT_INSTANCE};
use capstep_interfaces::config::params_from_json;
use capstep_interfaces::messages::{Sensors, State};
use capstep_interfaces::scenario::DelayFaults;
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
    /// The robot description (URDF); the builtin robot without it.
    #[arg(long)]
    pub robot: Option<std::path::PathBuf>,
    /// The robot config completing `--robot` (`capstep robot --config`).
    #[arg(long, requires = "robot")]
    pub robot_config: Option<std::path::PathBuf>,
}

/// Runs the estimator process until stopped (SIGINT/SIGTERM).
pub fn run(args: Args) -> anyhow::Result<()> {
    let params: Params = params_from_json(args.params_json.as_deref()).context("--params-json")?;
    let robot = Robot::from_args(args.robot.as_deref(), args.robot_config.as_deref())
        .map_err(|e| anyhow!("--robot: {e}"))?;
    let mut estimator =
        Estimator::new(robot, params).map_err(|e| anyhow!("estimator params: {e}"))?;
    let delay = DelayFaults::from_env().map_err(|e| anyhow!(e))?;
    let bus = Bus::open(&InstanceName::new(&args.instance)?, "estimator")?;
    node::run(&bus, &mut estimator, &delay)?;
    Ok(())
}

impl Task for Estimator {
    type Input = Sensors;
    type Output = State;
    type Ports = ();

    fn start(&mut self, _: &Bus) -> Result<(), BusError> {
        Ok(())
    }

    fn ready(&self, bus: &Bus) {
        tracing::info!(instance = %bus.instance(), "estimator ready");
    }

    fn process(&mut self, _: &(), s: &Sensors) -> State {
        let before = self.rejected_inputs();
        let out = self.step(s);
        let held = self.rejected_inputs();
        if held > before && held.is_power_of_two() {
            tracing::warn!(
                k = s.header.k,
                held,
                "invalid sensors (NaN, ±∞, bad attitude or time): holding the last state"
            );
        }
        out
    }
}

//! Which of the launcher's standard flags each `capstep node <name>`
//! accepts. The logger (`LOGGER`) is started only when the run has a log
//! file (`log` or `--log`) or a live view (`--foxglove`). Every node gets `--instance`; the rest only where the node's
//! command line has them, so that clap does not reject an unknown flag. A
//! node not listed here gets `--instance` and `--params-json`. Every value
//! is also in the child's environment (`CAPSTEP_*`, see `plan`).

/// One standard flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flag {
    /// `--control-hz C`.
    ControlHz,
    /// `--physics-hz P`.
    PhysicsHz,
    /// `--lockstep` or `--realtime`.
    Mode,
    /// `--params-json '<this process's params>'`.
    ParamsJson,
    /// `--balance-params-json '<the balance process's params>'` (the motion
    /// node runs the balance law in-process for its inner loop).
    BalanceParamsJson,
    /// `--scenario`, `--duration`, `--report`: the run itself.
    Run,
    /// `--log FILE.mcap [--foxglove ADDR] --console-stdin --launch-file F
    /// [--scenario S]` and `--params LAYER=JSON` per layer with params: what
    /// the logger records and serves.
    Log,
}

use Flag::*;

/// Name of the process that records the run to MCAP.
pub const LOGGER: &str = "logger";

/// The flags of node `name`, besides `--instance`.
pub fn flags_of(name: &str) -> &'static [Flag] {
    match name {
        "simulator" => &[ControlHz, PhysicsHz, Mode, ParamsJson, Run],
        "motion" => &[ControlHz, Mode, ParamsJson, BalanceParamsJson],
        "estimator" => &[ParamsJson],
        "logger" => &[ControlHz, PhysicsHz, Mode, ParamsJson, Log],
        _ => &[ParamsJson],
    }
}

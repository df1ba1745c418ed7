//! `capstep experiment`: measurements made of many real pipeline runs —
//! the push-recovery map (IHMC's protocol) and random pushes.
//!
//! - [`trial`]: one push trial (scenario file, one `capstep launch --lockstep` run);
//! - [`bisect`]: the bisection of the largest Δv survived;
//! - [`push_map`]: the map over gaits × directions × phases;
//! - [`table`], [`heatmap`]: markdown and PNG output;
//! - [`random`]: random pushes and their success rate;
//! - [`pool`]: parallel runs with a progress bar.

pub mod bisect;
pub mod heatmap;
pub mod map;
pub mod pool;
pub mod push_map;
pub mod random;
pub mod table;
pub mod trial;

use std::process::ExitCode;

/// Subcommands of `capstep experiment`.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ExperimentCmd {
    /// Largest push survived per direction × phase × gait (bisection), markdown + JSON + PNG.
    PushMap(push_map::PushMapArgs),
    /// N pushes of random direction, phase and magnitude: the success rate.
    RandomPushes(random::RandomArgs),
}

/// Runs `capstep experiment ...`.
pub fn run(cmd: ExperimentCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        ExperimentCmd::PushMap(a) => push_map::run(a),
        ExperimentCmd::RandomPushes(a) => random::run(a),
    }
}

//! The push-recovery map's data: what `capstep experiment push-map` measures
//! and what its table ([`super::table`]) and heatmap ([`super::heatmap`])
//! show.

use serde::Serialize;

use super::trial::{Direction, Gait, TrialOutcome};

/// One cell of the map.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub gait: Gait,
    pub direction: Direction,
    pub phase: f64,
    /// Largest Δv survived, m/s (0: none of the tried ones).
    pub max_dv: f64,
    /// Nothing tried fell: the true limit is at or above the bracket's top.
    pub capped: bool,
    /// The grade of the trial at `max_dv` (no trial: false, None).
    pub recovered: bool,
    pub steps_to_recover: Option<usize>,
    /// Trials whose run failed twice (counted as not survived).
    pub errors: usize,
    pub trials: Vec<TrialOutcome>,
}

/// The whole map.
#[derive(Debug, Clone, Serialize)]
pub struct PushMap {
    pub launch_file: String,
    pub commit: Option<String>,
    pub mass_kg: f64,
    pub bracket_max: f64,
    pub resolution: f64,
    pub phases: Vec<f64>,
    pub jobs: usize,
    pub wall_s: f64,
    pub cells: Vec<Cell>,
}

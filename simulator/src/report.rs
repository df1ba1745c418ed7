//! The run report written by `capstep node simulator --report FILE.json`, and
//! the latency statistics it contains.

use serde::{Deserialize, Serialize};

use crate::evaluate::{PushOutcome, VelocitySegment};
use crate::PushMeasurement;

/// Most missed cycles the report lists by k.
pub const MISSED_LISTED: usize = 100;

/// One push as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PushReport {
    /// Sim time, s.
    pub at: f64,
    /// Commanded impulse J, N·s in W.
    pub impulse: [f64; 3],
    /// Change of the robot's total linear momentum caused by the push, N·s in W
    /// (see [`PushMeasurement::momentum_change`]).
    pub momentum_change: [f64; 3],
    /// The same over the push's physics step, gravity and reported contact
    /// impulses removed (see [`PushMeasurement::momentum_change_step`]).
    pub momentum_change_step: [f64; 3],
    /// No fall, and within 5 s two consecutive footsteps back within 10 % of
    /// the undisturbed walk (see [`crate::evaluate`]).
    pub recovered: bool,
    /// Footsteps after the push before those two; null if not recovered.
    pub steps_to_recover: Option<usize>,
    /// The paper's criterion (§IX): footsteps after the push before two
    /// consecutive stances whose lateral CoM apex is back within 10 % (see
    /// [`crate::evaluate`]); null if not within 5 s, or after a fall.
    #[serde(default)]
    pub amplitude_steps_to_recover: Option<usize>,
}

impl PushReport {
    /// A measured push with its recovery grade (none: not recovered).
    pub fn graded(p: &PushMeasurement, graded: Option<&PushOutcome>) -> Self {
        Self {
            at: p.at,
            impulse: p.impulse,
            momentum_change: p.momentum_change,
            momentum_change_step: p.momentum_change_step,
            recovered: graded.is_some_and(|g| g.recovered),
            steps_to_recover: graded.and_then(|g| g.steps_to_recover),
            amplitude_steps_to_recover: graded.and_then(|g| g.amplitude_steps_to_recover),
        }
    }
}

/// Nearest-rank percentile of unsorted `x` (not empty): the smallest value
/// with at least a share `p` of the samples at or below it.
pub fn nearest_rank(x: &[f64], p: f64) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let r = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[r - 1]
}

/// Latency of the loop, `now − JointTargets.header.stamp_ns` when the targets
/// arrive, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LatencyReport {
    pub samples: usize,
    pub p50: Option<f64>,
    pub p99: Option<f64>,
    /// 99.9th percentile (nearest rank).
    #[serde(default)]
    pub p999: Option<f64>,
    pub max: Option<f64>,
}

impl LatencyReport {
    /// Nearest-rank percentiles of `ns` (unsorted), in µs.
    pub fn from_ns(ns: &[u64]) -> Self {
        let mut v = ns.to_vec();
        v.sort_unstable();
        let rank = |p: f64| -> Option<f64> {
            if v.is_empty() {
                return None;
            }
            // Nearest rank: the smallest value with at least p of the samples at or below it.
            let r = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len());
            Some(v[r - 1] as f64 / 1e3)
        };
        Self {
            samples: v.len(),
            p50: rank(0.50),
            p99: rank(0.99),
            p999: rank(0.999),
            max: v.last().map(|&x| x as f64 / 1e3),
        }
    }
}

/// The report of one simulator run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub instance: String,
    /// "lockstep", "realtime", or either with "+hold".
    pub mode: String,
    pub scenario: Option<String>,
    pub physics_hz: f64,
    pub control_hz: f64,
    /// True once the fall detector fired (trunk tilt > limit or CoM too low).
    pub fell: bool,
    /// Sim time of the first fallen cycle, s; null if the robot did not fall.
    pub fall_time: Option<f64>,
    /// Sim time reached, s.
    pub sim_time: f64,
    /// Control cycles stepped.
    pub cycles: u64,
    /// Wall-clock time of the loop, s.
    pub wall_time: f64,
    /// Sim seconds per wall second.
    pub sim_speed: f64,
    /// Wall-clock time spent in the simulation step (physics and the sensor
    /// readout), s: `wall_time` less what the loop waited and published.
    #[serde(default)]
    pub step_time: f64,
    /// Cycles whose joint targets had not arrived by the deadline (realtime).
    pub missed_deadlines: u64,
    /// The first [`MISSED_LISTED`] of them, by cycle k.
    #[serde(default)]
    pub missed_cycles: Vec<u64>,
    /// Cycles whose joint targets were rejected as non-finite.
    pub bad_targets: u64,
    /// Largest horizontal distance of the trunk from its start, m.
    pub trunk_drift: f64,
    /// Sensors → JointTargets latency, µs.
    pub latency_us: LatencyReport,
    pub pushes: Vec<PushReport>,
    /// Footsteps (touch-downs seen in the ground truth).
    pub steps: usize,
    /// Every footstep: touch-down time, foot (0 left, 1 right), landing
    /// position relative to the other sole in its heading frame, step time.
    pub footsteps: Vec<crate::evaluate::Footstep>,
    /// Commanded and achieved velocity per segment of constant command.
    pub velocity: Vec<VelocitySegment>,
    /// The estimator's RMS error of c against the truth, whole run and after
    /// pushes (see `estimate_error.rs`).
    pub estimator: crate::estimate_error::EstimatorReport,
    /// How closely the robot walked its plan, per segment of constant
    /// command, undisturbed cycles only (see `gait.rs`).
    #[serde(default)]
    pub gait: Vec<crate::gait::GaitSegment>,
    /// Cycles with neither sole on the ground: hops (see `evaluate.rs`).
    #[serde(default)]
    pub flight: FlightReport,
    /// Why the run ended: "duration", "signal", "fell", or "recovered" (the
    /// scenario's `end_after_recovery`).
    pub stopped_by: String,
    /// Lockstep: when the simulator declared the logger dead and stopped
    /// waiting for it (`cause` "stalled" or "exited"); null while it lived
    /// or without one (see `logger_watch.rs`).
    #[serde(default)]
    pub logger: Option<crate::logger_watch::LoggerReport>,
}

/// The run's flights: how many, their total and longest duration (s), and
/// when the first [`FLIGHTS_LISTED`] began.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FlightReport {
    pub episodes: usize,
    pub total_s: f64,
    pub longest_s: f64,
    pub at: Vec<f64>,
}

/// Flights listed by their start in [`FlightReport::at`].
pub const FLIGHTS_LISTED: usize = 20;

impl FlightReport {
    pub fn of(flights: &[crate::evaluate::Flight]) -> Self {
        Self {
            episodes: flights.len(),
            total_s: flights.iter().map(|f| f.duration).sum(),
            longest_s: flights.iter().map(|f| f.duration).fold(0.0, f64::max),
            at: flights.iter().take(FLIGHTS_LISTED).map(|f| f.at).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let ns: Vec<u64> = (1..=100).rev().map(|x| x * 1000).collect();
        let r = LatencyReport::from_ns(&ns);
        assert_eq!(r.samples, 100);
        assert_eq!(r.p50, Some(50.0));
        assert_eq!(r.p99, Some(99.0));
        // 100 samples: rank ceil(99.9) = 100, the largest.
        assert_eq!(r.p999, Some(100.0));
        assert_eq!(r.max, Some(100.0));
        // 2000 samples 1..=2000 µs: p99.9 is rank 1998.
        let ns: Vec<u64> = (1..=2000).map(|x| x * 1000).collect();
        let r = LatencyReport::from_ns(&ns);
        assert_eq!(
            (r.p50, r.p99, r.p999),
            (Some(1000.0), Some(1980.0), Some(1998.0))
        );
        let r = LatencyReport::from_ns(&[7000]);
        assert_eq!((r.p50, r.p99, r.max), (Some(7.0), Some(7.0), Some(7.0)));
        assert_eq!(LatencyReport::from_ns(&[]).p50, None);
    }
}

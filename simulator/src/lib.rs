//! capstep-simulator: a rapier3d humanoid with position-controlled joint
//! motors, IMU, foot contact sensors and pushes.
//!
//! The core ([`Sim`]) is pure with respect to I/O and clocks:
//! `Sim::step(&CycleInput) -> Observation` (Sensors + GroundTruth). The
//! process shell is [`node`].

pub mod config;
pub mod estimate_error;
pub mod evaluate;
pub mod gait;
pub mod logger_watch;
pub mod measure;
pub mod meshes;
#[cfg(feature = "node")]
pub mod node;
pub mod noise;
pub mod record;
pub mod report;
pub mod schedule;
pub mod sim;
pub mod stance;
pub mod world;

pub use config::{SensorNoise, SimConfig};
pub use sim::{CycleInput, Observation, PushMeasurement, Sim};

/// Why the simulator cannot start or step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A parameter is out of range.
    #[error("simulator configuration: {0}")]
    Config(String),
    /// The robot description cannot be used.
    #[error("robot description: {0}")]
    Robot(String),
    /// The joint targets of cycle k had a non-finite value and were rejected.
    #[error("joint targets of cycle {0} are not finite")]
    BadTargets(u64),
}

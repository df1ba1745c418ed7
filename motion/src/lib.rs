//! The motion layer, paper §VIII: step parameters → CoM and swing-foot motion
//! → joint targets through IK. A pure core ([`MotionCore`]) and a thin process
//! shell ([`node`]).

pub mod generator;
pub mod guard;
#[cfg(feature = "node")]
pub mod handover;
pub mod legs;
#[cfg(feature = "node")]
pub mod node;
pub mod params;
#[cfg(feature = "node")]
pub mod standby;
pub mod swing;

pub use generator::{MotionCore, MotionInput, MotionOutput};
pub use params::MotionParams;

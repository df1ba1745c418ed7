//! capstep-estimator: sensors → CoM state `c` relative to the support foot
//! and the support sign `λ` (paper §V, Fig. 3: "the joint angles and the
//! torso attitude as measured from the robot [are used] to compute the
//! posture of a kinematic model, from which the sign of the foot that the
//! model is currently standing on (λ) and the state of the center of mass are
//! estimated").
//!
//! The pure core is [`Estimator::step`]: joint angles → forward kinematics of
//! `capstep_model::robot`, rotated by the IMU attitude; the CoM reference
//! point (origin of B, between the hips, paper §I) is expressed in the support
//! frame S; the support foot is tracked by [`SupportTracker`]; the velocity
//! comes from the [`VelocityFit`] line fit, or from the pendulum's
//! Kalman filter [`LipFilter`] (`lip_accel_std`). Only the joint angles and the IMU
//! attitude are required; the foot forces may speed up contact detection.

mod estimator;
mod lip_filter;
#[cfg(feature = "node")]
pub mod node;
mod params;
mod support;
mod velocity;

pub use estimator::Estimator;
pub use lip_filter::LipFilter;
pub use params::Params;
pub use support::{SupportTracker, SupportUpdate};
pub use velocity::VelocityFit;

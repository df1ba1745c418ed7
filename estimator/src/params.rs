//! Estimator parameters.

use serde::{Deserialize, Serialize};

/// Parameters of the [`crate::Estimator`]. Every field has a default; unknown
/// keys are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Samples in the least-squares line fit that gives ċ, ≥ 2. The fit's
    /// slope is exact for a constant velocity; for a constant acceleration it
    /// is the velocity (N − 1)/2 samples ago, so the lag is (N − 1)/2 cycles
    /// (20 ms for the default 5 at 100 Hz). Default 5.
    pub velocity_window: usize,
    /// Without foot force sensing (`contact_force` 0), the swing sole counts
    /// as on the ground when it is at most this far above the support sole
    /// (height along z of W), m. Default 0.004.
    pub touch_height: f64,
    /// The swing sole must have risen this far above the support sole since
    /// the last support exchange before a touch down counts, m. Default 0.01.
    pub lift_height: f64,
    /// The support sole this far above the swing sole is a support exchange
    /// whether or not the swing foot was lifted (the assumed support foot is
    /// the one in the air), m. Default 0.01.
    pub lower_margin: f64,
    /// A lifted swing foot loaded with at least this normal force is on the
    /// ground, N; 0 ignores the foot force sensors (then `touch_height`
    /// decides). Default 40 (30 % of the robot's weight).
    pub contact_force: f64,
    /// Support sign λ before the first exchange when both soles are level:
    /// -1 left-foot support, +1 right-foot support. Default -1.
    pub initial_lambda: i8,
    /// A gap between two valid cycles longer than this restarts the velocity
    /// fit, s. Default 0.1.
    pub max_gap: f64,
    /// Time constant of the complementary filter of ċ, s: the IMU's
    /// horizontal acceleration integrated, pulled towards the line fit
    /// with this time constant, so that the joint angles' noise (which the
    /// fit differentiates) is filtered without the fit's lag. 0: the fit
    /// alone. Default 0.
    pub accel_time: f64,
    /// ċ from a Kalman filter of the pendulum (eq. (1), [`crate::LipFilter`])
    /// instead of the line fit: the standard deviation
    /// of the CoM acceleration the pendulum about the measured lateral CoP
    /// leaves out (pushes, the sagittal ZMP offset), m/s². Larger: less lag,
    /// more noise. 0: the line fit. Default 0.
    pub lip_accel_std: f64,
    /// The filter's position noise: standard deviation of the kinematic CoM
    /// position, m (0.0003 for joint-angle noise of 0.0005 rad). Default
    /// 0.0003.
    pub lip_position_std: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            velocity_window: 5,
            touch_height: 0.004,
            lift_height: 0.01,
            lower_margin: 0.01,
            contact_force: 40.0,
            initial_lambda: -1,
            max_gap: 0.1,
            accel_time: 0.0,
            lip_accel_std: 0.0,
            lip_position_std: 0.0003,
        }
    }
}

impl Params {
    /// Checks the ranges; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if self.velocity_window < 2 {
            return Err(format!(
                "velocity_window must be ≥ 2, found {}",
                self.velocity_window
            ));
        }
        if !pos(self.touch_height) {
            return Err(format!(
                "touch_height must be > 0 m, found {}",
                self.touch_height
            ));
        }
        if !pos(self.lift_height) || self.lift_height <= self.touch_height {
            return Err(format!(
                "lift_height must be > touch_height ({} m), found {}",
                self.touch_height, self.lift_height
            ));
        }
        if !pos(self.lower_margin) {
            return Err(format!(
                "lower_margin must be > 0 m, found {}",
                self.lower_margin
            ));
        }
        if !(self.contact_force.is_finite() && self.contact_force >= 0.0) {
            return Err(format!(
                "contact_force must be ≥ 0 N, found {}",
                self.contact_force
            ));
        }
        if self.initial_lambda != -1 && self.initial_lambda != 1 {
            return Err(format!(
                "initial_lambda must be -1 or 1, found {}",
                self.initial_lambda
            ));
        }
        if !(self.accel_time.is_finite() && self.accel_time >= 0.0) {
            return Err(format!(
                "accel_time must be ≥ 0 s, found {}",
                self.accel_time
            ));
        }
        if !(self.lip_accel_std.is_finite() && self.lip_accel_std >= 0.0) {
            return Err(format!(
                "lip_accel_std must be ≥ 0 m/s², found {}",
                self.lip_accel_std
            ));
        }
        if !pos(self.lip_position_std) {
            return Err(format!(
                "lip_position_std must be > 0 m, found {}",
                self.lip_position_std
            ));
        }
        if self.lip_accel_std > 0.0 && self.accel_time > 0.0 {
            return Err(format!(
                "accel_time ({}) and lip_accel_std ({}) are two filters of ċ: set one of them to 0",
                self.accel_time, self.lip_accel_std
            ));
        }
        if !pos(self.max_gap) {
            return Err(format!("max_gap must be > 0 s, found {}", self.max_gap));
        }
        Ok(())
    }
}

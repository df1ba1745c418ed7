//! Motion-layer parameters (launch file table `[process.motion.params]`).

use serde::{Deserialize, Serialize};

/// Parameters of the motion generator, paper §VIII.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionParams {
    /// Height of the CoM reference point (between the hips) above the sole, m.
    pub com_height: f64,
    /// Blend of the measured CoM state into the motion pendulum, eq. (25),
    /// per 10 ms (one cycle at 100 Hz; other rates blend as fast per second,
    /// see `generator::blend_per_cycle`): 0 = open loop (the paper's inner
    /// loop), 1 = follow the measurement.
    pub xi: f64,
    /// Blend the measured state in at its own instant, then advance the
    /// pendulum (true), rather than into the pendulum one cycle later as
    /// the paper's (25) reads (false). The paper's form makes the robot
    /// execute the pendulum with about (1 − ξ per cycle) C; this one with C
    /// (BENCHMARKS.md, "The blend's instant").
    pub blend_at_measurement: bool,
    /// Run the paper's inner loop: the motion feeds its own pendulum state to
    /// the balance law (run in-process) and ignores the estimator and the
    /// balance process.
    pub open_loop: bool,
    /// Swing-foot apex height above the ground, m.
    pub step_height: f64,
    /// Downward speed of the swing foot at the planned touch-down, m/s, so
    /// that a height error of the real foot moves the touch-down by no more
    /// than error / speed (the descent of a zero-speed landing flattens out,
    /// and 1 mm would cost 10 ms).
    pub touchdown_speed: f64,
    /// A swing foot loaded with more than this is early ground contact, N.
    pub contact_force: f64,
    /// Early contact counts only after this time since the exchange, s.
    pub min_contact_phase: f64,
    /// Send each servo the torque of the commanded motion (inverse dynamics
    /// of the robot description in single support) as a feed-forward, so
    /// that it follows its target without the position error it would need
    /// to make that torque.
    pub feedforward: bool,
    /// Forward lean of the trunk, rad (positive pitches the trunk forward).
    pub trunk_pitch: f64,
    /// Place the swing foot relative to the measured CoM predicted to T
    /// (closed loop), rather than the motion pendulum's.
    pub goal_from_measured: bool,
    /// Step time assumed until the balance layer's first plan for a new
    /// support leg arrives, s.
    pub fallback_step_time: f64,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            com_height: 0.585,
            xi: 0.1,
            blend_at_measurement: false,
            open_loop: false,
            step_height: 0.035,
            touchdown_speed: 0.2,
            contact_force: 40.0,
            min_contact_phase: 0.15,
            feedforward: true,
            trunk_pitch: 0.0,
            fallback_step_time: 0.5,
            goal_from_measured: true,
        }
    }
}

/// Keys that motion parameters once had: the learnt measured-minus-motion
/// CoM offset (`bias_time`, `bias_time_y`, `bias_clamp`), retired once the
/// torque feed-forward put the CoM where it is commanded. Only the params
/// recorded in older logs are read without them
/// ([`MotionParams::from_recorded_json`]); a launch file naming one is
/// rejected like any unknown key.
pub const RETIRED_KEYS: &[&str] = &["bias_time", "bias_time_y", "bias_clamp"];

impl MotionParams {
    /// Parameters recorded in a log (JSON object), [`RETIRED_KEYS`] dropped;
    /// any other unknown key is an error.
    pub fn from_recorded_json(json: &str) -> serde_json::Result<MotionParams> {
        capstep_interfaces::config::from_recorded_json(json, RETIRED_KEYS)
    }

    /// Every value finite and in range; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("com_height", self.com_height),
            ("contact_force", self.contact_force),
            ("fallback_step_time", self.fallback_step_time),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("key '{key}': must be a finite number > 0, got {v}"));
            }
        }
        let non_negative = [
            ("step_height", self.step_height),
            ("touchdown_speed", self.touchdown_speed),
            ("min_contact_phase", self.min_contact_phase),
        ];
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "key '{key}': must be a finite number >= 0, got {v}"
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.xi) {
            return Err(format!("key 'xi': must be within [0, 1], got {}", self.xi));
        }
        if !(self.trunk_pitch.is_finite() && self.trunk_pitch.abs() < 0.5) {
            return Err(format!(
                "key 'trunk_pitch': must be within (-0.5, 0.5) rad, got {}",
                self.trunk_pitch
            ));
        }
        Ok(())
    }
}

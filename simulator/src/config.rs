//! Simulator parameters, each with its unit. Defaults are the values the tests
//! were run with; the launcher may override any of them.

use std::path::PathBuf;

use capstep_interfaces::Legs;
use serde::{Deserialize, Serialize};

use crate::SimError;

/// Optional sensor imperfections, off by default. Noise is Gaussian, drawn
/// from a generator seeded with `seed`, so a run is reproducible.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorNoise {
    /// Standard deviation of the joint-angle noise, rad.
    pub q_std: f64,
    /// Standard deviation of the joint-rate noise, rad/s.
    pub qd_std: f64,
    /// Joint-angle encoder resolution, rad (0 = no quantization).
    pub q_quantum: f64,
    /// Standard deviation of the gyro noise, rad/s.
    pub gyro_std: f64,
    /// Standard deviation of the accelerometer noise, m/s².
    pub accel_std: f64,
    /// Standard deviation of each loaded sole's measured centre of
    /// pressure, per axis, m.
    pub cop_std: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self {
            q_std: 0.0,
            qd_std: 0.0,
            q_quantum: 0.0,
            gyro_std: 0.0,
            accel_std: 0.0,
            cop_std: 0.0,
            seed: 0,
        }
    }
}

impl SensorNoise {
    /// True when every imperfection is off.
    pub fn is_off(&self) -> bool {
        self.q_std == 0.0
            && self.qd_std == 0.0
            && self.q_quantum == 0.0
            && self.gyro_std == 0.0
            && self.accel_std == 0.0
            && self.cop_std == 0.0
    }
}

/// All parameters of one simulated robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// The robot description (URDF) loaded with rapier3d-urdf.
    pub urdf: PathBuf,
    /// The robot config completing the URDF (`capstep robot --config`): its
    /// `[foot]` box is the sole where the URDF's foot has a mesh.
    pub robot_config: Option<PathBuf>,
    /// Physics rate, Hz.
    pub physics_hz: f64,
    /// Control rate (one cycle k per control period), Hz. The control period
    /// must be a whole number of physics steps.
    pub control_hz: f64,
    /// Position gain of every joint motor, N·m/rad.
    pub kp: f64,
    /// Velocity gain of every joint motor, N·m·s/rad.
    pub kd: f64,
    /// Motor torque limit, N·m. `None`: each joint's URDF `limit effort`.
    pub effort: Option<f64>,
    /// Solver substeps per physics step (rapier's `num_solver_iterations`):
    /// 4 is rapier's default; 1 is about 3× faster, but the held robot's
    /// trunk then drifts 21 mm in 30 s (2.1 mm with 4).
    pub solver_iterations: usize,
    /// Projected Gauss–Seidel iterations per substep (rapier's
    /// `num_internal_pgs_iterations`, default 1). With 1, a sole carrying
    /// the whole robot turns 6.5 mrad/s and slides 0.35 mm/s under a static
    /// load; with 4, neither moves (BENCHMARKS.md, "Simulator").
    pub pgs_iterations: usize,
    /// Coulomb friction coefficient between the soles and the ground.
    pub friction: f64,
    /// Stiffness of the ground: the natural frequency of rapier's contact
    /// constraint against a fixed body, Hz. Rapier's default, 60 Hz, lets a
    /// sole carrying the robot sink 1.9 mm into the ground; 500 Hz, 0.03 mm
    /// (BENCHMARKS.md, "Simulator").
    pub contact_hz: f64,
    /// Gravitational acceleration g, m/s² (along −z of W).
    pub gravity: f64,
    /// Trunk tilt beyond which the robot counts as fallen, rad.
    pub fall_tilt: f64,
    /// The robot counts as fallen when its CoM height drops below this
    /// fraction of its nominal standing height.
    pub fall_height_fraction: f64,
    /// Joint angles of the initial standing pose, rad. `None`: the standing
    /// pose of the shared robot description.
    pub standing: Option<Legs>,
    /// Sensor imperfections.
    pub noise: SensorNoise,
    /// Initial clearance of the soles above the ground, m (0: standing on it;
    /// > 0 drops the robot, e.g. to check pushes without contacts).
    pub drop_height: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            urdf: capstep_model_urdf(),
            robot_config: None,
            physics_hz: 1000.0,
            control_hz: 100.0,
            kp: 400.0,
            kd: 4.0,
            effort: None,
            solver_iterations: 4,
            pgs_iterations: 4,
            friction: 1.0,
            contact_hz: 500.0,
            gravity: 9.81,
            fall_tilt: std::f64::consts::FRAC_PI_4,
            fall_height_fraction: 0.5,
            standing: None,
            noise: SensorNoise::default(),
            drop_height: 0.0,
        }
    }
}

/// Path of the shared robot description `model/robot.urdf`.
pub fn capstep_model_urdf() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../model/robot.urdf"))
}

impl SimConfig {
    /// Physics steps per control period, checked to be a whole number ≥ 1.
    pub fn steps_per_cycle(&self) -> Result<usize, SimError> {
        let bad = |m: String| Err(SimError::Config(m));
        if !(self.physics_hz.is_finite() && self.physics_hz > 0.0) {
            return bad(format!(
                "physics rate must be > 0 Hz, got {}",
                self.physics_hz
            ));
        }
        if !(self.control_hz.is_finite() && self.control_hz > 0.0) {
            return bad(format!(
                "control rate must be > 0 Hz, got {}",
                self.control_hz
            ));
        }
        let n = self.physics_hz / self.control_hz;
        let r = n.round();
        if r < 1.0 || (n - r).abs() > 1e-9 * n.max(1.0) {
            return bad(format!(
                "the control period (1/{} s) must be a whole number of physics steps (1/{} s); \
                 physics_hz / control_hz = {n}",
                self.control_hz, self.physics_hz
            ));
        }
        Ok(r as usize)
    }

    /// Checks every parameter; the error says which one is wrong.
    pub fn validate(&self) -> Result<(), SimError> {
        self.steps_per_cycle()?;
        let check = |ok: bool, what: &str, v: f64| {
            if ok {
                Ok(())
            } else {
                Err(SimError::Config(format!("{what} out of range: {v}")))
            }
        };
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(nonneg(self.kp), "kp (N·m/rad)", self.kp)?;
        check(nonneg(self.kd), "kd (N·m·s/rad)", self.kd)?;
        if let Some(e) = self.effort {
            check(nonneg(e), "effort (N·m)", e)?;
        }
        check(
            self.solver_iterations >= 1,
            "solver_iterations",
            self.solver_iterations as f64,
        )?;
        check(
            self.pgs_iterations >= 1,
            "pgs_iterations",
            self.pgs_iterations as f64,
        )?;
        check(nonneg(self.friction), "friction", self.friction)?;
        check(
            self.contact_hz.is_finite() && self.contact_hz > 0.0,
            "contact_hz (Hz)",
            self.contact_hz,
        )?;
        check(nonneg(self.gravity), "gravity (m/s²)", self.gravity)?;
        check(
            nonneg(self.drop_height),
            "drop_height (m)",
            self.drop_height,
        )?;
        check(
            self.fall_tilt > 0.0 && self.fall_tilt <= std::f64::consts::PI,
            "fall_tilt (rad)",
            self.fall_tilt,
        )?;
        check(
            self.fall_height_fraction > 0.0 && self.fall_height_fraction < 1.0,
            "fall_height_fraction",
            self.fall_height_fraction,
        )?;
        let n = &self.noise;
        for (v, what) in [
            (n.q_std, "noise.q_std"),
            (n.qd_std, "noise.qd_std"),
            (n.q_quantum, "noise.q_quantum"),
            (n.gyro_std, "noise.gyro_std"),
            (n.accel_std, "noise.accel_std"),
            (n.cop_std, "noise.cop_std"),
        ] {
            check(nonneg(v), what, v)?;
        }
        if let Some(s) = &self.standing {
            if !s.is_finite() {
                return Err(SimError::Config(
                    "standing pose has a non-finite angle".into(),
                ));
            }
        }
        Ok(())
    }

    /// Physics time step, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.physics_hz
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_period_must_be_whole_physics_steps() {
        let mut c = SimConfig::default();
        assert_eq!(c.steps_per_cycle().unwrap(), 10);
        c.physics_hz = 500.0;
        c.control_hz = 125.0;
        assert_eq!(c.steps_per_cycle().unwrap(), 4);
        c.control_hz = 150.0;
        assert!(matches!(c.steps_per_cycle(), Err(SimError::Config(_))));
        c.control_hz = 1000.0;
        assert!(c.steps_per_cycle().is_err(), "control faster than physics");
        c.control_hz = 0.0;
        assert!(c.steps_per_cycle().is_err());
    }

    #[test]
    fn validate_rejects_bad_values() {
        let mut c = SimConfig::default();
        c.validate().unwrap();
        c.kp = -1.0;
        assert!(c.validate().is_err());
        c.kp = 100.0;
        c.noise.q_std = f64::NAN;
        assert!(c.validate().is_err());
    }
}

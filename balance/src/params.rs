//! Balance parameters: the configuration of paper §VI–VII plus the robot's
//! abilities as bounds. Config names are the paper's symbols.
//!
//! Defaults suit the 13.5 kg humanoid with its CoM/hip height 0.55 m and a
//! 0.20 m × 0.10 m foot.

use serde::{Deserialize, Serialize};

/// Which control law [`crate::Balance`] evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Law {
    /// The paper's equations (10)–(24) literally (bounds still applied).
    Paper,
    /// capstep's improved law (see `lateral.rs`, `sagittal.rs`, `nominal.rs`).
    #[default]
    Capstep,
}

/// Parameters of the balance controller. Every field has a default; unknown
/// keys are rejected. Lateral quantities are given for a right-foot support
/// (λ = +1, the CoM passes at +y, the foot's inner edge is at +y) and mirrored
/// for the left foot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Pendulum constant C = sqrt(g / h_CoM), 1/s, eq. (1). Default
    /// sqrt(9.81 / 0.55) = 4.2233.
    #[serde(rename = "C")]
    pub c: f64,
    /// Lateral CoM distance from the support foot at the step apex α, m
    /// (Fig. 4). Default 0.05.
    pub alpha: f64,
    /// capstep: α while walking sideways, m. α falls linearly from `alpha` at
    /// V_y = 0 to this at |V_y| ≥ `vy_sideways` (cf. ξ of eq. (14)). None
    /// (default): α at every V_y. See [`Params::alpha_at`].
    pub alpha_sideways: Option<f64>,
    /// capstep: |V_y| from which α is `alpha_sideways`, m/s. Default 0.05.
    pub vy_sideways: f64,
    /// Lateral support-exchange location δ at V_y = 0, m. Default 0.08: feet
    /// 0.16 m apart, nominal step time 2τ = 0.496 s.
    pub delta: f64,
    /// Lateral support-exchange location ω at |V_y| = V_y^max, m, eq. (14).
    /// Default 0.11. Used by the paper law; capstep solves ξ for the commanded
    /// V_y instead (see `nominal.rs`).
    pub omega: f64,
    /// Sagittal CoM velocity σ at the apex for V_x = V_x^max, m/s, eqs. (12),
    /// (13). Default 0.2515 = V_x^max · Cτ / sinh(Cτ) with τ of (15) at ξ = δ:
    /// then the mean walking speed (stride 2 s_x per 2τ) equals V_x.
    pub sigma: f64,
    /// Largest sagittal walking velocity V_x^max, m/s. Default 0.3.
    pub vx_max: f64,
    /// Largest lateral walking velocity V_y^max, m/s. Default 0.15.
    pub vy_max: f64,
    /// Largest turning velocity V_θ^max, rad/s. Default 0.5.
    pub vtheta_max: f64,
    /// Sagittal ZMP offset bounds [min, max] from the foot centre, m. Default
    /// [−0.05, 0.07]: heel and toe of the 0.20 m foot less a margin.
    pub zmp_x: [f64; 2],
    /// Lateral ZMP offset bounds [outer, inner] from the foot centre for a
    /// right-foot support, m (mirrored for the left foot). Default
    /// [−0.035, 0.035]: the 0.10 m wide foot less a margin.
    pub zmp_y: [f64; 2],
    /// Sagittal footstep bounds [min, max] on F_x (next foot relative to the
    /// CoM at T), m: the leg's reach. Default [−0.15, 0.15].
    pub step_x: [f64; 2],
    /// Lateral foot separation bounds [min, max] of the next foot from the
    /// support foot, λ·(c_y(T) + F_y), m. Default [0.06, 0.30]: the feet do
    /// not collide and stay within the hip's reach.
    pub step_y: [f64; 2],
    /// Largest heading change of one footstep |f_θ|, rad. Default 0.5.
    pub theta_max: f64,
    /// Minimum step time, s: the swing leg's ability. After an observed support
    /// exchange, T is at least this minus the time since. Default 0.15.
    pub t_min: f64,
    /// Lateral-ZMP inhibition window around the support exchange, m: for
    /// |c_y − s_y| below it the singular eq. (16) is not used (paper §VII-A).
    /// Default 0.01 (≈ 0.02 s of nominal lateral motion).
    pub zmp_y_inhibit: f64,
    /// capstep: least distance of the lateral pivot from the lateral capture
    /// point (on the support-foot side), m, so that the CoM turns back and
    /// reaches s_y. Default 0.005.
    pub cp_margin: f64,
    /// capstep: longest step time the lateral ZMP may plan for, s. Default
    /// 1.0 (two nominal steps).
    pub t_max: f64,
    /// capstep: the lateral ZMP keeps the CoM from reaching s_y sooner than
    /// `t_min` less `t_min_hold_lead` after the exchange, so that a step held
    /// by `t_min` does not overshoot s_y (see [`crate::lateral::hold`]).
    /// Default false. Lateral pushes then recover sooner and sagittal ones
    /// later (BENCHMARKS.md).
    pub t_min_hold: bool,
    /// capstep: the lead of `t_min_hold`, s. Default 0.
    pub t_min_hold_lead: f64,
    /// capstep: `t_min_hold` acts only on a plan that reaches s_y more than
    /// this before the hold time, s: a step after a lateral disturbance, and
    /// not most undisturbed steps, which end a little before `t_min` on
    /// early contact. Default 0.
    pub t_min_hold_margin: f64,
    /// capstep: walk V at the robot's own cadence. The nominal stride for V
    /// assumes the nominal step duration; when the steps actually taken are
    /// shorter (a stiff robot steps early), the nominal is computed for
    /// V · T̄ / T_step, T̄ the mean duration of the last `cadence_steps`
    /// steps, so the mean speed stays V. 0 (default): off.
    pub cadence_steps: u32,
    /// capstep: gain of the odometry trim of V per gait cycle (two steps),
    /// 1: the walked velocity, measured from the CoM's jump between the feet
    /// at each support exchange, is driven to V (`trim.rs`). 0 (default): off.
    pub trim_gain: f64,
    /// The control law. Default capstep.
    pub law: Law,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            c: (9.81f64 / 0.55).sqrt(),
            alpha: 0.05,
            alpha_sideways: None,
            vy_sideways: 0.05,
            delta: 0.08,
            omega: 0.11,
            sigma: 0.251_473_558_983_932_9,
            vx_max: 0.3,
            vy_max: 0.15,
            vtheta_max: 0.5,
            zmp_x: [-0.05, 0.07],
            zmp_y: [-0.035, 0.035],
            step_x: [-0.15, 0.15],
            step_y: [0.06, 0.30],
            theta_max: 0.5,
            t_min: 0.15,
            zmp_y_inhibit: 0.01,
            cp_margin: 0.005,
            t_max: 1.0,
            t_min_hold: false,
            t_min_hold_lead: 0.0,
            t_min_hold_margin: 0.0,
            cadence_steps: 0,
            trim_gain: 0.0,
            law: Law::Capstep,
        }
    }
}

/// A parameter that is out of its domain, by config name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{key}`: {reason}")]
pub struct ParamError {
    pub key: &'static str,
    pub reason: &'static str,
}

impl Params {
    /// Checks every parameter's domain. A valid set yields finite outputs.
    pub fn validate(&self) -> Result<(), ParamError> {
        let err = |key, reason| Err(ParamError { key, reason });
        let pos = [
            ("C", self.c),
            ("alpha", self.alpha),
            ("vx_max", self.vx_max),
            ("vy_max", self.vy_max),
            ("vtheta_max", self.vtheta_max),
            ("t_max", self.t_max),
            ("vy_sideways", self.vy_sideways),
            ("alpha_sideways", self.alpha_sideways.unwrap_or(self.alpha)),
        ];
        for (key, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return err(key, "must be finite and > 0");
            }
        }
        let nonneg = [
            ("sigma", self.sigma),
            ("theta_max", self.theta_max),
            ("t_min", self.t_min),
            ("zmp_y_inhibit", self.zmp_y_inhibit),
            ("cp_margin", self.cp_margin),
            ("t_min_hold_lead", self.t_min_hold_lead),
            ("t_min_hold_margin", self.t_min_hold_margin),
        ];
        for (key, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, "must be finite and >= 0");
            }
        }
        if !(self.delta.is_finite() && self.delta > self.alpha) {
            return err("delta", "must be finite and > alpha");
        }
        if self.alpha_sideways.is_some_and(|a| a >= self.delta) {
            return err("alpha_sideways", "must be < delta");
        }
        if !(self.omega.is_finite() && self.omega >= self.delta) {
            return err("omega", "must be finite and >= delta");
        }
        let ranges = [
            ("zmp_x", self.zmp_x),
            ("zmp_y", self.zmp_y),
            ("step_x", self.step_x),
            ("step_y", self.step_y),
        ];
        for (key, [lo, hi]) in ranges {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return err(key, "must be [min, max], finite, min <= max");
            }
        }
        if !(self.trim_gain.is_finite() && (0.0..=1.0).contains(&self.trim_gain)) {
            return err("trim_gain", "must be finite, in [0, 1]");
        }
        if self.cadence_steps as usize > crate::cadence::MAX_STEPS {
            return err("cadence_steps", "must be at most 8");
        }
        if !(self.zmp_y[0] <= 0.0 && self.zmp_y[1] >= 0.0) {
            return err("zmp_y", "must contain 0 (the foot centre)");
        }
        if !(self.zmp_x[0] <= 0.0 && self.zmp_x[1] >= 0.0) {
            return err("zmp_x", "must contain 0 (the foot centre)");
        }
        Ok(())
    }

    /// α for the lateral command `vy` (capstep): `alpha` on the spot, linear
    /// in |V_y| down to `alpha_sideways` at `vy_sideways`. On the spot the
    /// apex is placed for the robot's real cadence (δ/α sets the nominal step
    /// time, eq. (15)); walking sideways the smaller α keeps the stride of
    /// `nominal::xi_tracking`. The paper law uses `alpha` throughout.
    pub fn alpha_at(&self, vy: f64) -> f64 {
        match (self.law, self.alpha_sideways) {
            (Law::Capstep, Some(a1)) => {
                let r = (vy.abs() / self.vy_sideways).min(1.0);
                self.alpha + r * (a1 - self.alpha)
            }
            _ => self.alpha,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_consistent() {
        let p = Params::default();
        p.validate().unwrap();
        assert!((p.c - 4.2233).abs() < 1e-4);
        // σ makes the mean speed 2 s_x / 2τ equal V_x^max, eqs. (12), (15).
        let ct = (p.delta / p.alpha).acosh();
        let sx = p.sigma / p.c * ct.sinh();
        assert!((sx / (ct / p.c) - p.vx_max).abs() < 1e-12);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_rejected() {
        let e = serde_json::from_str::<Params>(r#"{"alhpa": 0.05}"#).unwrap_err();
        assert!(e.to_string().contains("alhpa"), "{e}");
        let p: Params = serde_json::from_str(r#"{"C": 3.5, "law": "paper"}"#).unwrap();
        assert_eq!((p.c, p.law, p.alpha), (3.5, Law::Paper, 0.05));
        let p: Params = serde_json::from_str(r#"{"delta": 0.04}"#).unwrap();
        assert_eq!(p.validate().unwrap_err().key, "delta");
        let p: Params = serde_json::from_str(r#"{"zmp_y": [0.02, -0.02]}"#).unwrap();
        assert_eq!(p.validate().unwrap_err().key, "zmp_y");
    }
}

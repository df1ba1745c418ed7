//! Balance parameters: the configuration of paper §VI–VII plus the robot's
//! abilities as bounds. Config names are the paper's symbols.
//!
//! Defaults are the shipped robot's profile (`[process.balance.params]` of
//! `launch.toml`): the builtin 13.5 kg humanoid (`capstep_model`), its
//! standing CoM 0.555 m above the soles, a 0.20 m × 0.10 m foot.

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
    /// Pendulum constant C = sqrt(g / h_CoM), 1/s, eq. (1). Default 4.2032 =
    /// sqrt(9.81 / h), h = 0.555 m the builtin robot's standing CoM height
    /// above the sole (`Robot::builtin().standing_com_over_left_sole().z`).
    #[serde(rename = "C")]
    pub c: f64,
    /// Lateral CoM distance from the support foot at the step apex α, m
    /// (Fig. 4). Default 0.075.
    pub alpha: f64,
    /// Lateral support-exchange location δ at V_y = 0, m. Default 0.09: feet
    /// 0.18 m apart, nominal step time 2τ = 2 acosh(δ/α) / C = 0.296 s,
    /// eq. (15).
    pub delta: f64,
    /// Lateral support-exchange location ω at |V_y| = V_y^max, m, eq. (14).
    /// Default 0.11. Used by the paper law; capstep solves ξ for the commanded
    /// V_y instead (see `nominal.rs`).
    pub omega: f64,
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
    /// exchange, T is at least this minus the time since. Default 0.25.
    pub t_min: f64,
    /// Lateral-ZMP inhibition window around the support exchange, m: for
    /// |c_y − s_y| below it the singular eq. (16) is not used (paper §VII-A;
    /// capstep's law fades it out over this distance instead). Default 0.02,
    /// the last ~0.1 s before the exchange walking on the spot: measured
    /// against 0.01–0.03 in the pipeline (BENCHMARKS.md, "The paper's gait"),
    /// the smallest window at which the undisturbed walk keeps z_y at rest in
    /// every direction, with no fall over the noise seeds.
    pub zmp_y_inhibit: f64,
    /// capstep: least distance of the lateral pivot from the lateral capture
    /// point (on the support-foot side), m, so that the CoM turns back and
    /// reaches s_y. Default 0.005.
    pub cp_margin: f64,
    /// capstep: longest step time, s: the lateral ZMP brings the support
    /// exchange by this long after the last one (when the time since it is
    /// known). Default 1.0.
    pub t_max: f64,
    /// The control law. Default capstep.
    pub law: Law,
}

impl Default for Params {
    /// The shipped robot's profile, the values of `launch.toml`.
    fn default() -> Self {
        Self {
            // sqrt(9.81 / h), h = 0.5553 m: the builtin robot's standing CoM
            // height above the sole (checked by a test below).
            c: 4.2032,
            alpha: 0.075,
            delta: 0.09,
            omega: 0.11,
            vx_max: 0.3,
            vy_max: 0.15,
            vtheta_max: 0.5,
            zmp_x: [-0.05, 0.07],
            zmp_y: [-0.035, 0.035],
            step_x: [-0.15, 0.15],
            step_y: [0.06, 0.30],
            theta_max: 0.5,
            t_min: 0.25,
            zmp_y_inhibit: 0.02,
            cp_margin: 0.005,
            t_max: 1.0,
            law: Law::Capstep,
        }
    }
}

/// Keys that balance parameters once had: compensations retired once the
/// motion layer's torque feed-forward made them unnecessary (`alpha_sideways`,
/// `vy_sideways`, `t_min_hold`, `t_min_hold_lead`, `t_min_hold_margin`,
/// `cadence_steps`, `trim_gain`), and σ, now derived ([`Params::sigma`]). A
/// launch file or `balance-eval` line naming one is rejected like any unknown
/// key; only the params recorded in older logs, which list them, are read
/// without them ([`Params::from_recorded_json`]).
pub const RETIRED_KEYS: &[&str] = &[
    "sigma",
    "alpha_sideways",
    "vy_sideways",
    "t_min_hold",
    "t_min_hold_lead",
    "t_min_hold_margin",
    "cadence_steps",
    "trim_gain",
];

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
        ];
        for (key, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return err(key, "must be finite and > 0");
            }
        }
        let nonneg = [
            ("theta_max", self.theta_max),
            ("t_min", self.t_min),
            ("zmp_y_inhibit", self.zmp_y_inhibit),
            ("cp_margin", self.cp_margin),
        ];
        for (key, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, "must be finite and >= 0");
            }
        }
        if !(self.delta.is_finite() && self.delta > self.alpha) {
            return err("delta", "must be finite and > alpha");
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
        if !(self.zmp_y[0] <= 0.0 && self.zmp_y[1] >= 0.0) {
            return err("zmp_y", "must contain 0 (the foot centre)");
        }
        if !(self.zmp_x[0] <= 0.0 && self.zmp_x[1] >= 0.0) {
            return err("zmp_x", "must contain 0 (the foot centre)");
        }
        Ok(())
    }

    /// Parameters recorded in a log (JSON object): [`RETIRED_KEYS`] are
    /// dropped, so that logs written before their removal still replay (with
    /// the retired behaviour off, σ derived); any other unknown key is an
    /// error.
    pub fn from_recorded_json(json: &str) -> serde_json::Result<Params> {
        capstep_interfaces::config::from_recorded_json(json, RETIRED_KEYS)
    }

    /// Sagittal CoM velocity σ at the apex for V_x = V_x^max, m/s, eqs. (12),
    /// (13): σ = V_x^max · Cτ / sinh(Cτ) with τ = acosh(δ/α) / C, eq. (15) at
    /// ξ = δ. Then the mean walking speed of the V_y = 0 gait, stride 2 s_x
    /// (eq. (12)) per step time 2τ, equals V_x. Cτ = acosh(δ/α) does not
    /// depend on C. Derived, not configured.
    pub fn sigma(&self) -> f64 {
        let ct = (self.delta / self.alpha).acosh();
        self.vx_max * ct / ct.sinh()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_consistent() {
        let p = Params::default();
        p.validate().unwrap();
        // σ makes the mean speed 2 s_x / 2τ equal V_x^max, eqs. (12), (15).
        let ct = (p.delta / p.alpha).acosh();
        let sx = p.sigma() / p.c * ct.sinh();
        assert!((sx / (ct / p.c) - p.vx_max).abs() < 1e-12);
        // The value stored before σ was derived, for α = 0.05, δ = 0.08.
        let old = Params {
            alpha: 0.05,
            delta: 0.08,
            ..p
        };
        assert_eq!(old.sigma(), 0.251_473_558_983_932_9);
    }

    #[test]
    fn default_c_is_the_builtin_robots_pendulum_constant() {
        let h = capstep_model::robot::Robot::builtin()
            .standing_com_over_left_sole()
            .z;
        let c = (9.81 / h).sqrt();
        assert!((Params::default().c - c).abs() < 1e-3, "C {c}, h {h}");
    }

    #[test]
    fn unknown_keys_and_bad_values_are_rejected() {
        let e = serde_json::from_str::<Params>(r#"{"alhpa": 0.05}"#).unwrap_err();
        assert!(e.to_string().contains("alhpa"), "{e}");
        let p: Params = serde_json::from_str(r#"{"C": 3.5, "law": "paper"}"#).unwrap();
        assert_eq!((p.c, p.law, p.alpha), (3.5, Law::Paper, 0.075));
        let p: Params = serde_json::from_str(r#"{"delta": 0.04}"#).unwrap();
        assert_eq!(p.validate().unwrap_err().key, "delta");
        let p: Params = serde_json::from_str(r#"{"zmp_y": [0.02, -0.02]}"#).unwrap();
        assert_eq!(p.validate().unwrap_err().key, "zmp_y");
    }

    #[test]
    fn retired_keys_are_unknown_keys() {
        for key in RETIRED_KEYS {
            let e = serde_json::from_str::<Params>(&format!(r#"{{"{key}": 1}}"#)).unwrap_err();
            assert!(e.to_string().contains("unknown field"), "{key}: {e}");
        }
        let keys = serde_json::to_value(Params::default()).unwrap();
        assert_eq!(keys.as_object().unwrap().len(), 17);
    }

    #[test]
    fn recorded_params_of_older_logs_are_read_without_the_retired_keys() {
        let old = r#"{"C": 4.4, "sigma": 0.25, "trim_gain": 0.5, "cadence_steps": 2,
            "t_min_hold": true, "alpha_sideways": 0.05, "vy_sideways": 0.05,
            "t_min_hold_lead": 0.0, "t_min_hold_margin": 0.05, "alpha": 0.065}"#;
        let p = Params::from_recorded_json(old).unwrap();
        assert_eq!((p.c, p.alpha, p.delta), (4.4, 0.065, 0.09));
        assert!(Params::from_recorded_json(r#"{"alhpa": 1}"#).is_err());
        assert!(Params::from_recorded_json("3").is_err());
    }
}

//! Turning: the heading f_θ of the next footstep from V_θ. The paper gives no
//! formula; capstep (both laws) turns like common walking engines:
//!
//! - the feet open only when the swing leg is on the turning side
//!   (V_θ > 0, turning left: the left leg swings while the right foot
//!   supports, λ = +1 = sgn(V_θ)); the next footstep is then rotated by
//!   `f_θ = 2 V_θ T_step` relative to the support foot, bounded to
//!   `theta_max`;
//! - on the other step the swing foot closes, parallel to the support foot
//!   (`f_θ = 0`).
//!
//! Two steps of nominal duration T_step then turn the robot by 2 V_θ T_step:
//! the mean heading rate is V_θ, and the feet never cross their heading.

use crate::params::Params;

/// Heading of the next footstep relative to the support foot, rad.
pub fn footstep_heading(p: &Params, lambda: f64, v_theta: f64, t_step: f64) -> f64 {
    let opening = v_theta != 0.0 && lambda == v_theta.signum();
    if opening {
        (2.0 * v_theta * t_step).clamp(-p.theta_max, p.theta_max)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opens_only_towards_the_turn() {
        let p = Params::default();
        assert!((footstep_heading(&p, 1.0, 0.3, 0.5) - 0.3).abs() < 1e-15);
        assert_eq!(footstep_heading(&p, -1.0, 0.3, 0.5), 0.0);
        assert!((footstep_heading(&p, -1.0, -0.2, 0.5) + 0.2).abs() < 1e-15);
        assert_eq!(footstep_heading(&p, 1.0, -0.2, 0.5), 0.0);
        assert_eq!(footstep_heading(&p, 1.0, 5.0, 0.5), p.theta_max);
    }
}

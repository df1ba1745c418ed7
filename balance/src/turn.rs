//! Turning: the heading f_θ of the next footstep from V_θ. The paper gives no
//! formula; capstep (both laws) turns like common walking engines:
//!
//! - the feet open only when the swing leg is on the turning side
//!   (V_θ > 0, turning left: the left leg swings while the right foot
//!   supports, λ = +1 = sgn(V_θ)); the next footstep is then rotated by
//!   `f_θ = V_θ (T_prev + T_cur)` relative to the support foot, bounded to
//!   `theta_max`, with T_prev the duration of the previous step and T_cur
//!   that of the current one (time since the exchange plus T); 2 T_step
//!   when they are not known;
//! - on the other step the swing foot closes, parallel to the support foot
//!   (`f_θ = 0`).
//!
//! Every two steps the robot then turns by V_θ times their duration: the
//! heading rate is V_θ even when the rotation of the CoM velocity into the
//! new support frame lengthens the steps, and the feet never toe in.

use crate::params::Params;

/// Heading of the next footstep relative to the support foot, rad.
/// `pair` is the duration of the two steps, s.
pub fn footstep_heading(p: &Params, lambda: f64, v_theta: f64, pair: f64) -> f64 {
    let opening = v_theta != 0.0 && lambda == v_theta.signum();
    if opening {
        (v_theta * pair).clamp(-p.theta_max, p.theta_max)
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
        assert!((footstep_heading(&p, 1.0, 0.3, 1.0) - 0.3).abs() < 1e-15);
        assert_eq!(footstep_heading(&p, -1.0, 0.3, 0.5), 0.0);
        assert!((footstep_heading(&p, -1.0, -0.2, 1.0) + 0.2).abs() < 1e-15);
        assert_eq!(footstep_heading(&p, 1.0, -0.2, 0.5), 0.0);
        assert_eq!(footstep_heading(&p, 1.0, 5.0, 0.5), p.theta_max);
    }
}

//! The lateral capturability bound: the largest lateral push that any
//! sequence of steps can capture in the pendulum of eq. (1), under the
//! limits the balance layer has. A bound on every law, not a controller.
//!
//! Model: walking on the spot (V = 0), the CoM on its nominal orbit
//! u(t) = α cosh(C (t − τ_δ)) (eq. (15)), u the lateral distance from the
//! support foot towards the swing foot ("outward", +λ y of S). A push at
//! time t after the exchange changes u̇ by ±Δv. From then on the capture
//! point b = u + u̇ / C (the divergent component of the LIP) moves as
//! b(t) = p + (b₀ − p) e^{C t} about a fixed pivot p (Koolen et al., 2012,
//! "Capturability-based analysis of legged locomotion"). The limits: the
//! pivot within the sole, `zmp_y`; the feet `step_y` apart, the swing foot
//! never crossing; each step at least `t_min` long; instant exchanges.
//!
//! The best any controller can do is greedy: every pivot and every foot
//! at the limit that turns b back (b₁ = p + (b₀ − p) e^{Ct} falls as p
//! moves towards b₀), and every step as short as allowed while b runs away.
//! The push is captured when b comes within reach of a placed foot's pivots.

use capstep_model::lip;

use crate::params::Params;

/// The direction of a lateral push, relative to the support foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Towards and over the support foot (the swing foot would have to cross).
    Inward,
    /// Towards the swing foot.
    Outward,
}

/// Steps after which a push not yet captured counts as a fall: N-step
/// capturability converges well before (each step multiplies the capture
/// point's lead by e^{C t_min} ≈ 3, the feet gain step_y[1] − step_y[0] per
/// two steps).
pub const MAX_STEPS: usize = 12;

/// The nominal lateral state (u, u̇) at `t` s after an exchange on the spot:
/// u = α cosh(C (t − τ_δ)), τ_δ from eq. (15) with ξ = δ.
pub fn nominal_lateral(p: &Params, t: f64) -> (f64, f64) {
    let tau = crate::nominal::half_time(p, p.delta);
    let ct = p.c * (t - tau);
    (p.alpha * ct.cosh(), p.alpha * p.c * ct.sinh())
}

/// Whether a lateral push of `dv` m/s at `t` s after the exchange (walking
/// on the spot) can be captured within `n` steps by any step sequence
/// within the limits (N-step capturability).
pub fn capturable(p: &Params, t: f64, side: Side, dv: f64, n: usize) -> bool {
    let (u, ud) = nominal_lateral(p, t);
    // Work along w, the push's direction: w = −u inward, +u outward.
    let sign = match side {
        Side::Inward => -1.0,
        Side::Outward => 1.0,
    };
    let mut b = sign * lip::capture_point(p.c, u, ud + sign * dv);
    // A foot's pivot furthest towards +w: its inner edge (zmp_y[1] from its
    // centre) when its swing foot lies towards +w, else its outer edge.
    let far_edge = |w_foot: f64, swing_ahead: bool| {
        if swing_ahead {
            w_foot + p.zmp_y[1]
        } else {
            w_foot - p.zmp_y[0]
        }
    };
    // The support foot at w = 0; its swing foot lies towards +u, which is
    // +w for an outward push.
    let mut foot = 0.0;
    let mut swing_ahead = side == Side::Outward;
    let mut t_left = (p.t_min - t).max(0.0);
    for _ in 0..=n {
        let hi = far_edge(foot, swing_ahead);
        if b <= hi {
            // A pivot of this foot at b holds the CoM; short of b, the CoM
            // turns back towards −w, where the walk's next steps are.
            return true;
        }
        // b runs away towards +w: the pivot at hi, the step as short as allowed.
        b = hi + (b - hi) * (p.c * t_left).exp();
        // The swing foot lands as far towards +w as the separation allows:
        // ahead of the support foot by step_y[1], or, when it lies behind
        // (towards −w), no closer than step_y[0] to it.
        foot += if swing_ahead {
            p.step_y[1]
        } else {
            -p.step_y[0]
        };
        swing_ahead = !swing_ahead;
        t_left = p.t_min;
    }
    false
}

/// The largest lateral push (m/s) capturable within `n` steps at `t` s after
/// the exchange, by bisection to `resolution` on [0, `cap`].
pub fn lateral_limit(p: &Params, t: f64, side: Side, n: usize, cap: f64, resolution: f64) -> f64 {
    crate::push::largest(|dv| capturable(p, t, side, dv, n), cap, resolution)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nominal_orbit_has_its_apex_at_alpha_and_exchanges_at_delta() {
        let p = Params::default();
        let tau = crate::nominal::half_time(&p, p.delta);
        let (u0, ud0) = nominal_lateral(&p, 0.0);
        assert!((u0 - p.delta).abs() < 1e-12);
        let n = crate::nominal::nominal(&p, 1.0, [0.0; 3]);
        assert!((ud0 + n.s[3]).abs() < 1e-12, "enters at −ṡ_y: {ud0}");
        let (ua, uda) = nominal_lateral(&p, tau);
        assert!((ua - p.alpha).abs() < 1e-12 && uda.abs() < 1e-12);
    }

    #[test]
    fn an_outward_push_in_one_step_matches_the_capture_point_formula() {
        // b₁ = p₁ + (b₀ − p₁) e^{C T₁} must reach the landed foot's outer
        // pivot step_y[1] − zmp_y[0]; solved for Δv in closed form.
        let p = Params::default();
        let t = 0.03;
        let (u, ud) = nominal_lateral(&p, t);
        let p1 = p.zmp_y[1];
        let reach = p.step_y[1] - p.zmp_y[0];
        let e = (p.c * (p.t_min - t)).exp();
        let dv = (p1 + (reach - p1) / e - u) * p.c - ud;
        let one = lateral_limit(&p, t, Side::Outward, 1, 2.0, 1e-9);
        assert!((one - dv).abs() < 1e-8, "{one} vs {dv}");
        // More steps (the old foot behind, then the next far out) capture more.
        assert!(lateral_limit(&p, t, Side::Outward, MAX_STEPS, 2.0, 1e-9) > one + 0.005);
    }

    #[test]
    fn an_inward_push_needs_the_crossing_free_step_first() {
        // No 1-step capture beyond the sole: the swing foot lands behind
        // (step_y[0] from the support foot), then the old support foot steps
        // out by step_y[1]. The two-step bound in closed form.
        let p = Params::default();
        let (u, ud) = nominal_lateral(&p, 0.0);
        let e = (p.c * p.t_min).exp();
        let p1 = -p.zmp_y[0];
        let p2 = -p.step_y[0] + p.zmp_y[1];
        let reach = -p.step_y[0] + p.step_y[1] - p.zmp_y[0];
        let b0 = p1 + ((reach - p2) / e + p2 - p1) / e;
        let dv = (b0 + u) * p.c + ud;
        let two = lateral_limit(&p, 0.0, Side::Inward, 2, 2.0, 1e-9);
        assert!((two - dv).abs() < 1e-8, "{two} vs {dv}");
        let one = lateral_limit(&p, 0.0, Side::Inward, 1, 2.0, 1e-9);
        assert!(one < two, "{one} vs {two}");
    }

    #[test]
    fn shorter_steps_and_wider_soles_capture_more() {
        let p = Params::default();
        for side in [Side::Inward, Side::Outward] {
            let base = lateral_limit(&p, 0.03, side, MAX_STEPS, 2.0, 1e-4);
            let quick = Params { t_min: 0.2, ..p };
            let wide = Params {
                zmp_y: [-0.05, 0.05],
                ..p
            };
            assert!(lateral_limit(&quick, 0.03, side, MAX_STEPS, 2.0, 1e-4) > base + 0.01);
            assert!(lateral_limit(&wide, 0.03, side, MAX_STEPS, 2.0, 1e-4) > base + 0.01);
        }
    }
}

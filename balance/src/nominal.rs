//! The nominal support-exchange state s, paper §VI, eqs. (10)–(15).
//!
//! Frame: S of the current support foot (x forward, y left), m and m/s.

use crate::params::{Law, Params};

/// The nominal (limit-cycle) quantities for one V and λ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nominal {
    /// Nominal support-exchange state s = (s_x, ṡ_x, s_y, ṡ_y) in S, eqs. (10)–(13).
    pub s: [f64; 4],
    /// Lateral support-exchange location ξ on the side of V_y, m, eq. (14)
    /// (capstep: solved for V_y, see [`xi_tracking`]).
    pub xi: f64,
    /// Half step time τ used by the sagittal law, s, eq. (15).
    pub tau: f64,
    /// Nominal duration of a step, s: 2τ (paper) or τ_δ + τ_ξ (capstep).
    pub t_step: f64,
}

/// Time from the apex (distance α) to the lateral location `y`, s: eq. (15)
/// with ξ replaced by `y`.
pub fn half_time(p: &Params, y: f64) -> f64 {
    (y / p.alpha).max(1.0).acosh() / p.c
}

/// ξ of eq. (14): linear in |V_y| from δ to ω.
pub fn xi_paper(p: &Params, vy: f64) -> f64 {
    p.delta + (vy.abs() / p.vy_max).min(1.0) * (p.omega - p.delta)
}

/// capstep's ξ: the support-exchange location whose gait has the mean lateral
/// velocity |V_y| = (ξ − δ) / (τ_δ + τ_ξ) (one step of each kind moves the
/// feet by 2(ξ − δ) in 2(τ_δ + τ_ξ)), capped so that the feet stay within
/// the separation bound, 2ξ ≤ `step_y[1]`. Newton's method on the convex,
/// increasing residual from the cap converges monotonically.
pub fn xi_tracking(p: &Params, vy: f64) -> f64 {
    let vy = vy.abs().min(p.vy_max);
    let cap = (0.5 * p.step_y[1]).max(p.delta);
    let t_delta = half_time(p, p.delta);
    let f = |xi: f64| xi - p.delta - vy * (t_delta + half_time(p, xi));
    if vy == 0.0 || f(cap) <= 0.0 {
        return if vy == 0.0 { p.delta } else { cap };
    }
    let mut xi = cap;
    for _ in 0..8 {
        let df = 1.0 - vy / (p.c * (xi * xi - p.alpha * p.alpha).sqrt());
        if df.is_nan() || df <= 0.0 {
            break;
        }
        let next = (xi - f(xi) / df).clamp(p.delta, cap);
        let done = (next - xi).abs() <= 1e-14 * xi;
        xi = next;
        if done {
            break;
        }
    }
    xi
}

/// sgn(V_y) as λ would have it, eq. (10); 0 when V_y = 0.
fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The nominal state for support sign `lambda` (±1) and the (already
/// bounded) velocity V = (V_x, V_y, V_θ).
pub fn nominal(p: &Params, lambda: f64, v: [f64; 3]) -> Nominal {
    let (vx, vy) = (v[0], v[1]);
    let xi = match p.law {
        Law::Paper => xi_paper(p, vy),
        Law::Capstep => xi_tracking(p, vy),
    };
    // (10) — the "λξ" there is ξ of (14).
    let sy = if lambda == sgn(vy) {
        lambda * xi
    } else {
        lambda * p.delta
    };
    // (11)
    let sy_dot = lambda * p.c * (sy * sy - p.alpha * p.alpha).max(0.0).sqrt();
    let ratio = vx / p.vx_max;
    let (tau, apex_v, t_step) = match p.law {
        // (15) and the apex velocity σ V_x / V_x^max of (12), (13), σ of
        // `Params::sigma`.
        Law::Paper => {
            let tau = half_time(p, xi);
            (tau, p.sigma() * ratio, 2.0 * tau)
        }
        // capstep: the sagittal half step is half of the real step duration
        // τ_δ + τ_ξ (so that z_x = 0 is a limit cycle for any V_y), and the
        // apex speed keeps the mean speed s_x / τ of the V_y = 0 gait.
        Law::Capstep => {
            let (td, tx) = (half_time(p, p.delta), half_time(p, xi));
            let tau = 0.5 * (td + tx);
            let mean = p.sigma() * ratio * sinhc(p.c * td);
            (tau, mean / sinhc(p.c * tau), td + tx)
        }
    };
    let ct = p.c * tau;
    // (12), (13)
    let sx = apex_v / p.c * ct.sinh();
    let sx_dot = apex_v * ct.cosh();
    Nominal {
        s: [sx, sx_dot, sy, sy_dot],
        xi,
        tau,
        t_step,
    }
}

/// sinh(x)/x, 1 at 0.
fn sinhc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        x.sinh() / x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_equations_10_to_15() {
        let p = Params {
            law: Law::Paper,
            ..Params::default()
        };
        let v = [0.15, 0.075, 0.0];
        let n = nominal(&p, 1.0, v);
        let (a, d) = (p.alpha, p.delta);
        let xi = d + 0.5 * (p.omega - d);
        assert!((n.xi - xi).abs() < 1e-15);
        assert!((n.s[2] - xi).abs() < 1e-15);
        assert!((n.s[3] - p.c * (xi * xi - a * a).sqrt()).abs() < 1e-12);
        let tau = ((xi / a) + ((xi / a).powi(2) - 1.0).sqrt()).ln() / p.c;
        assert!((n.tau - tau).abs() < 1e-12);
        assert!((n.s[0] - p.sigma() * 0.5 / p.c * (p.c * tau).sinh()).abs() < 1e-12);
        assert!((n.s[1] - p.sigma() * 0.5 * (p.c * tau).cosh()).abs() < 1e-12);
        // the other support leg exchanges at δ
        let n = nominal(&p, -1.0, v);
        assert_eq!(n.s[2], -d);
        assert!(n.s[3] < 0.0);
    }

    #[test]
    fn capstep_xi_gives_the_commanded_mean_lateral_speed() {
        let p = Params::default();
        for vy in [0.02, 0.05, 0.08] {
            let xi = xi_tracking(&p, vy);
            let mean = (xi - p.delta) / (half_time(&p, p.delta) + half_time(&p, xi));
            assert!((mean - vy).abs() < 1e-10, "vy {vy}: {mean}");
        }
        // saturates at the separation bound
        assert_eq!(xi_tracking(&p, 0.15), 0.15);
    }
}

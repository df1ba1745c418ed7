//! Lateral ZMP offset z_y (eq. 16) and step time T (eqs. 17–19).
//!
//! Computed in the mirrored lateral frame: every lateral quantity of S is
//! multiplied by λ, so that the CoM passes the support foot at +α, the
//! support exchange is at `s = λ s_y > 0` with `ṡ = λ ṡ_y ≥ 0`, "moving away
//! from the support foot" is ẏ > 0, and the ZMP bounds are
//! `[zl, zh] = zmp_y` (outer edge, inner edge).

use capstep_model::lip;

use crate::params::{Law, Params};

/// Lateral state in the mirrored frame: CoM `y`, `yd` relative to the support
/// foot centre; nominal exchange `s`, `sd`.
#[derive(Debug, Clone, Copy)]
pub struct Mirrored {
    pub y: f64,
    pub yd: f64,
    pub s: f64,
    pub sd: f64,
}

/// The lateral decision: ZMP offset (mirrored frame) and the step time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralPlan {
    /// Lateral ZMP offset from the foot centre, mirrored frame, m.
    pub z: f64,
    /// First time the CoM reaches s moving away from the support foot,
    /// eq. (17); `None` when it never does.
    pub t: Option<f64>,
}

/// The unbounded ZMP of eq. (16): the pivot from which the orbital energy (8)
/// of the current state equals that of the nominal exchange state. `None` in
/// the inhibition window |s − y| < `zmp_y_inhibit` (singularity of (16)).
pub fn zmp_eq16(p: &Params, m: &Mirrored) -> Option<f64> {
    let d = m.s - m.y;
    if d.is_nan() || d.abs() < p.zmp_y_inhibit || d == 0.0 {
        return None;
    }
    let c2 = p.c * p.c;
    let z = (c2 * (m.s * m.s - m.y * m.y) + m.yd * m.yd - m.sd * m.sd) / (2.0 * c2 * d);
    z.is_finite().then_some(z)
}

/// Eq. (17) with (18), (19): first time the CoM, with the pivot at `z`,
/// reaches `s` moving away from the support foot.
pub fn step_time(p: &Params, m: &Mirrored, z: f64) -> Option<f64> {
    lip::time_to_position_moving(p.c, m.y - z, m.yd, m.s - z, 1.0)
}

/// The paper's law: (16) bounded to the foot, inhibited (z = 0) near the
/// support exchange, then (17).
pub fn paper(p: &Params, m: &Mirrored) -> LateralPlan {
    let [zl, zh] = p.zmp_y;
    let z = zmp_eq16(p, m).map_or(0.0, |z| z.clamp(zl, zh));
    LateralPlan {
        z,
        t: step_time(p, m, z),
    }
}

/// capstep's law.
///
/// The exchange speed² at s with the pivot at z is linear in z,
/// `ẏ_T² = A − B z`, `A = ẏ² + C²(s² − y²)`, `B = 2C²(s − y)`; eq. (16) is its
/// root `ẏ_T = ṡ`. capstep
/// 1. minimises `(ẏ_T² − ṡ²)² + (B_w z)²` with `B_w = 2C²·zmp_y_inhibit`:
///    `z = B (A − ṡ²) / (B² + B_w²)` — eq. (16) away from the exchange, fading
///    smoothly to 0 near it instead of a hard inhibition window;
/// 2. keeps z where an exchange exists: the CoM turns back towards s only if
///    the pivot is below the lateral capture point `y + ẏ / C` (by
///    `cp_margin`), and reaches s within `t_max` (the time left until the
///    step's deadline, `Params::t_max` after the exchange) only if
///    `z ≤ (cp E + q / E − 2s) / (E + 1/E − 2)`, `E = e^{C t_max}`,
///    `q = y − ẏ / C` (position at t_max ≥ s, from (2));
/// 3. when no z in the foot satisfies 2 (a strong push towards the support
///    foot), puts the ZMP on the outer edge, the pivot that turns the CoM back
///    soonest (if the capture point lies beyond it, nothing does: the
///    controller then puts the next foot as close as `step_y` allows);
/// 4. when the CoM is already beyond s moving away, puts it on the inner edge
///    to slow the CoM until the (immediate) step.
///
/// The exchange-speed error that remains is absorbed by the step (21).
pub fn capstep(p: &Params, m: &Mirrored, t_max: f64) -> LateralPlan {
    let [zl, zh] = p.zmp_y;
    let c = p.c;
    let z = if m.y > m.s && m.yd >= 0.0 {
        zh
    } else {
        let c2 = c * c;
        let a = m.yd * m.yd + c2 * (m.s * m.s - m.y * m.y);
        let b = 2.0 * c2 * (m.s - m.y);
        let bw = 2.0 * c2 * p.zmp_y_inhibit;
        let denom = b * b + bw * bw;
        let z_reg = if denom > 0.0 {
            b * (a - m.sd * m.sd) / denom
        } else {
            0.0
        };
        let cp = lip::capture_point(c, m.y, m.yd);
        let q = lip::c2(c, m.y, m.yd);
        let e = (c * t_max.max(1e-3)).min(700.0).exp();
        let z_tmax = (cp * e + q / e - 2.0 * m.s) / (e + 1.0 / e - 2.0);
        let z_feasible = zh.min(cp - p.cp_margin).min(z_tmax);
        if z_feasible >= zl && z_reg.is_finite() {
            z_reg.clamp(zl, z_feasible)
        } else {
            zl
        }
    };
    LateralPlan {
        z,
        t: step_time(p, m, z),
    }
}

/// The lateral plan of the configured law; `t_max` is capstep's longest
/// acceptable step time (see [`capstep`]).
pub fn plan(p: &Params, m: &Mirrored, t_max: f64) -> LateralPlan {
    match p.law {
        Law::Paper => paper(p, m),
        Law::Capstep => capstep(p, m, t_max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal_start(p: &Params) -> Mirrored {
        let sd = p.c * (p.delta * p.delta - p.alpha * p.alpha).sqrt();
        Mirrored {
            y: p.delta,
            yd: -sd,
            s: p.delta,
            sd,
        }
    }

    #[test]
    fn eq16_restores_the_nominal_exchange_speed() {
        let p = Params::default();
        let mut m = nominal_start(&p);
        m.y = 0.06; // outside the inhibition window
        m.yd = -0.08; // energy differs from the nominal
        let z = zmp_eq16(&p, &m).unwrap();
        let t = step_time(&p, &m, z).unwrap();
        let (y, yd) = lip::propagate(p.c, m.y - z, m.yd, t);
        assert!((y + z - m.s).abs() < 1e-12);
        assert!((yd - m.sd).abs() < 1e-10);
    }

    #[test]
    fn nominal_start_has_zero_zmp_and_nominal_step_time() {
        for law in [Law::Paper, Law::Capstep] {
            let p = Params {
                law,
                ..Params::default()
            };
            let lp = plan(&p, &nominal_start(&p), p.t_max);
            assert!(lp.z.abs() < 1e-12);
            let t_nom = 2.0 * (p.delta / p.alpha).acosh() / p.c;
            assert!((lp.t.unwrap() - t_nom).abs() < 1e-9);
        }
    }

    #[test]
    fn capstep_keeps_the_exchange_after_an_inward_push() {
        // early in the step, pushed towards the support foot by 0.15 m/s
        let p = Params::default();
        let mut m = nominal_start(&p);
        m.y = 0.075;
        m.yd -= 0.15;
        assert!(paper(&p, &m).t.is_none(), "literal (16) loses the exchange");
        let lp = capstep(&p, &m, p.t_max);
        assert!(lp.t.is_some_and(|t| t <= p.t_max + 1e-9), "{lp:?}");
        assert!(lp.z >= p.zmp_y[0] && lp.z <= p.zmp_y[1]);
    }

    #[test]
    fn hopeless_push_uses_the_outer_edge() {
        let p = Params::default();
        let mut m = nominal_start(&p);
        m.y = 0.05;
        m.yd = -1.0;
        let lp = capstep(&p, &m, p.t_max);
        assert_eq!((lp.z, lp.t), (p.zmp_y[0], None));
    }
}

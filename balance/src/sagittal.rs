//! Sagittal ZMP offset z_x (eq. 22) and step size F_x (eqs. 23, 24).
//!
//! Frame: S of the support foot, m and m/s.

use capstep_model::lip;

use crate::params::{Law, Params};

/// Sagittal ZMP offset of eq. (22), unbounded: the pivot that makes the
/// capture point at T equal the nominal one,
/// `z_x = (s_x + ṡ_x/C − e^{CT}(c_x + ċ_x/C)) / (1 − e^{CT})`, evaluated
/// with e^{−CT} so that it stays finite for large T. `None` for T ≈ 0, where
/// (22) is singular.
pub fn zmp_eq22(p: &Params, cx: f64, cx_dot: f64, s: [f64; 4], t: f64) -> Option<f64> {
    let em = (-p.c * t.max(0.0)).exp();
    let den = 1.0 - em;
    if den.is_nan() || den <= 1e-9 {
        return None;
    }
    let cp_s = lip::capture_point(p.c, s[0], s[1]);
    let cp_c = lip::capture_point(p.c, cx, cx_dot);
    let z = (cp_c - cp_s * em) / den;
    z.is_finite().then_some(z)
}

/// Bounded sagittal ZMP offset: (22) clamped to `zmp_x`, 0 where singular.
pub fn zmp(p: &Params, cx: f64, cx_dot: f64, s: [f64; 4], t: f64) -> f64 {
    zmp_eq22(p, cx, cx_dot, s, t).map_or(0.0, |z| z.clamp(p.zmp_x[0], p.zmp_x[1]))
}

/// Sagittal step size F_x (relative to the CoM at T), unbounded.
///
/// `xd_t` is ċ_x(T) of eq. (23). Paper, eq. (24): `F_x = ċ_x(T)/C · tanh(Cτ)`,
/// the limit-cycle step of the same end-of-step velocity. capstep: the
/// capture step, the foot that puts the capture point of the CoM at the end
/// of the next (nominal-length, z_x = 0) step onto the nominal one:
/// `(−F_x + ċ_x(T)/C) e^{C T_step} = s_x + ṡ_x/C`. Both give F_x = s_x on
/// the limit cycle.
pub fn step(p: &Params, xd_t: f64, s: [f64; 4], tau: f64, t_step: f64) -> f64 {
    match p.law {
        Law::Paper => xd_t / p.c * (p.c * tau).tanh(),
        Law::Capstep => xd_t / p.c - lip::capture_point(p.c, s[0], s[1]) * (-p.c * t_step).exp(),
    }
}

/// capstep: the latest step time at which the capture step still fits the
/// reach `step_x`, with the ZMP on the braking foot edge (the best case), s;
/// `None` when the reach is never exceeded. The capture step at T is
/// `ċ_x(T)/C − (s_x + ṡ_x/C) e^{−C T_step}`, so its limit is a velocity and
/// the time follows from eq. (5).
pub fn reach_time(p: &Params, cx: f64, cx_dot: f64, s: [f64; 4], t_step: f64) -> Option<f64> {
    let k = lip::capture_point(p.c, s[0], s[1]) * (-p.c * t_step).exp();
    let cp = lip::capture_point(p.c, cx, cx_dot);
    let (pivot, limit) = if cp >= k {
        (p.zmp_x[1], p.step_x[1])
    } else {
        (p.zmp_x[0], p.step_x[0])
    };
    lip::time_to_velocity(p.c, cx - pivot, cx_dot, p.c * (limit + k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nominal::nominal;

    #[test]
    fn eq22_matches_the_capture_point_at_t() {
        let p = Params::default();
        let s = nominal(&p, 1.0, [0.2, 0.0, 0.0]).s;
        let (cx, cxd, t) = (-0.03, 0.35, 0.3);
        let z = zmp_eq22(&p, cx, cxd, s, t).unwrap();
        let (x, xd) = lip::propagate(p.c, cx - z, cxd, t);
        let cp_t = x + z + xd / p.c;
        assert!((cp_t - (s[0] + s[1] / p.c)).abs() < 1e-12);
        assert_eq!(zmp_eq22(&p, cx, cxd, s, 0.0), None);
        assert!(zmp_eq22(&p, cx, cxd, s, 1e6).is_some_and(f64::is_finite));
    }

    #[test]
    fn both_laws_step_the_limit_cycle_on_the_limit_cycle() {
        for law in [Law::Paper, Law::Capstep] {
            let p = Params {
                law,
                ..Params::default()
            };
            let n = nominal(&p, -1.0, [0.25, 0.0, 0.0]);
            let f = step(&p, n.s[1], n.s, n.tau, n.t_step);
            assert!((f - n.s[0]).abs() < 1e-12, "{law:?}: {f} vs {}", n.s[0]);
        }
    }

    #[test]
    fn reach_time_is_when_the_capture_step_hits_the_reach() {
        let p = Params::default();
        let n = nominal(&p, 1.0, [0.0; 3]);
        let (cx, cxd) = (0.0, 0.6);
        let t = reach_time(&p, cx, cxd, n.s, n.t_step).unwrap();
        let z = p.zmp_x[1];
        let (_, xd) = lip::propagate(p.c, cx - z, cxd, t);
        let f = step(&p, xd, n.s, n.tau, n.t_step);
        assert!((f - p.step_x[1]).abs() < 1e-12, "{f}");
        // a state the toe can stop never exceeds the reach
        assert_eq!(reach_time(&p, 0.0, 0.1, n.s, n.t_step), None);
    }
}

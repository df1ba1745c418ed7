//! The linear inverted pendulum (LIP), paper §IV, eqs. (1)–(8).
//!
//! One axis of the pendulum: `ẍ = C² x` (1), `x` the CoM position relative to
//! the pivot (m), `ẋ` its velocity (m/s), `C = sqrt(g / h_CoM)` (1/s). All
//! functions are pure and total: "never happens" is `None`, never a NaN.
//!
//! Writing `u = e^{Ct}`, the solution of (1) is
//! `x(t) = (c1 u + c2 / u) / 2` and `ẋ(t) = C (c1 u − c2 / u) / 2` with the
//! constants c1, c2 of eqs. (6), (7). Times are found as roots `u ≥ 1` of the
//! quadratics this gives, which is eqs. (4), (5) in a form that stays finite
//! when c1 ≈ 0, when the discriminant is negative or when the logarithm's
//! argument would be non-positive.

/// Standard gravity g, m/s²: the C = sqrt(g / h_CoM) of eq. (1).
pub const GRAVITY: f64 = 9.81;

/// Largest `C·t` evaluated; beyond it `e^{Ct}` would overflow.
const MAX_CT: f64 = 700.0;

/// A root `u` this far below 1 still counts as `t = 0` (rounding).
const U_EPS: f64 = 1e-12;

/// State `(x, ẋ)` after `dt` seconds, eqs. (2), (3).
///
/// `c` is the pendulum constant C (1/s), `x0` (m) and `v0` (m/s) the state now.
pub fn propagate(c: f64, x0: f64, v0: f64, dt: f64) -> (f64, f64) {
    let ct = (c * dt).clamp(-MAX_CT, MAX_CT);
    let (sh, ch) = (ct.sinh(), ct.cosh());
    (x0 * ch + v0 / c * sh, x0 * c * sh + v0 * ch)
}

/// `c1 = x0 + ẋ0 / C`, eq. (6): the capture point relative to the pivot, m.
pub fn c1(c: f64, x0: f64, v0: f64) -> f64 {
    x0 + v0 / c
}

/// `c2 = x0 − ẋ0 / C`, eq. (7), m.
pub fn c2(c: f64, x0: f64, v0: f64) -> f64 {
    x0 - v0 / c
}

/// Orbital energy `E = (ẋ² − C² x²) / 2`, eq. (8), m²/s². Constant along a
/// trajectory of (1).
pub fn orbital_energy(c: f64, x: f64, v: f64) -> f64 {
    0.5 * (v * v - c * c * x * x)
}

/// Capture point `x + ẋ / C` relative to the pivot, m (equal to c1 of eq. (6)).
pub fn capture_point(c: f64, x: f64, v: f64) -> f64 {
    x + v / c
}

/// Real roots of `a u² + b u + k = 0`, numerically stable, non-finite roots
/// dropped. Handles the degenerate linear case `a = 0`.
fn quadratic_roots(a: f64, b: f64, k: f64) -> [Option<f64>; 2] {
    let finite = |r: f64| if r.is_finite() { Some(r) } else { None };
    if a == 0.0 {
        return if b == 0.0 {
            [None, None]
        } else {
            [finite(-k / b), None]
        };
    }
    let disc = b * b - 4.0 * a * k;
    if disc.is_nan() || disc < 0.0 {
        return [None, None];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        // b = 0 and disc = 0, hence k = 0: the double root u = 0.
        return [Some(0.0), None];
    }
    [finite(q / a), finite(k / q)]
}

/// Time `t = ln(u) / C` of a root `u`, if it lies in the future (`u ≥ 1`).
fn time_of_root(c: f64, u: Option<f64>) -> Option<f64> {
    let u = u?;
    if u.is_nan() || u < 1.0 - U_EPS {
        return None;
    }
    let t = u.max(1.0).ln() / c;
    t.is_finite().then_some(t)
}

/// Earliest of the future times of two roots.
fn earliest(c: f64, roots: [Option<f64>; 2], keep: impl Fn(f64) -> bool) -> Option<f64> {
    roots
        .into_iter()
        .filter_map(|u| time_of_root(c, u))
        .filter(|&t| keep(t))
        .min_by(f64::total_cmp)
}

fn valid_inputs(vals: &[f64]) -> bool {
    vals.iter().all(|v| v.is_finite())
}

/// First future time `t ≥ 0` at which the CoM reaches position `x`, eq. (4)
/// with c1, c2 of (6), (7); `None` when it never does.
pub fn time_to_position(c: f64, x0: f64, v0: f64, x: f64) -> Option<f64> {
    if !valid_inputs(&[c, x0, v0, x]) || c <= 0.0 {
        return None;
    }
    // c1 u² − 2 x u + c2 = 0
    earliest(
        c,
        quadratic_roots(c1(c, x0, v0), -2.0 * x, c2(c, x0, v0)),
        |_| true,
    )
}

/// First future time `t ≥ 0` at which the CoM reaches position `x` while
/// moving in direction `dir` (sign of ẋ, `+1` or `−1`; a touching pass with
/// `ẋ = 0` counts); `None` when it never does. This selects the root of (4)
/// that e.g. eq. (17) needs: the support exchange is reached moving away from
/// the support foot.
pub fn time_to_position_moving(c: f64, x0: f64, v0: f64, x: f64, dir: f64) -> Option<f64> {
    if !valid_inputs(&[c, x0, v0, x, dir]) || c <= 0.0 || dir == 0.0 {
        return None;
    }
    let (k1, k2) = (c1(c, x0, v0), c2(c, x0, v0));
    let roots = quadratic_roots(k1, -2.0 * x, k2);
    // Tolerance relative to the speed scale for rounding at a touch.
    let scale = 1e-9 * (v0.abs() + c * (x0.abs() + x.abs()));
    roots
        .into_iter()
        .flatten()
        .filter(|&u| {
            // ẋ at the root u = e^{Ct}: C (c1 u − c2 / u) / 2
            let v = 0.5 * c * (k1 * u - k2 / u);
            v * dir.signum() >= -scale
        })
        .filter_map(|u| time_of_root(c, Some(u)))
        .min_by(f64::total_cmp)
}

/// First future time `t ≥ 0` at which the CoM velocity equals `v`, eq. (5)
/// with c1, c2 of (6), (7); `None` when it never does.
pub fn time_to_velocity(c: f64, x0: f64, v0: f64, v: f64) -> Option<f64> {
    if !valid_inputs(&[c, x0, v0, v]) || c <= 0.0 {
        return None;
    }
    // c1 u² − (2 v / C) u − c2 = 0
    earliest(
        c,
        quadratic_roots(c1(c, x0, v0), -2.0 * v / c, -c2(c, x0, v0)),
        |_| true,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const C: f64 = 4.2;

    /// Classical RK4 of ẍ = C² x.
    fn rk4(x0: f64, v0: f64, t: f64, n: usize) -> (f64, f64) {
        let h = t / n as f64;
        let f = |x: f64, v: f64| (v, C * C * x);
        let (mut x, mut v) = (x0, v0);
        for _ in 0..n {
            let k1 = f(x, v);
            let k2 = f(x + 0.5 * h * k1.0, v + 0.5 * h * k1.1);
            let k3 = f(x + 0.5 * h * k2.0, v + 0.5 * h * k2.1);
            let k4 = f(x + h * k3.0, v + h * k3.1);
            x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            v += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        (x, v)
    }

    #[test]
    fn propagate_matches_numeric_integration() {
        for &(x0, v0, t) in &[(0.05, -0.3, 0.4), (-0.02, 0.5, 0.7), (0.0, 0.1, 1.0)] {
            let (x, v) = propagate(C, x0, v0, t);
            let (xn, vn) = rk4(x0, v0, t, 10_000);
            assert!((x - xn).abs() < 1e-10, "x {x} vs {xn}");
            assert!((v - vn).abs() < 1e-9, "v {v} vs {vn}");
        }
    }

    #[test]
    fn propagate_satisfies_the_ode_and_conserves_energy() {
        let (x0, v0) = (0.07, -0.2);
        let e0 = orbital_energy(C, x0, v0);
        for i in 0..50 {
            let t = i as f64 * 0.02;
            let (x, v) = propagate(C, x0, v0, t);
            assert!((orbital_energy(C, x, v) - e0).abs() < 1e-12);
            // central difference of ẋ equals C² x
            let h = 1e-5;
            let a = (propagate(C, x0, v0, t + h).1 - propagate(C, x0, v0, t - h).1) / (2.0 * h);
            assert!((a - C * C * x).abs() < 1e-5, "a {a} vs {}", C * C * x);
        }
    }

    #[test]
    fn time_to_position_hits_the_position() {
        // passes 0.03 on the way in at the first root (turns at ≈ 0.0244)
        let (x0, v0) = (0.08, -0.32);
        let t = time_to_position(C, x0, v0, 0.03).unwrap();
        let (x, v) = propagate(C, x0, v0, t);
        assert!((x - 0.03).abs() < 1e-12 && v < 0.0);
        // earlier times never reach it: minimum of x over [0, t) is above 0.03
        for i in 0..100 {
            let (xi, _) = propagate(C, x0, v0, t * i as f64 / 100.0);
            assert!(xi > 0.03 - 1e-12);
        }
        // the moving-outward root comes later and has ẋ > 0
        let t2 = time_to_position_moving(C, x0, v0, 0.03, 1.0).unwrap();
        let (x2, v2) = propagate(C, x0, v0, t2);
        assert!(t2 > t && (x2 - 0.03).abs() < 1e-12 && v2 > 0.0);
        // closed form (4), the '+' root with c1 > 0
        let (k1, k2) = (c1(C, x0, v0), c2(C, x0, v0));
        let xr = 0.03;
        let tp = ((xr / k1) + (xr * xr / (k1 * k1) - k2 / k1).sqrt()).ln() / C;
        assert!((tp - t2).abs() < 1e-12);
    }

    #[test]
    fn unreachable_positions_are_none() {
        // turns at sqrt(x0² − v0²/C²) ≈ 0.0693 before reaching 0.03
        assert_eq!(time_to_position(C, 0.08, -0.168, 0.03), None);
        // c1 < 0 and moving away: never reaches the positive side
        assert_eq!(time_to_position(C, -0.01, -0.2, 0.05), None);
        assert_eq!(time_to_position_moving(C, 0.05, -0.3, 0.08, 1.0), None);
        // pivot state stays at rest
        assert_eq!(time_to_position(C, 0.0, 0.0, 0.1), None);
        assert_eq!(time_to_position(f64::NAN, 0.0, 0.0, 0.1), None);
        assert_eq!(time_to_position(C, f64::INFINITY, 0.0, 0.1), None);
        assert_eq!(time_to_velocity(C, 0.0, 0.0, 0.1), None);
    }

    #[test]
    fn c1_zero_degenerate_case() {
        // c1 = 0: x(t) = x0 e^{−Ct}, approaching the pivot.
        let (x0, v0) = (0.06, -0.06 * C);
        assert_eq!(c1(C, x0, v0), 0.0);
        let t = time_to_position(C, x0, v0, 0.03).unwrap();
        assert!((t - (2.0f64).ln() / C).abs() < 1e-12);
        assert_eq!(time_to_position(C, x0, v0, 0.0), None);
        assert_eq!(time_to_position(C, x0, v0, 0.07), None);
        let tv = time_to_velocity(C, x0, v0, -0.03 * C).unwrap();
        assert!((tv - (2.0f64).ln() / C).abs() < 1e-12);
    }

    #[test]
    fn time_to_velocity_matches_closed_form_5() {
        let (x0, v0) = (0.02, 0.1);
        let target = 0.5;
        let t = time_to_velocity(C, x0, v0, target).unwrap();
        let (_, v) = propagate(C, x0, v0, t);
        assert!((v - target).abs() < 1e-12);
        let (k1, k2) = (c1(C, x0, v0), c2(C, x0, v0));
        let r = target / (k1 * C);
        let t5 = (r + (r * r + k2 / k1).sqrt()).ln() / C;
        assert!((t5 - t).abs() < 1e-12);
        // velocity already passed: a decelerating CoM never speeds back up to it
        assert_eq!(time_to_velocity(C, -0.05, 0.1, 0.31), None);
        // present state counts as t = 0
        assert!(time_to_velocity(C, x0, v0, v0).is_some_and(|t| t.abs() < 1e-12));
    }

    #[test]
    fn capture_point_is_where_the_com_comes_to_rest() {
        // pivot at the capture point: x − cp with E = 0 converges to rest
        let (x0, v0) = (-0.03, 0.2);
        let cp = capture_point(C, x0, v0);
        let (x, v) = propagate(C, x0 - cp, v0, 5.0);
        assert!(x.abs() < 1e-9 && v.abs() < 1e-8);
        assert!((orbital_energy(C, x0 - cp, v0)).abs() < 1e-15);
    }

    #[test]
    fn no_overflow_for_huge_times() {
        let (x, v) = propagate(C, 0.01, 0.0, 1e9);
        assert!(!x.is_nan() && !v.is_nan());
        let r = time_to_position(C, 1e-300, 0.0, 1e300);
        assert!(r.is_none_or(f64::is_finite));
        // reachable far away: finite time, close to ln(2x/x0)/C
        let t = time_to_position(C, 1e-3, 0.0, 10.0).unwrap();
        assert!((t - (2.0e4f64).ln() / C).abs() < 1e-6);
    }
}

//! Angles.

use std::f64::consts::{PI, TAU};

/// `a` wrapped to (−π, π], rad.
pub fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

/// Yaw of a unit quaternion (w, x, y, z) about the z axis, rad, in (−π, π].
pub fn yaw(q: &[f64; 4]) -> f64 {
    let [w, x, y, z] = *q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_to_minus_pi_exclusive_pi_inclusive() {
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), PI);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap(-7.0) - (-7.0 + TAU)).abs() < 1e-12);
        assert_eq!(wrap(0.25), 0.25);
        assert!(wrap(f64::NAN).is_nan());
    }

    #[test]
    fn yaw_of_a_rotation_about_z_and_of_a_tilted_one() {
        let (s, c) = (0.35f64.sin(), 0.35f64.cos());
        assert!((yaw(&[c, 0.0, 0.0, s]) - 0.7).abs() < 1e-12);
        // Tilted about x first: the heading stays.
        let (sx, cx) = (0.2f64.sin(), 0.2f64.cos());
        let q = [c * cx, c * sx, s * sx, s * cx];
        assert!((yaw(&q) - 0.7).abs() < 1e-12, "{}", yaw(&q));
    }
}

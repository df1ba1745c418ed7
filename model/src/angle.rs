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
}

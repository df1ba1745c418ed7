//! The robot's own cadence: the mean duration of the last steps, and the
//! velocity the nominal is computed for so that the mean speed at that
//! cadence is V (capstep, `Params::cadence_steps`).
//!
//! The nominal stride (eqs. (12), (13) for s_x; ξ of `nominal.rs` for s_y)
//! moves the robot by V · T_step per step. A robot that steps every T̄ < T_step
//! walks at V · T_step / T̄; the stride of V · T̄ / T_step restores V.

/// Most steps the mean may span.
pub const MAX_STEPS: usize = 8;

/// Bounds of the ratio T̄ / T_step: slower steps never enlarge the stride,
/// and a few hasty steps never shrink it below a quarter.
pub const RATIO: [f64; 2] = [0.25, 1.0];

/// Durations of the last steps, s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Cadence {
    durations: [f64; MAX_STEPS],
    len: usize,
    next: usize,
}

impl Cadence {
    /// Records the duration of a finished step; non-finite or non-positive
    /// durations are ignored.
    pub fn record(&mut self, duration: f64) {
        if !(duration.is_finite() && duration > 0.0) {
            return;
        }
        self.durations[self.next] = duration;
        self.next = (self.next + 1) % MAX_STEPS;
        self.len = (self.len + 1).min(MAX_STEPS);
    }

    /// Mean duration of the last `n` steps (fewer if fewer were recorded),
    /// s; `None` before the first step or for `n = 0`.
    pub fn mean(&self, n: usize) -> Option<f64> {
        let n = n.min(self.len);
        if n == 0 {
            return None;
        }
        let sum: f64 = (1..=n)
            .map(|i| self.durations[(self.next + MAX_STEPS - i) % MAX_STEPS])
            .sum();
        Some(sum / n as f64)
    }
}

/// V for the nominal: V_x and V_y scaled by T̄ / T_step (bounded to
/// [`RATIO`]), V_θ unchanged (the turning law already uses the steps'
/// actual durations, see `turn.rs`).
pub fn scaled_velocity(v: [f64; 3], t_mean: f64, t_step: f64) -> [f64; 3] {
    let r = if t_step > 0.0 && t_mean.is_finite() {
        (t_mean / t_step).clamp(RATIO[0], RATIO[1])
    } else {
        1.0
    };
    [v[0] * r, v[1] * r, v[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_of_the_last_steps() {
        let mut c = Cadence::default();
        assert_eq!(c.mean(2), None);
        for d in [0.5, 0.3, 0.2, f64::NAN, -1.0] {
            c.record(d);
        }
        assert_eq!(c.mean(0), None);
        assert!((c.mean(2).unwrap() - 0.25).abs() < 1e-15);
        assert!((c.mean(8).unwrap() - 1.0 / 3.0).abs() < 1e-15);
        for _ in 0..MAX_STEPS {
            c.record(0.1);
        }
        assert!((c.mean(8).unwrap() - 0.1).abs() < 1e-15);
    }

    #[test]
    fn stride_shrinks_with_the_cadence_only() {
        let v = [0.2, -0.1, 0.3];
        let s = scaled_velocity(v, 0.25, 0.5);
        assert_eq!(s, [0.1, -0.05, 0.3]);
        assert_eq!(scaled_velocity(v, 0.9, 0.5), v);
        assert_eq!(scaled_velocity(v, 0.01, 0.5), [0.05, -0.025, 0.3]);
        assert_eq!(scaled_velocity(v, f64::NAN, 0.5), v);
    }
}

//! The estimator against ground truth: RMS error of its CoM state
//! c = (c_x, ċ_x, c_y, ċ_y), over the whole run and in the second after each
//! push. Pure: fed the truth of cycle k and the estimator's State[k].
//!
//! The estimator's c is the trunk reference point (between the hips)
//! relative to the support sole, in the sole's heading frame S, with the
//! support sole given by its λ. The true c is the same point from the
//! simulator's trunk and sole poses, relative to the sole that λ names (so a
//! wrong λ shows up as error); the true ċ is the backward difference of the
//! trunk position over one cycle, in that S. The estimator's ċ is a line fit
//! over `velocity_window` samples and lags by (N − 1)/2 cycles: the lag is
//! part of the error reported.

use capstep_interfaces::messages::{GroundTruth, State};
use capstep_interfaces::LAMBDA_LEFT_SUPPORT;
use serde::{Deserialize, Serialize};

/// Seconds after a push whose cycles count as "after a push".
pub const AFTER_PUSH: f64 = 1.0;

/// RMS errors of c, one per component (c_x, ċ_x, c_y, ċ_y), m and m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Cycles compared.
    pub samples: u64,
    /// RMS of estimated minus true c; `None` without samples.
    pub rms: Option<[f64; 4]>,
}

/// The estimator's grade of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimatorReport {
    /// Every valid State of a cycle before a fall.
    pub all: ErrorStats,
    /// The cycles within [`AFTER_PUSH`] s after a push.
    pub after_push: ErrorStats,
}

#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    n: u64,
    sq: [f64; 4],
}

impl Sums {
    fn add(&mut self, e: [f64; 4]) {
        self.n += 1;
        for (s, x) in self.sq.iter_mut().zip(e) {
            *s += x * x;
        }
    }

    fn stats(&self) -> ErrorStats {
        let n = self.n as f64;
        ErrorStats {
            samples: self.n,
            rms: (self.n > 0).then(|| self.sq.map(|s| (s / n).sqrt())),
        }
    }
}

/// Accumulates the estimator's error cycle by cycle.
#[derive(Debug, Clone, Default)]
pub struct EstimateError {
    /// Cycle number and trunk position of the previous truth.
    prev: Option<(u64, [f64; 3])>,
    all: Sums,
    after_push: Sums,
}

impl EstimateError {
    /// Truth of cycle k, the estimator's State of the same cycle (if it
    /// arrived), the time since the last push (None before the first) and
    /// the control period `dt`, s.
    pub fn observe(
        &mut self,
        g: &GroundTruth,
        est: Option<&State>,
        since_push: Option<f64>,
        dt: f64,
    ) {
        let k = g.header.k;
        let p = g.trunk_pos;
        let velocity = self
            .prev
            .filter(|(pk, _)| pk + 1 == k)
            .map(|(_, q)| [0, 1].map(|i| (p[i] - q[i]) / dt));
        self.prev = Some((k, p));
        let Some(est) = est.filter(|s| s.valid && s.header.k == k) else {
            return;
        };
        let (Some(v), false) = (velocity, g.fallen) else {
            return;
        };
        let i = usize::from(est.lambda != LAMBDA_LEFT_SUPPORT);
        let yaw = capstep_model::angle::yaw(&g.foot_quat[i]);
        let (s, c) = yaw.sin_cos();
        // World vector → S: rotate by −yaw.
        let to_s = |x: f64, y: f64| [c * x + s * y, -s * x + c * y];
        let d = to_s(p[0] - g.foot_pos[i][0], p[1] - g.foot_pos[i][1]);
        let dv = to_s(v[0], v[1]);
        let e = [
            est.c[0] - d[0],
            est.c[1] - dv[0],
            est.c[2] - d[1],
            est.c[3] - dv[1],
        ];
        if e.iter().all(|x| x.is_finite()) {
            self.all.add(e);
            if since_push.is_some_and(|t| t <= AFTER_PUSH) {
                self.after_push.add(e);
            }
        }
    }

    pub fn finish(&self) -> EstimatorReport {
        EstimatorReport {
            all: self.all.stats(),
            after_push: self.after_push.stats(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth of cycle k: the right sole at (0.1, −0.05) turned by 90°, the
    /// trunk moving at (0.2, 0.1) m/s in W.
    fn truth(k: u64, dt: f64) -> GroundTruth {
        let mut g = GroundTruth::default();
        g.header.k = k;
        let t = k as f64 * dt;
        g.trunk_pos = [0.2 * t, 0.1 * t, 0.55];
        let h = std::f64::consts::FRAC_PI_4.sin();
        g.foot_quat = [[1.0, 0.0, 0.0, 0.0], [h, 0.0, 0.0, h]];
        g.foot_pos = [[0.0, 0.1, 0.0], [0.1, -0.05, 0.0]];
        g
    }

    fn state(k: u64, lambda: i8, c: [f64; 4]) -> State {
        let mut s = State::default();
        s.header.k = k;
        s.lambda = lambda;
        s.valid = true;
        s.c = c;
        s
    }

    /// The true c of `truth(k)` on the right sole: W → S rotates by −90°.
    fn true_c(k: u64, dt: f64) -> [f64; 4] {
        let t = k as f64 * dt;
        let (dx, dy) = (0.2 * t - 0.1, 0.1 * t + 0.05);
        [dy, 0.1, -dx, -0.2]
    }

    #[test]
    fn an_exact_estimate_has_no_error_and_an_offset_is_its_rms() {
        let dt = 0.005;
        let mut e = EstimateError::default();
        for k in 0..200 {
            let mut c = true_c(k, dt);
            // 1 cm off in c_x on every other cycle, 0.05 m/s off in ċ_y on all.
            c[0] += if k % 2 == 0 { 0.01 } else { 0.0 };
            c[3] += 0.05;
            let since = (k >= 100).then(|| (k - 100) as f64 * dt);
            e.observe(&truth(k, dt), Some(&state(k, 1, c)), since, dt);
        }
        let r = e.finish();
        // Cycle 0 has no velocity yet.
        assert_eq!(r.all.samples, 199);
        let rms = r.all.rms.unwrap();
        assert!((rms[0] - 0.01 / 2f64.sqrt()).abs() < 1e-4, "{rms:?}");
        assert!(rms[1] < 1e-9 && rms[2] < 1e-9, "{rms:?}");
        assert!((rms[3] - 0.05).abs() < 1e-9, "{rms:?}");
        // 1 s after the push at cycle 100: cycles 100..=300, of which 100 run.
        assert_eq!(r.after_push.samples, 100);
    }

    #[test]
    fn a_wrong_support_sign_invalid_or_missing_states_and_a_fall() {
        let dt = 0.01;
        let mut e = EstimateError::default();
        // λ = −1 names the left sole: the right sole's true c is then far off.
        e.observe(&truth(0, dt), None, None, dt);
        e.observe(&truth(1, dt), Some(&state(1, -1, true_c(1, dt))), None, dt);
        let r = e.finish();
        assert_eq!(r.all.samples, 1);
        assert!(r.all.rms.unwrap()[2] > 0.1, "{r:?}");
        assert_eq!(r.after_push.rms, None);
        // Invalid, of another cycle, missing, or fallen: not compared.
        let mut e = EstimateError::default();
        let mut invalid = state(1, 1, true_c(1, dt));
        invalid.valid = false;
        let mut fallen = truth(3, dt);
        fallen.fallen = true;
        e.observe(&truth(0, dt), None, None, dt);
        e.observe(&truth(1, dt), Some(&invalid), None, dt);
        e.observe(&truth(2, dt), Some(&state(1, 1, true_c(1, dt))), None, dt);
        e.observe(&fallen, Some(&state(3, 1, true_c(3, dt))), None, dt);
        assert_eq!(e.finish().all.samples, 0);
    }
}

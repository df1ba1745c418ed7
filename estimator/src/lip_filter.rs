//! CoM velocity: a Kalman filter of the linear inverted pendulum.

use nalgebra::{Matrix2, Point2, Vector2};

/// Kalman filter of the CoM `(c, ċ)` on each horizontal axis, with the
/// pendulum (1) about the support sole centre as the process model:
/// `c̈ = C² c`, so one cycle of length Δt is the exact LIP transition
/// `c' = c cosh(CΔt) + ċ sinh(CΔt)/C`, `ċ' = c C sinh(CΔt) + ċ cosh(CΔt)`
/// (eq. 2 with the pivot at 0).
///
/// [`LipFilter::update_about`] moves the pivot to a measured CoP. What the
/// model leaves out (the ZMP offset z about the sole centre, which adds
/// `−C² z`, pushes, the multibody robot's difference from the pendulum)
/// enters as white acceleration noise of `accel_std`; the measured
/// position (forward kinematics) has noise `position_std`. The gain follows
/// from their ratio: a larger `accel_std` trusts the kinematics more (less
/// lag, more noise). The pendulum is isotropic, so the filter runs in any
/// horizontal axes fixed to the sole (W's, as [`crate::VelocityFit`]);
/// [`LipFilter::reframe`] moves it to a new sole at a support exchange.
#[derive(Debug, Clone)]
pub struct LipFilter {
    c: f64,
    accel_var: f64,
    position_var: f64,
    /// State per axis: rows (c, ċ), columns (x, y).
    x: Option<Matrix2<f64>>,
    /// Covariance of (c, ċ), the same for both axes (same model and noise).
    p: Matrix2<f64>,
    t: f64,
}

/// Velocity variance before the first update, (m/s)².
const INITIAL_VELOCITY_VAR: f64 = 1.0;

impl LipFilter {
    /// A filter with pendulum constant `c` (1/s), acceleration noise
    /// `accel_std` (m/s²) and position noise `position_std` (m).
    pub fn new(c: f64, accel_std: f64, position_std: f64) -> Self {
        Self {
            c,
            accel_var: accel_std * accel_std,
            position_var: position_std * position_std,
            x: None,
            p: Matrix2::zeros(),
            t: 0.0,
        }
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.x = None;
    }

    /// Moves the state into a frame shifted by `shift` (new = old + shift).
    pub fn reframe(&mut self, shift: Vector2<f64>) {
        if let Some(x) = &mut self.x {
            x[(0, 0)] += shift.x;
            x[(0, 1)] += shift.y;
        }
    }

    /// Adds the measured position `p` (m) at time `t` (s, later than the
    /// last one); returns the filtered velocity, m/s.
    pub fn update(&mut self, t: f64, p: Point2<f64>) -> Vector2<f64> {
        self.update_about(t, p, Vector2::zeros())
    }

    /// [`LipFilter::update`] with the pendulum about `pivot` over the last
    /// cycle (m, relative to the sole, in the filter's axes): eq. (2) with
    /// z = pivot.
    pub fn update_about(&mut self, t: f64, p: Point2<f64>, pivot: Vector2<f64>) -> Vector2<f64> {
        let Some(x) = self.x else {
            self.x = Some(Matrix2::new(p.x, p.y, 0.0, 0.0));
            self.p = Matrix2::new(self.position_var, 0.0, 0.0, INITIAL_VELOCITY_VAR);
            self.t = t;
            return Vector2::zeros();
        };
        let dt = t - self.t;
        self.t = t;
        let (ch, sh) = ((self.c * dt).cosh(), (self.c * dt).sinh());
        let a = Matrix2::new(ch, sh / self.c, self.c * sh, ch);
        // White acceleration over dt.
        let q = self.accel_var
            * Matrix2::new(
                dt.powi(4) / 4.0,
                dt.powi(3) / 2.0,
                dt.powi(3) / 2.0,
                dt * dt,
            );
        // About the pivot: (c − p)' = A (c − p), so c' = A c + (1 − ch) p, ċ' = … − C sh p.
        let mut xp = a * x;
        for (axis, pv) in [pivot.x, pivot.y].into_iter().enumerate() {
            xp[(0, axis)] += (1.0 - ch) * pv;
            xp[(1, axis)] -= self.c * sh * pv;
        }
        let pp = a * self.p * a.transpose() + q;
        let innovation = Vector2::new(p.x - xp[(0, 0)], p.y - xp[(0, 1)]);
        let k = pp.column(0) / (pp[(0, 0)] + self.position_var);
        let x = xp + k * innovation.transpose();
        self.p = pp - k * pp.row(0);
        self.x = Some(x);
        Vector2::new(x[(1, 0)], x[(1, 1)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VelocityFit;

    const C: f64 = 4.2;
    const DT: f64 = 0.005;

    /// The pendulum (2) about 0 from (c0, ċ0) at time t.
    fn lip(c0: f64, v0: f64, t: f64) -> (f64, f64) {
        let (ch, sh) = ((C * t).cosh(), (C * t).sinh());
        (c0 * ch + v0 / C * sh, c0 * C * sh + v0 * ch)
    }

    #[test]
    fn an_exact_pendulum_is_tracked_without_lag() {
        // A lateral swing through its apex: the model is exact, so the
        // estimate converges to the true ċ; the line fit lags it.
        let mut f = LipFilter::new(C, 1.0, 3e-4);
        let mut fit = VelocityFit::new(5);
        let (mut err_f, mut err_fit) = (0.0f64, 0.0f64);
        for k in 0..120 {
            let t = k as f64 * DT;
            let (y, yd) = lip(0.09, -0.21, t);
            let (x, xd) = lip(-0.02, 0.1, t);
            let p = Point2::new(x, y);
            let v = f.update(t, p);
            fit.push(t, p);
            if k >= 60 {
                err_f = err_f.max((v - Vector2::new(xd, yd)).norm());
                let vf = fit.velocity().unwrap();
                err_fit = err_fit.max((vf - Vector2::new(xd, yd)).norm());
            }
        }
        assert!(err_f < 2e-3, "filter error {err_f} m/s");
        // the fit's lag of two cycles on an acceleration of C² c ≈ 1.6 m/s²
        assert!(err_fit > 1e-2, "fit error {err_fit} m/s");
    }

    #[test]
    fn a_pendulum_about_a_shifted_pivot_is_tracked_when_the_pivot_is_given() {
        // The lateral swing of the test above about a ZMP 30 mm off the sole
        // centre, eq. (2) with z: given the pivot the model is exact again;
        // about the sole centre the filter's velocity is biased.
        let z = 0.03;
        let mut about = LipFilter::new(C, 1.0, 3e-4);
        let mut centre = LipFilter::new(C, 1.0, 3e-4);
        let (mut err_about, mut err_centre) = (0.0f64, 0.0f64);
        for k in 0..120 {
            let t = k as f64 * DT;
            let (y, yd) = lip(0.09 - z, -0.21, t);
            let p = Point2::new(0.0, y + z);
            let v = about.update_about(t, p, Vector2::new(0.0, z));
            let w = centre.update(t, p);
            if k >= 60 {
                err_about = err_about.max((v.y - yd).abs());
                err_centre = err_centre.max((w.y - yd).abs());
            }
        }
        assert!(err_about < 2e-3, "about the pivot: {err_about} m/s");
        // C² z = 0.53 m/s² left out: the fit pays it in bias.
        assert!(err_centre > 5e-3, "about the centre: {err_centre} m/s");
    }

    #[test]
    fn position_noise_reaches_the_velocity_less_than_through_the_line_fit() {
        // Standing still with white position noise of 0.3 mm (the
        // simulator's seeded sensor-noise generator).
        let mut rng = capstep_simulator::noise::Rng::new(7);
        let sigma = 3e-4;
        let mut f = LipFilter::new(C, 1.0, sigma);
        let mut fit = VelocityFit::new(5);
        let (mut ss_f, mut ss_fit, mut n) = (0.0, 0.0, 0);
        for k in 0..4000 {
            let t = k as f64 * DT;
            let p = Point2::new(sigma * rng.gaussian(), sigma * rng.gaussian());
            let v = f.update(t, p);
            fit.push(t, p);
            if k >= 400 {
                ss_f += v.norm_squared();
                ss_fit += fit.velocity().unwrap().norm_squared();
                n += 1;
            }
        }
        let (rms_f, rms_fit) = ((ss_f / n as f64).sqrt(), (ss_fit / n as f64).sqrt());
        // The fit: σ sqrt(2) / (Δt sqrt(Σ (i − 2)²)) = σ sqrt(2) / (Δt sqrt 10).
        let expected_fit = sigma * 2f64.sqrt() / (DT * 10f64.sqrt());
        assert!(
            (rms_fit / expected_fit - 1.0).abs() < 0.1,
            "{rms_fit} vs {expected_fit}"
        );
        assert!(rms_f < 0.5 * rms_fit, "filter {rms_f}, fit {rms_fit} m/s");
    }

    #[test]
    fn a_reframe_moves_the_position_and_keeps_the_velocity() {
        // A swing about the old sole, then (support exchange) about a new
        // sole 0.18 m to the side: the state carries over, shifted.
        let mut f = LipFilter::new(C, 1.0, 3e-4);
        let (mut y, mut yd) = (0.0, 0.0);
        for k in 0..100 {
            (y, yd) = lip(0.09, -0.21, k as f64 * DT);
            f.update(k as f64 * DT, Point2::new(0.0, y));
        }
        let shift = Vector2::new(0.0, 0.18);
        f.reframe(shift);
        let y0 = y + shift.y;
        let mut worst = 0.0f64;
        for i in 1..20 {
            let (yn, ydn) = lip(y0, yd, i as f64 * DT);
            let v = f.update((99 + i) as f64 * DT, Point2::new(0.0, yn));
            worst = worst.max((v.y - ydn).abs());
        }
        assert!(
            worst < 2e-3,
            "velocity error after the exchange {worst} m/s"
        );
    }
}

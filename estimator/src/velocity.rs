//! CoM velocity: least-squares line fit over the last N positions.

use nalgebra::{Isometry2, Point2, Vector2};

/// Planar velocity from the slope of the least-squares line through the last
/// `window` (t, p) samples: ṗ = Σ (tᵢ − t̄)(pᵢ − p̄) / Σ (tᵢ − t̄)².
///
/// Exact for a constant velocity; for a constant acceleration it returns the
/// velocity at the window's mean time, i.e. a lag of (N − 1)/2 sample
/// intervals. The samples live in one frame; [`VelocityFit::reframe`] moves
/// them into another (support exchange) so that ṗ stays continuous.
#[derive(Debug, Clone)]
pub struct VelocityFit {
    window: usize,
    samples: Vec<(f64, Point2<f64>)>,
}

impl VelocityFit {
    /// A fit over `window` samples (at least 2).
    pub fn new(window: usize) -> Self {
        let window = window.max(2);
        Self {
            window,
            samples: Vec::with_capacity(window),
        }
    }

    /// Forgets every sample.
    pub fn reset(&mut self) {
        self.samples.clear();
    }

    /// Time of the newest sample.
    pub fn last_time(&self) -> Option<f64> {
        self.samples.last().map(|s| s.0)
    }

    /// Adds the position `p` (m) at time `t` (s, later than the last one).
    pub fn push(&mut self, t: f64, p: Point2<f64>) {
        if self.samples.len() == self.window {
            self.samples.remove(0);
        }
        self.samples.push((t, p));
    }

    /// Expresses the stored positions in a new frame: `new_from_old` maps old
    /// coordinates into new ones.
    pub fn reframe(&mut self, new_from_old: &Isometry2<f64>) {
        for s in &mut self.samples {
            s.1 = new_from_old * s.1;
        }
    }

    /// Whether there are the two samples a slope needs.
    pub fn ready(&self) -> bool {
        self.samples.len() >= 2
    }

    /// The slope of the fit, m/s; `None` with fewer than two samples.
    pub fn velocity(&self) -> Option<Vector2<f64>> {
        if !self.ready() {
            return None;
        }
        let n = self.samples.len();
        let nf = n as f64;
        let t0 = self.samples[0].0;
        let tm = self.samples.iter().map(|s| s.0 - t0).sum::<f64>() / nf;
        let pm = self
            .samples
            .iter()
            .map(|s| s.1.coords)
            .sum::<Vector2<f64>>()
            / nf;
        let mut stt = 0.0;
        let mut stp = Vector2::zeros();
        for (t, p) in &self.samples {
            let dt = t - t0 - tm;
            stt += dt * dt;
            stp += (p.coords - pm) * dt;
        }
        (stt > 0.0).then(|| stp / stt)
    }
}

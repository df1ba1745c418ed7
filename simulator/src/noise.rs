//! A small seeded random generator for sensor noise: SplitMix64 for uniform
//! bits and the Box–Muller transform for Gaussian samples. Deterministic
//! across platforms (integer arithmetic and IEEE `f64` only).

/// SplitMix64 generator with a cached second Gaussian sample.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    /// Next 64 uniform bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1], never 0 so that its logarithm is finite.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal sample N(0, 1).
    pub fn gaussian(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let phi = std::f64::consts::TAU * self.uniform();
        self.spare = Some(r * phi.sin());
        r * phi.cos()
    }

    /// `x` plus N(0, σ²) noise; returns `x` unchanged (and draws nothing) when σ = 0.
    pub fn perturb(&mut self, x: f64, sigma: f64) -> f64 {
        if sigma > 0.0 {
            x + sigma * self.gaussian()
        } else {
            x
        }
    }
}

/// Rounds `x` to the nearest multiple of `quantum` (no-op for `quantum` = 0).
pub fn quantize(x: f64, quantum: f64) -> f64 {
    if quantum > 0.0 {
        (x / quantum).round() * quantum
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_has_unit_moments() {
        let mut rng = Rng::new(42);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| rng.gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // Standard error of the mean is 1/√n ≈ 0.0022.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }

    #[test]
    fn same_seed_same_stream() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let sa: Vec<u64> = (0..10).map(|_| a.next_u64()).collect();
        let sb: Vec<u64> = (0..10).map(|_| b.next_u64()).collect();
        let sc: Vec<u64> = (0..10).map(|_| c.next_u64()).collect();
        assert_eq!(sa, sb);
        assert_ne!(sa, sc);
    }

    #[test]
    fn quantize_rounds_to_multiples() {
        assert!((quantize(0.0123, 0.001) - 0.012).abs() < 1e-15);
        assert!((quantize(-0.0127, 0.001) + 0.013).abs() < 1e-15);
        assert_eq!(quantize(0.0123, 0.001) / 0.001, 12.0);
        assert_eq!(quantize(0.3, 0.0), 0.3);
    }
}

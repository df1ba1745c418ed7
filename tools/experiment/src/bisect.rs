//! Bisection for the largest push survived (pure).
//!
//! Survival is assumed monotonic in Δv: survived at Δv ⇒ survived below it.
//! The bracket starts at [0, Δv_max] with 0 taken as survived (an unpushed
//! walk) and Δv_max as not tested; each trial halves it, so after
//! ⌈log₂(Δv_max / resolution)⌉ trials its width is at most the resolution.
//! The result is the largest Δv that was survived (0 when none was).

/// The state of one cell's bisection, m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bisection {
    /// Largest Δv survived so far (0: none tested survived).
    pub lo: f64,
    /// Smallest Δv not survived so far (Δv_max while none fell).
    pub hi: f64,
    /// Stop once hi − lo ≤ resolution.
    pub resolution: f64,
    /// Whether any trial fell (else `hi` is the untested cap).
    pub any_fell: bool,
}

impl Bisection {
    /// A bracket [0, max] bisected to `resolution`; None unless
    /// 0 < resolution ≤ max and both finite.
    pub fn new(max: f64, resolution: f64) -> Option<Self> {
        (max.is_finite() && resolution.is_finite() && resolution > 0.0 && resolution <= max)
            .then_some(Self {
                lo: 0.0,
                hi: max,
                resolution,
                any_fell: false,
            })
    }

    /// Trials a full bisection takes: ⌈log₂(max / resolution)⌉.
    pub fn trials(max: f64, resolution: f64) -> usize {
        let mut width = max;
        let mut n = 0;
        // Same comparison as `next`, so the count matches exactly.
        while width > resolution * (1.0 + 1e-9) {
            width *= 0.5;
            n += 1;
        }
        n
    }

    /// The next Δv to try, or None when the bracket is narrow enough.
    pub fn next(&self) -> Option<f64> {
        (self.hi - self.lo > self.resolution * (1.0 + 1e-9)).then_some(0.5 * (self.lo + self.hi))
    }

    /// The outcome of a trial at `dv`.
    pub fn record(&mut self, dv: f64, survived: bool) {
        if survived {
            self.lo = self.lo.max(dv);
        } else {
            self.hi = self.hi.min(dv);
            self.any_fell = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bisects against a robot that survives exactly Δv ≤ `limit`.
    fn run(limit: f64, max: f64, res: f64) -> (Bisection, Vec<f64>) {
        let mut b = Bisection::new(max, res).unwrap();
        let mut tried = Vec::new();
        while let Some(dv) = b.next() {
            tried.push(dv);
            b.record(dv, dv <= limit);
        }
        (b, tried)
    }

    #[test]
    fn finds_the_limit_within_the_resolution() {
        for limit in [0.05, 0.22, 0.44, 0.61, 0.8, 1.1] {
            let (b, tried) = run(limit, 1.28, 0.02);
            assert_eq!(tried.len(), 6, "1.28 / 2⁶ = 0.02");
            assert_eq!(tried.len(), Bisection::trials(1.28, 0.02));
            assert!(b.lo <= limit && limit < b.hi, "{limit}: {b:?}");
            assert!(b.hi - b.lo <= 0.02 + 1e-12, "{b:?}");
            assert!(b.any_fell);
        }
    }

    #[test]
    fn the_tried_sequence_is_a_bisection() {
        // Limit 0.51 on [0, 1.28]: 0.64 falls, 0.32 survives, 0.48 survives, 0.56 falls, ...
        let (b, tried) = run(0.51, 1.28, 0.02);
        let expect = [0.64, 0.32, 0.48, 0.56, 0.52, 0.50];
        for (t, e) in tried.iter().zip(expect) {
            assert!((t - e).abs() < 1e-12, "{tried:?}");
        }
        assert!((b.lo - 0.50).abs() < 1e-12 && (b.hi - 0.52).abs() < 1e-12);
    }

    #[test]
    fn edges_and_coarse_resolution() {
        // Never survives: 0 with a bracket [0, resolution].
        let (b, tried) = run(-1.0, 1.28, 0.08);
        assert_eq!(tried.len(), 4);
        assert_eq!(b.lo, 0.0);
        assert!((b.hi - 0.08).abs() < 1e-12);
        // Always survives: lo one resolution below the cap, nothing fell.
        let (b, _) = run(10.0, 1.28, 0.08);
        assert!((b.lo - 1.20).abs() < 1e-12 && !b.any_fell);
        // 0.4 / 0.1: two halvings to 0.1 (the CI's 2-trial map).
        assert_eq!(Bisection::trials(0.4, 0.1), 2);
        assert!(Bisection::new(0.0, 0.02).is_none());
        assert!(Bisection::new(1.0, 0.0).is_none());
        assert!(Bisection::new(1.0, f64::NAN).is_none());
        assert!(Bisection::new(0.01, 0.02).is_none());
    }
}

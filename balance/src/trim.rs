//! Odometry trim of V (capstep, `Params::trim_gain`).
//!
//! The nominal of eqs. (10)–(13) moves an ideal pendulum at V. The robot's
//! footsteps fall a little short or long of it (servo sag, the blend (25),
//! early touch-downs), so it walks at V plus a steady error. The error is
//! observable: at a support exchange the CoM state jumps from the old support
//! foot to the new one, and the jump is the foot's displacement. Over one
//! gait cycle (two steps) the two displacements add up to the robot's motion;
//! divided by the two steps' durations it is the walked velocity V̂. The trim
//! integrates V − V̂ over gait cycles and the nominal is computed for V + trim.
//! A cycle whose V̂ is far from V (a push, a capture step) is not counted.
//! Walking on the spot (V_x = V_y = 0) neither counts nor is trimmed: the
//! trim corrects walking, and the gait on the spot stays the paper's. The
//! error depends on V, so a new command starts from no trim.

/// Largest |V − V̂| counted, (x, y) m/s: beyond it the cycle was disturbed.
pub const MAX_ERROR: [f64; 2] = [0.1, 0.06];

/// Largest |trim|, (x, y) m/s.
pub const MAX_TRIM: [f64; 2] = [0.1, 0.05];

/// Gait cycles after a disturbed one that are not counted either: the
/// recovery's own steps are not the robot's steady error.
pub const HOLD_CYCLES: u32 = 3;

/// One finished step: the foot displacement in the old support frame S (m)
/// and the step's duration (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOdometry {
    pub d: [f64; 2],
    pub duration: f64,
}

/// The trim and the last step it has seen.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Trim {
    last: Option<StepOdometry>,
    trim: [f64; 2],
    /// Cycles still to be skipped after a disturbed one.
    hold: u32,
    /// The command (V_x, V_y, V_θ) the trim was learnt for.
    v: [f64; 3],
}

impl Trim {
    /// The trim (x, y) for the command `v`, m/s: zero on the spot and for a
    /// command other than the one it was learnt for.
    pub fn value(&self, v: [f64; 3]) -> [f64; 2] {
        if v == self.v && translating(v) {
            self.trim
        } else {
            [0.0; 2]
        }
    }

    /// The displacement of the support foot at an exchange: the CoM position
    /// relative to the old foot one period `dt` later (old state advanced by
    /// its velocity) minus its position relative to the new foot, in S of the
    /// old foot (the small heading change between the feet is neglected).
    pub fn displacement(c_old: [f64; 4], c_new: [f64; 4], dt: f64) -> [f64; 2] {
        [
            c_old[0] + c_old[1] * dt - c_new[0],
            c_old[2] + c_old[3] * dt - c_new[2],
        ]
    }

    /// Records a finished step walked under the command `v` (x, y) and, when it
    /// closes a gait cycle, moves the trim by `gain` · (V − V̂). Returns V̂ of the
    /// cycle, if one closed. Non-finite or non-positive input is ignored.
    pub fn record(&mut self, step: StepOdometry, v: [f64; 3], gain: f64) -> Option<[f64; 2]> {
        let finite = step.d.iter().chain(&v).all(|x| x.is_finite());
        if !(finite && step.duration.is_finite() && step.duration > 0.0) {
            return None;
        }
        if v != self.v {
            *self = Trim {
                v,
                ..Trim::default()
            };
        }
        if !translating(v) {
            return None;
        }
        let prev = self.last.replace(step)?;
        // Closes a cycle every second step: pair (1, 2), then (3, 4), ...
        self.last = None;
        let t = prev.duration + step.duration;
        let walked = [(prev.d[0] + step.d[0]) / t, (prev.d[1] + step.d[1]) / t];
        let e = [v[0] - walked[0], v[1] - walked[1]];
        if e[0].abs() > MAX_ERROR[0] || e[1].abs() > MAX_ERROR[1] {
            self.hold = HOLD_CYCLES;
        } else if self.hold > 0 {
            self.hold -= 1;
        } else {
            for a in 0..2 {
                self.trim[a] = (self.trim[a] + gain * e[a]).clamp(-MAX_TRIM[a], MAX_TRIM[a]);
            }
        }
        Some(walked)
    }
}

/// True when V commands a translation: the trim applies.
pub fn translating(v: [f64; 3]) -> bool {
    v[0] != 0.0 || v[1] != 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_shortfall_is_integrated_away_and_bounded() {
        // Steps of 0.25 s that fall 5 mm short: the robot walks 0.02 m/s slow.
        let mut tr = Trim::default();
        let v = [0.1, 0.0, 0.0];
        let step = |sx: f64, sy: f64| StepOdometry {
            d: [sx, sy],
            duration: 0.25,
        };
        assert_eq!(tr.record(step(0.02, 0.16), v, 0.5), None);
        let walked = tr.record(step(0.02, -0.16), v, 0.5).unwrap();
        assert!((walked[0] - 0.08).abs() < 1e-12 && walked[1].abs() < 1e-12);
        assert!((tr.value(v)[0] - 0.01).abs() < 1e-12, "{:?}", tr.value(v));
        // A cycle walked far from V (a push) does not move the trim, nor do
        // the HOLD_CYCLES after it.
        tr.record(step(0.2, 0.16), v, 0.5);
        tr.record(step(0.2, -0.16), v, 0.5);
        for _ in 0..HOLD_CYCLES {
            tr.record(step(0.02, 0.16), v, 0.5);
            tr.record(step(0.02, -0.16), v, 0.5);
        }
        assert!((tr.value(v)[0] - 0.01).abs() < 1e-12);
        tr.record(step(0.02, 0.16), v, 0.5);
        tr.record(step(0.02, -0.16), v, 0.5);
        assert!((tr.value(v)[0] - 0.02).abs() < 1e-12);
        // Integrating the same error keeps growing it, up to the bound.
        for _ in 0..100 {
            tr.record(step(0.02, 0.16), v, 0.5);
            tr.record(step(0.02, -0.16), v, 0.5);
        }
        assert_eq!(tr.value(v)[0], MAX_TRIM[0]);
        // Bad input is ignored.
        let before = tr;
        assert_eq!(tr.record(step(f64::NAN, 0.0), v, 0.5), None);
        assert_eq!(
            tr.record(
                StepOdometry {
                    d: [0.0; 2],
                    duration: 0.0
                },
                v,
                0.5
            ),
            None
        );
        assert_eq!(tr, before);
        // Another command (here: on the spot) starts from no trim, and on
        // the spot nothing is learnt.
        assert_eq!(tr.value([0.0; 3]), [0.0; 2]);
        for _ in 0..4 {
            tr.record(step(0.02, 0.16), [0.0; 3], 0.5);
        }
        assert_eq!(tr.value(v), [0.0; 2]);
        assert_eq!(tr.value([0.0; 3]), [0.0; 2]);
    }

    #[test]
    fn the_displacement_is_the_jump_of_the_com_between_the_feet() {
        // CoM 2 cm ahead of the old foot moving at 0.1 m/s; after 10 ms it is
        // 1 cm behind the new foot, which therefore stands 4 cm ahead.
        let d = Trim::displacement([0.02, 0.1, 0.07, -0.2], [-0.01, 0.1, -0.08, -0.2], 0.01);
        assert!(
            (d[0] - 0.031).abs() < 1e-12 && (d[1] - 0.148).abs() < 1e-12,
            "{d:?}"
        );
    }
}

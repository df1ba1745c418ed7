//! Support foot tracking and support-exchange detection from kinematics
//! (and, optionally, the foot force sensors).

use capstep_model::robot::Side;

use crate::Params;

/// Which foot carries the robot, and whether this cycle changed it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SupportUpdate {
    pub support: Side,
    /// True in the cycle the support changed.
    pub exchanged: bool,
}

/// Support-exchange detector.
///
/// With the sole heights h (along z of W, from forward kinematics and the
/// IMU attitude) and Δh = h_swing − h_support, the support passes to the
/// swing foot when
/// - it was lifted (Δh > `lift_height` at some cycle since the last
///   exchange) and is back on the ground: its normal force reached
///   `contact_force` — the cycle the motion layer sees the same load — or,
///   without foot force sensing (`contact_force` 0), Δh ≤ `touch_height`;
/// - or the support sole is above the swing sole by more than `lower_margin`
///   (the assumed support foot is the one in the air).
///
/// A height test with force sensing would exchange while the sole is still
/// descending, cycles before the motion layer does (BENCHMARKS.md).
///
/// Standing on both feet therefore never toggles the support.
#[derive(Debug, Clone)]
pub struct SupportTracker {
    params: Params,
    support: Option<Side>,
    armed: bool,
}

impl SupportTracker {
    pub fn new(params: Params) -> Self {
        Self {
            params,
            support: None,
            armed: false,
        }
    }

    /// The current support foot (`initial_lambda`'s before the first update).
    pub fn support(&self) -> Side {
        self.support
            .unwrap_or(Side::of_support(self.params.initial_lambda))
    }

    /// Support sign λ of the current support foot.
    pub fn lambda(&self) -> i8 {
        self.support().support_lambda()
    }

    /// One cycle: sole heights (left, right) in m along z of W, normal foot
    /// forces (left, right) in N (non-finite values are ignored).
    pub fn update(&mut self, height: [f64; 2], force: [f64; 2]) -> SupportUpdate {
        let p = &self.params;
        let support = match self.support {
            Some(s) => s,
            None => {
                // First cycle (also of a restarted estimator, mid-walk):
                // the lower foot; if level, the more loaded one; else the
                // configured one.
                let d = height[1] - height[0];
                let df = force[0] - force[1];
                let s = if d > p.touch_height {
                    Side::Left
                } else if d < -p.touch_height {
                    Side::Right
                } else if p.contact_force > 0.0 && df.is_finite() && df.abs() >= p.contact_force {
                    if df > 0.0 {
                        Side::Left
                    } else {
                        Side::Right
                    }
                } else {
                    Side::of_support(p.initial_lambda)
                };
                self.support = Some(s);
                s
            }
        };
        let swing = support.other();
        let dh = height[swing.index()] - height[support.index()];
        if dh > p.lift_height {
            self.armed = true;
        }
        let f = force[swing.index()];
        let loaded = p.contact_force > 0.0 && f.is_finite() && f >= p.contact_force;
        // With force sensing the load decides, as it does for the motion
        // layer; the height rule alone flipped λ 2-4 cycles before the load.
        let landed = if p.contact_force > 0.0 {
            loaded
        } else {
            dh <= p.touch_height
        };
        let exchange = dh < -p.lower_margin || (self.armed && landed);
        if exchange {
            self.support = Some(swing);
            self.armed = false;
        }
        SupportUpdate {
            support: self.support(),
            exchanged: exchange,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_cycle_takes_the_lower_then_the_loaded_foot() {
        let p = Params::default();
        assert!(p.contact_force > 0.0 && p.initial_lambda == -1);
        let first = |h: [f64; 2], f: [f64; 2]| SupportTracker::new(p).update(h, f).support;
        // The right sole 2 cm up: left support.
        assert_eq!(first([0.0, 0.02], [0.0, 0.0]), Side::Left);
        // Level (a restart near touch-down), the right foot carrying the robot.
        assert_eq!(first([0.0, 0.001], [20.0, 110.0]), Side::Right);
        assert_eq!(first([0.0, 0.001], [110.0, 20.0]), Side::Left);
        // Level and evenly loaded (standing): the configured foot.
        assert_eq!(first([0.0, 0.0], [66.0, 66.0]), Side::of_support(-1));
        assert_eq!(first([0.0, 0.0], [f64::NAN, 66.0]), Side::of_support(-1));
    }
}

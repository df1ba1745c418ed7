//! Swing-foot trajectory, paper §VIII: a Cartesian spline that starts with the
//! last commanded swing-foot state and ends at the footstep with zero velocity
//! at the support exchange. It is re-planned every cycle, so a footstep or a
//! step time that changes suddenly is absorbed smoothly: position and velocity
//! stay continuous.

/// One coordinate's state: position and velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Axis {
    pub p: f64,
    pub v: f64,
}

/// Advances `a` by `dt` along the cubic Hermite segment that starts at `a` and
/// ends at `(goal, 0)` after `t_rem` seconds. When `t_rem <= dt` the segment
/// ends within this cycle: the state lands on the goal at rest.
pub fn hermite_step(a: Axis, goal: f64, t_rem: f64, dt: f64) -> Axis {
    hermite_step_to(a, Axis { p: goal, v: 0.0 }, t_rem, dt)
}

/// Advances `a` by `dt` along the cubic Hermite segment from `a` to the state
/// `end` after `t_rem` seconds; within the last cycle the state is `end`.
pub fn hermite_step_to(a: Axis, end: Axis, t_rem: f64, dt: f64) -> Axis {
    // Also lands when t_rem is not a number: never divide by it.
    if t_rem.partial_cmp(&dt) != Some(std::cmp::Ordering::Greater) {
        return end;
    }
    let s = dt / t_rem;
    let (s2, s3) = (s * s, s * s * s);
    // Basis functions and their derivatives with respect to s.
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    let d00 = 6.0 * s2 - 6.0 * s;
    let d10 = 3.0 * s2 - 4.0 * s + 1.0;
    let d01 = -6.0 * s2 + 6.0 * s;
    let d11 = 3.0 * s2 - 2.0 * s;
    let (p, v) = (h00 * a.p + h10 * t_rem * a.v, d00 * a.p + d10 * t_rem * a.v);
    Axis {
        p: p + h01 * end.p + h11 * t_rem * end.v,
        v: (v + d01 * end.p + d11 * t_rem * end.v) / t_rem,
    }
}

/// The swing foot in the support frame S: x, y, z (m) and yaw (rad).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SwingFoot {
    pub x: Axis,
    pub y: Axis,
    pub z: Axis,
    pub yaw: Axis,
}

impl SwingFoot {
    /// At rest at the pose `[x, y, z, yaw]`.
    pub fn at_rest(pose: [f64; 4]) -> Self {
        let a = |p| Axis { p, v: 0.0 };
        Self {
            x: a(pose[0]),
            y: a(pose[1]),
            z: a(pose[2]),
            yaw: a(pose[3]),
        }
    }

    pub fn pose(&self) -> [f64; 4] {
        [self.x.p, self.y.p, self.z.p, self.yaw.p]
    }

    pub fn velocity(&self) -> [f64; 4] {
        [self.x.v, self.y.v, self.z.v, self.yaw.v]
    }

    /// Advances the swing foot by `dt` towards the footstep `(gx, gy, gyaw)` on
    /// the ground, reached after `t_rem`, at rest but for its descent at
    /// `touchdown_speed` (m/s). Vertically the foot rises to `step_height` in
    /// `half` (s, from the exchange; `t_since` is the time since it), stays
    /// there while more than `half` is left, and comes down in the last
    /// `half` to land at `t_rem`: a step that is re-planned longer or shorter
    /// moves the landing, not the apex.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        goal: [f64; 3],
        t_since: f64,
        t_rem: f64,
        dt: f64,
        half: f64,
        step_height: f64,
        touchdown_speed: f64,
    ) {
        self.x = hermite_step(self.x, goal[0], t_rem, dt);
        self.y = hermite_step(self.y, goal[1], t_rem, dt);
        self.yaw = hermite_step(self.yaw, goal[2], t_rem, dt);
        // Up until the descent, which takes the last `half` (or, in a short
        // step, starts at its middle).
        let descent = half.min(0.5 * (t_since + t_rem));
        let to_apex = (half - t_since).min(t_rem - descent);
        let to_descent = t_rem - descent;
        self.z = if to_descent > dt {
            hermite_step(
                self.z,
                step_height,
                to_apex.max(to_descent.min(dt * 2.0)),
                dt,
            )
        } else {
            let touchdown = Axis {
                p: 0.0,
                v: -touchdown_speed,
            };
            hermite_step_to(self.z, touchdown, t_rem, dt)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_lands_on_goal_at_rest_and_is_exact_for_a_fixed_plan() {
        // Stepping along one fixed segment in small increments must trace the
        // same cubic as evaluating it directly: re-planning from the state
        // reached is consistent with the original plan.
        let (t_total, dt) = (0.4, 0.01);
        let mut a = Axis { p: 0.1, v: -0.3 };
        let mut t = 0.0;
        while t_total - t > 1e-12 {
            a = hermite_step(a, 0.25, t_total - t, dt);
            t += dt;
            let s: f64 = (t / t_total).min(1.0);
            let direct = (2.0 * s.powi(3) - 3.0 * s * s + 1.0) * 0.1
                + (s.powi(3) - 2.0 * s * s + s) * t_total * -0.3
                + (-2.0 * s.powi(3) + 3.0 * s * s) * 0.25;
            assert!((a.p - direct).abs() < 1e-12, "t={t} {} vs {direct}", a.p);
        }
        assert_eq!(a, Axis { p: 0.25, v: 0.0 });
    }

    #[test]
    fn a_sudden_goal_change_keeps_position_and_velocity_continuous() {
        let dt = 0.01;
        let mut a = Axis::default();
        for _ in 0..10 {
            a = hermite_step(a, 0.1, 0.3, dt);
        }
        let before = a;
        let after = hermite_step(a, 0.3, 0.2, dt);
        // One cycle moves the foot by about v·dt, not by the goal jump.
        assert!((after.p - before.p).abs() < 0.02, "{before:?} -> {after:?}");
        assert!((after.v - before.v).abs() < 2.0, "{before:?} -> {after:?}");
    }

    #[test]
    fn swing_rises_to_step_height_and_lands() {
        let (t_step, dt, h) = (0.5, 0.01, 0.04);
        let mut f = SwingFoot::at_rest([0.0, -0.16, 0.0, 0.0]);
        let mut max_z: f64 = 0.0;
        let mut t = 0.0;
        while t_step - t > 1e-9 {
            f.step([0.1, -0.16, 0.2], t, t_step - t, dt, 0.5 * t_step, h, 0.0);
            max_z = max_z.max(f.z.p);
            t += dt;
        }
        assert!((max_z - h).abs() < 0.002, "apex {max_z}");
        assert_eq!(f.pose(), [0.1, -0.16, 0.0, 0.2]);
        assert_eq!(f.velocity(), [0.0; 4]);
    }
}

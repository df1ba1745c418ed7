//! From the CoM reference point and the swing foot in the support frame S to
//! joint targets: the trunk held upright above the pendulum's CoM, the
//! support sole at the origin of S, the swing sole on its spline, then IK.

use capstep_interfaces::messages::Legs;
use capstep_model::robot::{Robot, Side};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::params::MotionParams;
use crate::swing::SwingFoot;

/// Turns the motion state into joint angles.
#[derive(Debug, Clone)]
pub struct LegTargets {
    robot: Robot,
    params: MotionParams,
}

impl LegTargets {
    pub fn new(robot: Robot, params: MotionParams) -> Self {
        Self { robot, params }
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The standing pose as a motion state on the support sole `side`: the
    /// CoM reference point (cx, ċx, cy, ċy) at rest, and the other sole's pose
    /// (x, y, z, yaw), both in S.
    pub fn standing_state(&self, side: Side) -> ([f64; 4], [f64; 4]) {
        let fk = self.robot.fk(&self.robot.standing_pose());
        let c = fk.com_reference_in_sole(side);
        let other = fk.other_sole_in_sole(side);
        let t = other.translation.vector;
        let yaw = other.rotation.euler_angles().2;
        ([c.x, 0.0, c.y, 0.0], [t.x, t.y, t.z, yaw])
    }

    /// The trunk frame B in S: above the CoM reference point at the pendulum
    /// height, yawed halfway towards the swing foot, pitched by `trunk_pitch`.
    pub fn trunk_in_support(
        &self,
        c: &[f64; 4],
        swing: &SwingFoot,
        height_offset: f64,
    ) -> Isometry3<f64> {
        let yaw = 0.5 * swing.yaw.p;
        Isometry3::from_parts(
            Translation3::new(c[0], c[2], self.params.com_height + height_offset),
            UnitQuaternion::from_euler_angles(0.0, self.params.trunk_pitch, yaw),
        )
    }

    /// Joint targets for support sign λ, pendulum state `c` and swing foot,
    /// and whether IK had to clamp an unreachable pose. A pose that IK cannot
    /// solve at all (non-finite) keeps the previous targets.
    pub fn joint_targets(
        &self,
        lambda: i8,
        c: &[f64; 4],
        swing: &SwingFoot,
        height_offset: f64,
        q_last: Option<&Legs>,
    ) -> (Legs, bool) {
        let trunk_inv = self.trunk_in_support(c, swing, height_offset).inverse();
        let support = trunk_inv;
        let [x, y, z, yaw] = swing.pose();
        let swing_sole = trunk_inv
            * Isometry3::from_parts(
                Translation3::from(Vector3::new(x, y, z)),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            );
        let (left, right) = match Side::of_support(lambda) {
            Side::Left => (support, swing_sole),
            Side::Right => (swing_sole, support),
        };
        match self.robot.ik_clamped(&left, &right) {
            Ok(result) => result,
            Err(_) => (
                q_last
                    .copied()
                    .unwrap_or_else(|| self.robot.standing_pose()),
                true,
            ),
        }
    }
}

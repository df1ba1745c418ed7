//! The robot description and its kinematics.
//!
//! One source of truth for every layer: `model/robot.urdf`, embedded in the
//! binary ([`DEFAULT_URDF`]) so that every process finds it from any working
//! directory, or loaded from a file with [`Robot::from_urdf_file`].
//!
//! Frames (SI units, right-handed, x forward, y left, z up):
//! - **B**, trunk: origin at the CoM reference point of the paper (§I, "a
//!   fixed point on the upper body in the center between the hip joints"),
//!   the midpoint of the two hip joint centres.
//! - Each link frame: at q = 0 parallel to B; origin at the joint that moves
//!   the link (hip joint centre for the hip links and the thigh, knee, ankle
//!   joint centre for the ankle link and the foot).
//! - **Sole** frame of a foot: origin at the centre of the sole (the bottom
//!   face of the foot box), axes of the foot link.
//!
//! Joint sign conventions (right-hand rule about the parent link's axes, the
//! same for both legs, not mirrored): `hip_pitch < 0` swings the thigh
//! forward, `knee > 0` bends the knee, `ankle_pitch < 0` raises the toes
//! relative to the shank, `hip_roll > 0` moves the foot to the left (+y),
//! `hip_yaw > 0` turns the leg to the left. A mirror-symmetric pose has equal
//! pitch and knee angles and opposite yaw and roll angles on the two legs.

mod config;
mod description;
mod dynamics;
mod fk;
mod ik;
pub mod profile;
mod urdf;

pub use config::{FootBox, RobotConfig};
pub use description::{FootGeometry, JointInfo, JointLimit, Leg, LinkInfo, Robot, STANDING_LEG};
pub use dynamics::single_support_torques;
pub use fk::{Fk, LegFk};
pub use ik::{ClampedIk, IkError, Unreachable, LIMIT_TOL, REFINED_EXACT};
pub use urdf::{read_urdf, RobotError};

use capstep_interfaces::messages::{LegJoints, Legs};

/// The robot description shipped with capstep (`model/robot.urdf`).
pub const DEFAULT_URDF: &str = include_str!("../../robot.urdf");

/// Name of the builtin robot's trunk link, the root of its kinematic tree
/// (frame B). Other robots' names are whatever their URDF says.
pub const TRUNK_LINK: &str = "trunk";

/// The six links of the builtin robot's legs moved by the six joints, in
/// [`LegJoints::NAMES`] order (link `i` is the child of joint `i`), without
/// the side prefix.
pub const LEG_LINKS: [&str; 6] = [
    "hip_yaw_link",
    "hip_roll_link",
    "thigh",
    "shank",
    "ankle_pitch_link",
    "foot",
];

/// A leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// Left, then right: the order of [`Legs::to_array`].
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// Prefix of the side's joint and link names in the URDF.
    pub fn prefix(self) -> &'static str {
        match self {
            Side::Left => "left_",
            Side::Right => "right_",
        }
    }

    /// Sign of the side's hip offset along y of B: +1 left, -1 right.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    /// 0 for left, 1 for right.
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }

    /// The side of the support foot that support sign λ names (paper §V:
    /// `LAMBDA_RIGHT_SUPPORT` the right foot, `LAMBDA_LEFT_SUPPORT` the left).
    pub fn of_support(lambda: i8) -> Side {
        if lambda == capstep_interfaces::LAMBDA_RIGHT_SUPPORT {
            Side::Right
        } else {
            Side::Left
        }
    }

    /// Support sign λ with this side's foot on the ground.
    pub fn support_lambda(self) -> i8 {
        match self {
            Side::Left => capstep_interfaces::LAMBDA_LEFT_SUPPORT,
            Side::Right => capstep_interfaces::LAMBDA_RIGHT_SUPPORT,
        }
    }

    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// This side's joints of `q`.
    pub fn of(self, q: &Legs) -> &LegJoints {
        match self {
            Side::Left => &q.left,
            Side::Right => &q.right,
        }
    }

    /// This side's joints of `q`, mutable.
    pub fn of_mut(self, q: &mut Legs) -> &mut LegJoints {
        match self {
            Side::Left => &mut q.left,
            Side::Right => &mut q.right,
        }
    }
}

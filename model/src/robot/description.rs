//! The robot's facts: links, joints, masses, foot and leg dimensions.

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

use super::Side;
use capstep_interfaces::messages::{LegJoints, Legs};

/// Standing pose of one leg, rad: slightly bent knees (hip pitch -0.3, knee
/// 0.6, ankle pitch -0.3, all others 0). With both legs in it the trunk is
/// upright, the soles are flat and each ankle is straight below its hip.
pub const STANDING_LEG: LegJoints = LegJoints {
    hip_yaw: 0.0,
    hip_roll: 0.0,
    hip_pitch: -0.3,
    knee: 0.6,
    ankle_pitch: -0.3,
    ankle_roll: 0.0,
};

/// Mass properties of one link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkInfo {
    /// URDF link name, with the side prefix for leg links.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: Vector3<f64>,
    /// Inertia tensor about the link's CoM, in the link frame's axes, kg·m².
    pub inertia: Matrix3<f64>,
}

/// Limits of one revolute joint, from the URDF `<limit>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    /// Lowest angle, rad.
    pub lower: f64,
    /// Highest angle, rad.
    pub upper: f64,
    /// Maximum torque, N·m.
    pub effort: f64,
    /// Maximum rate, rad/s.
    pub velocity: f64,
}

impl JointLimit {
    /// `q` clamped to `[lower, upper]`.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }

    /// Whether `q` lies within `[lower - tol, upper + tol]`.
    pub fn contains(&self, q: f64, tol: f64) -> bool {
        q >= self.lower - tol && q <= self.upper + tol
    }
}

/// One revolute joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    /// URDF joint name, e.g. `left_knee`.
    pub name: String,
    /// Pose of the child link frame in the parent link frame at q = 0.
    pub origin: Isometry3<f64>,
    /// Rotation axis in the child (and, at q = 0, parent) link frame.
    pub axis: Unit<Vector3<f64>>,
    pub limit: JointLimit,
}

/// One leg: its joints and links in [`LegJoints::NAMES`] order (link `i` is
/// moved by joint `i`) and the dimensions the analytic IK uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    pub side: Side,
    pub joints: [JointInfo; 6],
    pub links: [LinkInfo; 6],
    /// Hip joint centre (intersection of the three hip axes) in B, m; the
    /// hip pitch joint's position when the axes do not meet.
    pub hip: Vector3<f64>,
    /// Whether the three hip axes meet in one point (the closed-form IK is
    /// then exact; else it is refined against FK).
    pub spherical_hip: bool,
    /// Thigh length, hip joint centre to knee axis, m.
    pub thigh: f64,
    /// Shank length, knee axis to ankle joint centre, m.
    pub shank: f64,
    /// Sole centre in the foot link frame (origin at the ankle joint centre), m.
    pub sole: Vector3<f64>,
}

impl Leg {
    /// Joint limits in [`LegJoints::NAMES`] order.
    pub fn limits(&self) -> [JointLimit; 6] {
        self.joints.clone().map(|j| j.limit)
    }

    /// Whether every angle of `q` is within its limits (± `tol`, rad).
    pub fn within_limits(&self, q: &LegJoints, tol: f64) -> bool {
        q.to_array()
            .iter()
            .zip(self.joints.iter())
            .all(|(a, j)| j.limit.contains(*a, tol))
    }

    /// `q` with every angle clamped to its limits.
    pub fn clamp(&self, q: &LegJoints) -> LegJoints {
        let mut a = q.to_array();
        for (v, j) in a.iter_mut().zip(self.joints.iter()) {
            *v = j.limit.clamp(*v);
        }
        LegJoints::from_array(a)
    }

    /// Sum of the leg's link masses, kg.
    pub fn mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }
}

/// The flat rectangular sole of a foot (the foot link's collision box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootGeometry {
    /// Extent along the foot's x, m.
    pub length: f64,
    /// Extent along the foot's y, m.
    pub width: f64,
    /// Box height, m.
    pub thickness: f64,
    /// Sole centre relative to the ankle joint centre, in the foot frame, m
    /// (x > 0: the ankle is behind the sole centre; z < 0: below the ankle).
    pub sole_offset: Vector3<f64>,
}

impl FootGeometry {
    /// Height of the ankle joint centre above the sole, m.
    pub fn ankle_height(&self) -> f64 {
        -self.sole_offset.z
    }
}

/// The robot: the trunk and two legs, parsed and checked from a URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub(super) name: String,
    pub(super) trunk: LinkInfo,
    pub(super) legs: [Leg; 2],
    pub(super) foot: FootGeometry,
}

impl Robot {
    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Total mass of the trunk and both legs, kg.
    pub fn total_mass(&self) -> f64 {
        self.trunk.mass + self.legs.iter().map(Leg::mass).sum::<f64>()
    }

    /// The trunk link (frame B), mass properties in B.
    pub fn trunk(&self) -> &LinkInfo {
        &self.trunk
    }

    pub fn leg(&self, side: Side) -> &Leg {
        &self.legs[side.index()]
    }

    /// Every link: the trunk, then the left leg's and the right leg's links.
    pub fn links(&self) -> impl Iterator<Item = &LinkInfo> {
        std::iter::once(&self.trunk).chain(self.legs.iter().flat_map(|l| l.links.iter()))
    }

    /// The link named `name`, if any.
    pub fn link(&self, name: &str) -> Option<&LinkInfo> {
        self.links().find(|l| l.name == name)
    }

    /// Name of the root link (frame B).
    pub fn trunk_name(&self) -> &str {
        &self.trunk.name
    }

    /// The sole of each foot (both feet are checked to be equal).
    pub fn foot(&self) -> &FootGeometry {
        &self.foot
    }

    /// Lateral distance between the two hip joint centres, m.
    pub fn hip_spacing(&self) -> f64 {
        self.legs[0].hip.y - self.legs[1].hip.y
    }

    /// Thigh length (hip centre to knee), m.
    pub fn thigh_length(&self) -> f64 {
        self.legs[0].thigh
    }

    /// Shank length (knee to ankle centre), m.
    pub fn shank_length(&self) -> f64 {
        self.legs[0].shank
    }

    /// Joint limits of a leg in [`LegJoints::NAMES`] order.
    pub fn joint_limits(&self, side: Side) -> [JointLimit; 6] {
        self.leg(side).limits()
    }

    /// The standing pose: [`STANDING_LEG`] on both legs.
    pub fn standing_pose(&self) -> Legs {
        Legs {
            left: STANDING_LEG,
            right: STANDING_LEG,
        }
    }

    /// Height of the CoM reference point (origin of B) above the soles in the
    /// standing pose, m: the pendulum height of the LIP.
    pub fn standing_com_reference_height(&self) -> f64 {
        -self
            .fk(&self.standing_pose())
            .left
            .sole
            .translation
            .vector
            .z
    }

    /// Whole-body CoM in the standing pose relative to the left sole centre,
    /// in the sole frame, m (z is its height above the ground).
    pub fn standing_com_over_left_sole(&self) -> Vector3<f64> {
        let fk = self.fk(&self.standing_pose());
        fk.com_in_sole(Side::Left)
    }
}

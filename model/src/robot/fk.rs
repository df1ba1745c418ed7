//! Forward kinematics: link and sole poses and the whole-body CoM from joint
//! angles.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::description::{Leg, Robot};
use super::Side;
use capstep_interfaces::messages::{LegJoints, Legs};

/// Forward kinematics of one leg. Poses map link coordinates into the frame
/// the [`Fk`] is expressed in (B unless an attitude was given).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegFk {
    /// Pose of each link frame, in [`super::LEG_LINKS`] order.
    pub links: [Isometry3<f64>; 6],
    /// Pose of the sole frame (sole centre, foot axes).
    pub sole: Isometry3<f64>,
}

impl LegFk {
    /// Pose of the foot link frame (origin at the ankle joint centre).
    pub fn foot(&self) -> &Isometry3<f64> {
        &self.links[5]
    }

    /// Ankle joint centre.
    pub fn ankle(&self) -> Vector3<f64> {
        self.links[5].translation.vector
    }
}

/// Forward kinematics of the whole robot.
///
/// Expressed in B ([`Robot::fk`]) or, with a trunk attitude
/// ([`Robot::fk_with_attitude`]), in the frame with the origin of B and the
/// axes of W (gravity along -z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fk {
    /// Pose of the trunk frame B: the identity, or the trunk attitude.
    pub trunk: Isometry3<f64>,
    pub left: LegFk,
    pub right: LegFk,
    /// Whole-body CoM, m.
    pub com: Vector3<f64>,
}

impl Fk {
    pub fn leg(&self, side: Side) -> &LegFk {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// Pose of a sole frame.
    pub fn sole(&self, side: Side) -> &Isometry3<f64> {
        &self.leg(side).sole
    }

    /// The CoM reference point between the hips (origin of B), m.
    pub fn com_reference(&self) -> Vector3<f64> {
        self.trunk.translation.vector
    }

    /// The CoM reference point in the sole frame of `side`, m.
    pub fn com_reference_in_sole(&self, side: Side) -> Vector3<f64> {
        self.sole(side)
            .inverse_transform_point(&self.com_reference().into())
            .coords
    }

    /// The whole-body CoM in the sole frame of `side`, m.
    pub fn com_in_sole(&self, side: Side) -> Vector3<f64> {
        self.sole(side)
            .inverse_transform_point(&self.com.into())
            .coords
    }

    /// Pose of the other sole in the sole frame of `side`.
    pub fn other_sole_in_sole(&self, side: Side) -> Isometry3<f64> {
        self.sole(side).inverse() * self.sole(side.other())
    }

    /// Every pose premultiplied by `t` (a change of the frame the result is
    /// expressed in).
    pub fn transformed(&self, t: &Isometry3<f64>) -> Fk {
        let leg = |l: &LegFk| LegFk {
            links: l.links.map(|p| t * p),
            sole: t * l.sole,
        };
        Fk {
            trunk: t * self.trunk,
            left: leg(&self.left),
            right: leg(&self.right),
            com: t.transform_point(&self.com.into()).coords,
        }
    }
}

/// Pose of a joint's child link in its parent link: origin · rot(axis, q).
fn joint_pose(leg: &Leg, i: usize, q: f64) -> Isometry3<f64> {
    let j = &leg.joints[i];
    j.origin * UnitQuaternion::from_axis_angle(&j.axis, q)
}

impl Robot {
    /// Forward kinematics of one leg in B.
    pub fn leg_fk(&self, side: Side, q: &LegJoints) -> LegFk {
        let leg = self.leg(side);
        let a = q.to_array();
        let mut links = [Isometry3::identity(); 6];
        let mut t = Isometry3::identity();
        for (i, l) in links.iter_mut().enumerate() {
            t *= joint_pose(leg, i, a[i]);
            *l = t;
        }
        let sole = links[5] * Translation3::from(leg.sole);
        LegFk { links, sole }
    }

    /// Whole-body CoM in B from the two legs' forward kinematics, m.
    pub fn com(&self, left: &LegFk, right: &LegFk) -> Vector3<f64> {
        let mut sum = self.trunk.com * self.trunk.mass;
        for (leg, fk) in self.legs.iter().zip([left, right]) {
            for (link, pose) in leg.links.iter().zip(fk.links.iter()) {
                sum += pose.transform_point(&link.com.into()).coords * link.mass;
            }
        }
        sum / self.total_mass()
    }

    /// Forward kinematics of the whole robot in B.
    pub fn fk(&self, q: &Legs) -> Fk {
        let left = self.leg_fk(Side::Left, &q.left);
        let right = self.leg_fk(Side::Right, &q.right);
        let com = self.com(&left, &right);
        Fk {
            trunk: Isometry3::identity(),
            left,
            right,
            com,
        }
    }

    /// Every link's URDF name with its pose from `fk` (for transforms in a
    /// viewer): the trunk, then the left leg's and the right leg's links.
    pub fn link_poses<'a>(
        &'a self,
        fk: &'a Fk,
    ) -> impl Iterator<Item = (&'a str, Isometry3<f64>)> + 'a {
        let legs = Side::BOTH.into_iter().flat_map(move |side| {
            let names = self.leg(side).links.iter().map(|l| l.name.as_str());
            names.zip(fk.leg(side).links)
        });
        std::iter::once((self.trunk.name.as_str(), fk.trunk)).chain(legs)
    }

    /// Forward kinematics in the frame with the origin of B and the axes of W,
    /// given the trunk attitude (B → W, e.g. from the IMU).
    pub fn fk_with_attitude(&self, q: &Legs, attitude: &UnitQuaternion<f64>) -> Fk {
        self.fk(q)
            .transformed(&Isometry3::from_parts(Translation3::identity(), *attitude))
    }
}

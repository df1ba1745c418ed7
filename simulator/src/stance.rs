//! Joint targets of test stances, from the model's IK.

use capstep_interfaces::Legs;
use capstep_model::robot::{Robot, Side};
use nalgebra::{Isometry3, Translation3, Vector3};

/// Joint angles that stand on the left sole alone: the whole-body CoM over
/// its centre, the right sole `lift` m above the ground (fixed-point
/// iteration on the trunk's offset).
pub fn one_leg(lift: f64) -> Legs {
    let r = Robot::builtin();
    let standing = r.fk(&r.standing_pose());
    let right = standing.other_sole_in_sole(Side::Left);
    let mut shift = Vector3::zeros();
    let mut q = r.standing_pose();
    for _ in 0..20 {
        // Trunk at `shift` over the left sole; both soles relative to it.
        let trunk = Isometry3::from(Translation3::from(
            standing.com_reference_in_sole(Side::Left) + shift,
        ));
        let lifted = Translation3::new(0.0, 0.0, lift) * right;
        q = r
            .ik(&trunk.inverse(), &(trunk.inverse() * lifted))
            .expect("the builtin robot reaches its one-leg stance");
        let com = r.fk(&q).com_in_sole(Side::Left);
        shift.x -= com.x;
        shift.y -= com.y;
    }
    q
}

//! What capstep derives from a robot description (`capstep robot`): the
//! pendulum, the sole's ZMP bounds and the legs' step bounds.
//!
//! The pendulum follows from the masses: C = sqrt(g / h), eq. (1), h the
//! whole-body CoM height above the soles in the standing pose. The bounds
//! follow from the geometry with the fractions the shipped 13.5 kg robot uses
//! (its `Params::default()`), so that robots of other sizes keep its
//! proportions:
//! - ZMP: [`ZMP_TOE`] of the sole's half length towards the toe, [`ZMP_HEEL`]
//!   towards the heel, [`ZMP_SIDE`] of its half width to each side, about the
//!   sole centre;
//! - footstep F_x: [`REACH_USED`] of the leg's reach at the standing hip
//!   height, sqrt((l₁ + l₂)² − d²), d the standing hip-ankle distance.

use serde::Serialize;

use super::{Robot, Side};
use crate::lip::GRAVITY;
use capstep_interfaces::messages::LegJoints;

/// Fraction of the sole's half length the ZMP may use towards the toe.
pub const ZMP_TOE: f64 = 0.7;
/// Fraction of the sole's half length the ZMP may use towards the heel.
pub const ZMP_HEEL: f64 = 0.5;
/// Fraction of the sole's half width the ZMP may use to each side.
pub const ZMP_SIDE: f64 = 0.7;
/// Fraction of the leg's reach a footstep may use.
pub const REACH_USED: f64 = 0.9;

/// A robot's facts and what capstep derives from them, SI units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    pub name: String,
    pub mass: f64,
    pub trunk_mass: f64,
    pub links: usize,
    /// The leg joints, hip yaw to ankle roll: left, right.
    pub legs: [[String; 6]; 2],
    /// Whether the three hip axes meet (else the IK refines its closed form).
    pub spherical_hip: bool,
    pub hip_spacing: f64,
    pub thigh: f64,
    pub shank: f64,
    /// Foot box: length, width, thickness.
    pub foot: [f64; 3],
    /// Ankle centre above the sole.
    pub ankle_height: f64,
    /// Sole centre ahead of the ankle.
    pub sole_ahead: f64,
    /// Standing pose: whole-body CoM above the soles (the LIP height h).
    pub com_height: f64,
    /// Standing pose: the CoM reference point B above the soles.
    pub reference_height: f64,
    /// C = sqrt(g / h), 1/s, eq. (1).
    #[serde(rename = "C")]
    pub c: f64,
    /// Sagittal ZMP bounds [heel, toe] about the sole centre.
    pub zmp_x: [f64; 2],
    /// Lateral ZMP bounds [outer, inner].
    pub zmp_y: [f64; 2],
    /// The leg's reach ahead of the hip at the standing hip height.
    pub reach: f64,
    /// Sagittal footstep bounds on F_x.
    pub step_x: [f64; 2],
}

/// `capstep robot`'s check of the IK: IK of the sole poses that FK gives for joint angles spread over the
/// limits, and FK of the result: the largest pose error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoundTrip {
    /// Poses tried, both legs.
    pub poses: usize,
    /// Poses the IK refused (it must refuse none).
    pub refused: usize,
    /// Largest position (m) or rotation (rad) error.
    pub worst: f64,
}

impl RoundTrip {
    /// Every joint at 3 points of its range (¼, ½, ¾), both legs: 1458 poses.
    pub fn over_workspace(robot: &Robot) -> RoundTrip {
        let mut rt = RoundTrip {
            poses: 0,
            refused: 0,
            worst: 0.0,
        };
        for side in Side::BOTH {
            let limits = robot.joint_limits(side);
            for n in 0..3usize.pow(6) {
                let q: [f64; 6] = std::array::from_fn(|i| {
                    let f = [0.25, 0.5, 0.75][n / 3usize.pow(i as u32) % 3];
                    limits[i].lower + f * (limits[i].upper - limits[i].lower)
                });
                let sole = robot.leg_fk(side, &LegJoints::from_array(q)).sole;
                rt.poses += 1;
                match robot.leg_ik(side, &sole) {
                    Ok(back) => {
                        let again = robot.leg_fk(side, &back).sole;
                        let e = (again.translation.vector - sole.translation.vector)
                            .amax()
                            .max((again.rotation * sole.rotation.inverse()).angle());
                        rt.worst = rt.worst.max(e);
                    }
                    Err(_) => rt.refused += 1,
                }
            }
        }
        rt
    }
}

impl Profile {
    /// The profile of `robot`.
    pub fn of(robot: &Robot) -> Profile {
        let left = robot.leg(Side::Left);
        let names = |s: Side| robot.leg(s).joints.clone().map(|j| j.name);
        let foot = robot.foot();
        let h = robot.standing_com_over_left_sole().z;
        let fk = robot.fk(&robot.standing_pose());
        let d = (fk.left.ankle() - left.hip).norm();
        let legl = left.thigh + left.shank;
        let reach = (legl * legl - d * d).max(0.0).sqrt();
        let (hl, hw) = (foot.length / 2.0, foot.width / 2.0);
        Profile {
            name: robot.name().to_owned(),
            mass: robot.total_mass(),
            trunk_mass: robot.trunk().mass,
            links: robot.links().count(),
            legs: [names(Side::Left), names(Side::Right)],
            spherical_hip: left.spherical_hip,
            hip_spacing: robot.hip_spacing(),
            thigh: left.thigh,
            shank: left.shank,
            foot: [foot.length, foot.width, foot.thickness],
            ankle_height: foot.ankle_height(),
            sole_ahead: foot.sole_offset.x,
            com_height: h,
            reference_height: robot.standing_com_reference_height(),
            c: (GRAVITY / h).sqrt(),
            zmp_x: [-ZMP_HEEL * hl, ZMP_TOE * hl],
            zmp_y: [-ZMP_SIDE * hw, ZMP_SIDE * hw],
            reach,
            step_x: [-REACH_USED * reach, REACH_USED * reach],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The builtin robot's profile is the shipped balance defaults'
    /// (`capstep_balance::Params::default()`), which were set by hand.
    #[test]
    fn the_builtin_profile_is_the_shipped_one() {
        let p = Profile::of(&Robot::builtin());
        assert!((p.c - 4.2032).abs() < 1e-4, "C {}", p.c);
        assert!((p.zmp_x[0] + 0.05).abs() < 1e-12 && (p.zmp_x[1] - 0.07).abs() < 1e-12);
        assert!((p.zmp_y[1] - 0.035).abs() < 1e-12);
        assert!((p.step_x[1] - 0.15).abs() < 0.005, "step_x {:?}", p.step_x);
        assert!((p.reference_height - 0.585).abs() < 1e-3);
        assert_eq!(p.legs[0][3], "left_knee");
        let rt = RoundTrip::over_workspace(&Robot::builtin());
        assert_eq!((rt.poses, rt.refused), (1458, 0));
        assert!(rt.worst < 1e-9, "{rt:?}");
    }
}

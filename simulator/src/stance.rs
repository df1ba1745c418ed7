//! Test stances: joint targets from the model's IK, the maneuver that puts
//! the held robot's whole weight on one sole, and how far that sole moves.

use capstep_interfaces::Legs;
use capstep_model::angle::yaw;
use capstep_model::robot::{Robot, Side};
use nalgebra::{Isometry3, Translation3, Vector3};

use crate::{CycleInput, Sim, SimError};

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

/// Moves the held robot onto its left sole: 1 s to shift the CoM over it,
/// 1 s to lift the right sole 3 cm, then 2 s held for the contact to settle
/// (the sole rocks by about 0.1 mm in the contact's compliance, and does not
/// drift).
/// Returns the held one-leg pose.
pub fn onto_left_sole(sim: &mut Sim) -> Result<Legs, SimError> {
    let (start, over, end) = (sim.standing(), one_leg(0.0), one_leg(0.03));
    let blend = |a: &Legs, b: &Legs, s: f64| {
        let s = s.clamp(0.0, 1.0);
        let s = s * s * (3.0 - 2.0 * s);
        let (a, b) = (a.to_array(), b.to_array());
        Legs::from_array(std::array::from_fn(|i| a[i] + s * (b[i] - a[i])))
    };
    let cycles = (4.0 / sim.period()).round() as usize;
    for k in 0..cycles {
        let t = k as f64 * sim.period();
        let q = match t {
            t if t < 1.0 => blend(&start, &over, t),
            t if t < 2.0 => blend(&over, &end, t - 1.0),
            _ => end,
        };
        sim.step(&CycleInput {
            q,
            ..Default::default()
        })?;
    }
    Ok(end)
}

/// How far the left sole moved while held: the worst horizontal slide (m),
/// turn about z (rad) and sink below the ground (m), and whether the robot
/// fell.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SoleDrift {
    pub slide: f64,
    pub turn: f64,
    pub sink: f64,
    pub fell: bool,
}

/// Holds the targets `q` for `cycles` control cycles and measures the left
/// sole against where it was at the start ([`onto_left_sole`] first).
pub fn hold_left_sole(sim: &mut Sim, q: Legs, cycles: usize) -> Result<SoleDrift, SimError> {
    let o0 = sim.observe();
    let (p0, yaw0) = (o0.truth.foot_pos[0], yaw(&o0.truth.foot_quat[0]));
    let held = CycleInput {
        q,
        ..Default::default()
    };
    let mut d = SoleDrift::default();
    for _ in 0..cycles {
        let o = sim.step(&held)?;
        let p = o.truth.foot_pos[0];
        d.slide = d.slide.max((p[0] - p0[0]).hypot(p[1] - p0[1]));
        d.turn = d.turn.max((yaw(&o.truth.foot_quat[0]) - yaw0).abs());
        d.sink = d.sink.max(-p[2]);
        d.fell |= o.truth.fallen;
    }
    Ok(d)
}

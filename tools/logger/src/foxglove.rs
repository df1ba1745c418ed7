//! The viewer topics of a log, built from one cycle's messages (pure, no I/O),
//! as the Foxglove SDK's own protobuf types (`foxglove::messages`):
//!
//! - `/tf`, `foxglove.FrameTransforms`: `world` → `trunk` from the ground-truth
//!   trunk pose, and each URDF link relative to its URDF parent link from the
//!   measured joint angles through the model's forward kinematics, so that a
//!   3D panel with the URDF (model/robot.urdf) moves the robot.
//! - `/markers`, `foxglove.SceneUpdate` in frame `world` (W): the CoM (red),
//!   the ZMP (green), the capture point (blue), the planned next footstep
//!   (orange) and both feet (grey, darker when loaded).
//!
//! A transform or marker with a NaN or ±∞ is left out (the viewer keeps
//! showing its last pose); the builders say whether they left one out.

use capstep_interfaces::{GroundTruth, Sensors, StepPlan, LAMBDA_LEFT_SUPPORT};
use capstep_model::angle::yaw;
use capstep_model::robot::{FootGeometry, Robot};
use foxglove::messages::{
    Color, CubePrimitive, Duration, FrameTransform, FrameTransforms, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Topic of the link transforms.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the markers.
pub const MARKERS_TOPIC: &str = "/markers";
/// The fixed frame of the markers and the root of the transform tree: W.
pub const WORLD: &str = "world";

/// Sim time `t` (s) as a Foxglove time {sec, nsec}; negative or non-finite
/// times become 0.
pub fn stamp(t: f64) -> Timestamp {
    let ns = log_time_ns(t);
    Timestamp::new(
        u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
        (ns % 1_000_000_000) as u32,
    )
}

/// Sim time `t` (s) as MCAP log time, ns; negative or non-finite times become 0.
pub fn log_time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

fn xyz(v: &Vector3<f64>) -> foxglove::messages::Vector3 {
    foxglove::messages::Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn quat(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn finite_pose(p: &Isometry3<f64>) -> bool {
    p.translation.vector.iter().all(|v| v.is_finite())
        && p.rotation.coords.iter().all(|v| v.is_finite())
}

/// (w, x, y, z) as a unit quaternion; a zero or non-finite one becomes identity.
fn unit(q: &[f64; 4]) -> UnitQuaternion<f64> {
    let raw = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    if raw.norm().is_finite() && raw.norm() > 0.0 {
        UnitQuaternion::from_quaternion(raw)
    } else {
        UnitQuaternion::identity()
    }
}

fn transform(t: Timestamp, parent: &str, child: &str, pose: &Isometry3<f64>) -> FrameTransform {
    FrameTransform {
        timestamp: Some(t),
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(xyz(&pose.translation.vector)),
        rotation: Some(quat(&pose.rotation)),
    }
}

/// The link transforms of one cycle: `world` → trunk (ground truth in W),
/// then each leg link relative to its parent in the URDF chain. The flag:
/// a transform with a NaN or ±∞ was left out.
pub fn frame_transforms(
    robot: &Robot,
    sensors: &Sensors,
    truth: &GroundTruth,
) -> (FrameTransforms, bool) {
    let t = stamp(truth.header.t);
    let fk = robot.fk(&sensors.q);
    let poses: Vec<(&str, Isometry3<f64>)> = robot.link_poses(&fk).collect();
    let mut out = Vec::with_capacity(poses.len());
    let trunk_w = Isometry3::from_parts(
        Translation3::new(truth.trunk_pos[0], truth.trunk_pos[1], truth.trunk_pos[2]),
        unit(&truth.trunk_quat),
    );
    let mut left_out = false;
    let mut push =
        |out: &mut Vec<FrameTransform>, parent: &str, child: &str, p: &Isometry3<f64>| {
            if finite_pose(p) {
                out.push(transform(t, parent, child, p));
            } else {
                left_out = true;
            }
        };
    let Some(((trunk, trunk_b), legs)) = poses.split_first() else {
        return (FrameTransforms { transforms: out }, false);
    };
    // FK puts B at the trunk link's frame (identity), so W → trunk is the truth.
    push(&mut out, WORLD, trunk, &trunk_w);
    // Links come trunk first, then each leg from the hip down: a link's parent
    // is the previous link of the same side, or the trunk for the first one.
    let mut parent: (&str, Isometry3<f64>) = (trunk, *trunk_b);
    for (name, pose) in legs {
        let same_leg = side_of(parent.0).is_some() && side_of(parent.0) == side_of(name);
        if !same_leg {
            parent = (trunk, *trunk_b);
        }
        let rel = parent.1.inverse() * pose;
        push(&mut out, parent.0, name, &rel);
        parent = (name, *pose);
    }
    (FrameTransforms { transforms: out }, left_out)
}

fn side_of(name: &str) -> Option<&str> {
    name.split_once('_')
        .map(|(s, _)| s)
        .filter(|s| *s == "left" || *s == "right")
}

fn entity(t: Timestamp, id: &str) -> SceneEntity {
    SceneEntity {
        timestamp: Some(t),
        frame_id: WORLD.to_owned(),
        id: id.to_owned(),
        lifetime: Some(Duration::default()),
        ..Default::default()
    }
}

/// A box or sphere: pose (position, yaw), size, color. `None` when a
/// number is NaN or ±∞.
struct Shape {
    pose: Pose,
    size: foxglove::messages::Vector3,
    color: Color,
}

fn shape(p: Vector3<f64>, yaw: f64, size: [f64; 3], rgba: [f64; 4]) -> Option<Shape> {
    if !(p.iter().all(|v| v.is_finite()) && yaw.is_finite()) {
        return None;
    }
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    Some(Shape {
        pose: Pose {
            position: Some(xyz(&p)),
            orientation: Some(quat(&q)),
        },
        size: foxglove::messages::Vector3 {
            x: size[0],
            y: size[1],
            z: size[2],
        },
        color: Color {
            r: rgba[0],
            g: rgba[1],
            b: rgba[2],
            a: rgba[3],
        },
    })
}

fn sphere(s: Shape) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(s.pose),
        size: Some(s.size),
        color: Some(s.color),
    }
}

fn cube(s: Shape) -> CubePrimitive {
    CubePrimitive {
        pose: Some(s.pose),
        size: Some(s.size),
        color: Some(s.color),
    }
}

/// Points of the support frame S in W, given the plan's support sign λ and
/// the ground-truth feet: S has its origin at the support sole centre and its
/// x along the support foot's heading.
#[derive(Debug, Clone, Copy)]
pub struct SupportFrame {
    pub origin: Vector3<f64>,
    pub yaw: f64,
}

impl SupportFrame {
    /// S of support sign `lambda` (λ = -1: left foot) from the truth's feet.
    pub fn new(truth: &GroundTruth, lambda: i8) -> Self {
        let i = usize::from(lambda != LAMBDA_LEFT_SUPPORT);
        let p = truth.foot_pos[i];
        Self {
            origin: Vector3::new(p[0], p[1], p[2]),
            yaw: yaw(&truth.foot_quat[i]),
        }
    }

    /// The point (x, y) of S (on the ground) in W.
    pub fn point(&self, xy: [f64; 2]) -> Vector3<f64> {
        let (s, c) = self.yaw.sin_cos();
        self.origin + Vector3::new(c * xy[0] - s * xy[1], s * xy[0] + c * xy[1], 0.0)
    }
}

/// Capture point of the ground-truth CoM in W on the ground at height
/// `ground` (m): c + ċ/ω with ω = √(g/h), h the CoM height above the ground,
/// eq. (8) with the LIP of eq. (1). `None` when the CoM is not above ground.
pub fn capture_point(truth: &GroundTruth, ground: f64, g: f64) -> Option<Vector3<f64>> {
    let h = truth.com[2] - ground;
    (h > 0.0 && g > 0.0).then(|| {
        let w = (g / h).sqrt();
        Vector3::new(
            truth.com[0] + truth.com_vel[0] / w,
            truth.com[1] + truth.com_vel[1] / w,
            ground,
        )
    })
}

/// The markers of one cycle. `plan` adds the ZMP and the next footstep (both
/// given in S, placed in W through the truth's support foot). The flag: a
/// marker with a NaN or ±∞ was left out.
pub fn scene_update(
    truth: &GroundTruth,
    plan: Option<&StepPlan>,
    foot: &FootGeometry,
    g: f64,
) -> (SceneUpdate, bool) {
    let t = stamp(truth.header.t);
    let dot = 0.03;
    let mut left_out = false;
    let mut keep = |s: Option<Shape>| {
        left_out |= s.is_none();
        s
    };
    let com = Vector3::new(truth.com[0], truth.com[1], truth.com[2]);
    let ground = truth.foot_pos[0][2].min(truth.foot_pos[1][2]);
    let mut entities = Vec::new();
    let mut com_e = entity(t, "com");
    com_e
        .spheres
        .extend(keep(shape(com, 0.0, [dot; 3], [0.9, 0.1, 0.1, 1.0])).map(sphere));
    entities.push(com_e);
    if let Some(cp) = capture_point(truth, ground, g) {
        let mut e = entity(t, "capture_point");
        e.spheres
            .extend(keep(shape(cp, 0.0, [dot; 3], [0.1, 0.3, 0.9, 1.0])).map(sphere));
        entities.push(e);
    }
    let mut feet = entity(t, "feet");
    for i in 0..2 {
        let p = truth.foot_pos[i];
        let a = if truth.contact[i] { 0.9 } else { 0.35 };
        feet.cubes.extend(
            keep(shape(
                Vector3::new(p[0], p[1], p[2] + 0.001),
                yaw(&truth.foot_quat[i]),
                [foot.length, foot.width, 0.002],
                [0.5, 0.5, 0.5, a],
            ))
            .map(cube),
        );
    }
    entities.push(feet);
    if let Some(plan) = plan {
        let s = SupportFrame::new(truth, plan.lambda);
        let zmp = s.point(plan.z);
        let mut e = entity(t, "zmp");
        e.spheres
            .extend(keep(shape(zmp, 0.0, [dot; 3], [0.1, 0.8, 0.2, 1.0])).map(sphere));
        entities.push(e);
        // F is relative to the CoM at the exchange, s (eqs. (21), (24)).
        let step = s.point([plan.s[0] + plan.f[0], plan.s[2] + plan.f[1]]);
        let mut e = entity(t, "footstep_next");
        e.cubes.extend(
            keep(shape(
                step,
                s.yaw + plan.f_theta,
                [foot.length, foot.width, 0.004],
                [1.0, 0.55, 0.0, 0.6],
            ))
            .map(cube),
        );
        entities.push(e);
    }
    (
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        },
        left_out,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::Legs;

    fn standing_truth() -> GroundTruth {
        let mut g = GroundTruth::default();
        g.header.t = 1.25;
        g.trunk_pos = [0.1, 0.0, 0.6];
        g.trunk_quat = [1.0, 0.0, 0.0, 0.0];
        g.foot_pos = [[0.1, 0.05, 0.0], [0.1, -0.05, 0.0]];
        g.foot_quat = [[1.0, 0.0, 0.0, 0.0]; 2];
        g.com = [0.1, 0.0, 0.55];
        g.com_vel = [0.2, -0.1, 0.0];
        g
    }

    #[test]
    fn transforms_chain_every_link_to_its_urdf_parent() {
        let robot = Robot::builtin();
        let s = Sensors {
            q: Legs::default(),
            ..Default::default()
        };
        let (v, left_out) = frame_transforms(&robot, &s, &standing_truth());
        assert!(!left_out);
        let tf = &v.transforms;
        assert_eq!(tf.len(), 13);
        assert_eq!(tf[0].parent_frame_id, WORLD);
        assert_eq!(tf[0].child_frame_id, "trunk");
        assert_eq!(tf[0].translation.as_ref().unwrap().z, 0.6);
        assert_eq!(tf[0].timestamp.unwrap().sec(), 1);
        assert_eq!(tf[0].timestamp.unwrap().nsec(), 250_000_000);
        assert_eq!(tf[1].parent_frame_id, "trunk");
        assert_eq!(tf[1].child_frame_id, "left_hip_yaw_link");
        assert_eq!(tf[2].parent_frame_id, "left_hip_yaw_link");
        assert_eq!(tf[7].parent_frame_id, "trunk");
        assert_eq!(tf[12].child_frame_id, "right_foot");
        // Composing the chain gives back the FK pose of the foot in B.
        let fk = robot.fk(&s.q);
        let poses: Vec<_> = robot.link_poses(&fk).collect();
        let mut acc = Isometry3::identity();
        for t in &tf[1..7] {
            let tr = t.translation.as_ref().unwrap();
            let r = t.rotation.as_ref().unwrap();
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z));
            let p = Translation3::new(tr.x, tr.y, tr.z);
            acc *= Isometry3::from_parts(p, q);
        }
        let foot = poses[6].1;
        assert!((acc.translation.vector - foot.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn markers_place_zmp_and_footstep_through_the_support_foot() {
        let truth = standing_truth();
        let plan = StepPlan {
            lambda: LAMBDA_LEFT_SUPPORT,
            z: [0.02, -0.01],
            s: [0.05, 0.2, -0.08, 0.0],
            f: [0.1, -0.06],
            ..Default::default()
        };
        let foot = *Robot::builtin().foot();
        let v = scene_update(&truth, Some(&plan), &foot, 9.81);
        let (v, left_out) = v;
        assert!(!left_out);
        let by_id = |id: &str| v.entities.iter().find(|x| x.id == id).unwrap().clone();
        let pos = |p: &Option<Pose>| p.as_ref().unwrap().position.unwrap();
        let zmp = pos(&by_id("zmp").spheres[0].pose);
        assert!((zmp.x - 0.12).abs() < 1e-12);
        assert!((zmp.y - 0.04).abs() < 1e-12);
        let step = pos(&by_id("footstep_next").cubes[0].pose);
        assert!((step.x - 0.25).abs() < 1e-12);
        assert!((step.y - (0.05 - 0.14)).abs() < 1e-12);
        // Capture point: c + ċ/ω with ω = √(9.81/0.55).
        let w = (9.81f64 / 0.55).sqrt();
        let cp = pos(&by_id("capture_point").spheres[0].pose);
        assert!((cp.x - (0.1 + 0.2 / w)).abs() < 1e-12);
        assert!((cp.y - (-0.1 / w)).abs() < 1e-12);
        // A NaN leaves that marker out, and says so.
        let mut bad = truth;
        bad.com[0] = f64::NAN;
        let (v, left_out) = scene_update(&bad, Some(&plan), &foot, 9.81);
        assert!(left_out);
        assert!(v
            .entities
            .iter()
            .find(|e| e.id == "com")
            .unwrap()
            .spheres
            .is_empty());
    }

    #[test]
    fn yaw_of_a_turned_foot() {
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7);
        assert!((yaw(&[q.w, q.i, q.j, q.k]) - 0.7).abs() < 1e-12);
        assert_eq!(log_time_ns(-1.0), 0);
        assert_eq!(log_time_ns(f64::NAN), 0);
        assert_eq!(log_time_ns(0.01), 10_000_000);
    }
}

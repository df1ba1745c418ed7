//! The viewer topics of a log, built from one cycle's messages (pure, no I/O):
//!
//! - `/tf`, `foxglove.FrameTransforms`: `world` → `trunk` from the ground-truth
//!   trunk pose, and each URDF link relative to its URDF parent link from the
//!   measured joint angles through the model's forward kinematics, so that a
//!   3D panel with the URDF (model/robot.urdf) moves the robot.
//! - `/markers`, `foxglove.SceneUpdate` in frame `world` (W): the CoM (red),
//!   the ZMP (green), the capture point (blue), the planned next footstep
//!   (orange) and both feet (grey, darker when loaded).

use capstep_interfaces::{GroundTruth, Sensors, StepPlan, LAMBDA_LEFT_SUPPORT};
use capstep_model::angle::yaw;
use capstep_model::robot::{FootGeometry, Robot};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde_json::{json, Value};

/// Topic of the link transforms.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the markers.
pub const MARKERS_TOPIC: &str = "/markers";
/// The fixed frame of the markers and the root of the transform tree: W.
pub const WORLD: &str = "world";

/// Sim time `t` (s) as a Foxglove time {sec, nsec}; negative or non-finite
/// times become 0.
pub fn stamp(t: f64) -> Value {
    let ns = log_time_ns(t);
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Sim time `t` (s) as MCAP log time, ns; negative or non-finite times become 0.
pub fn log_time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

fn xyz(v: &Vector3<f64>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

fn quat(q: &UnitQuaternion<f64>) -> Value {
    json!({"x": q.i, "y": q.j, "z": q.k, "w": q.w})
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

fn transform(t: &Value, parent: &str, child: &str, pose: &Isometry3<f64>) -> Value {
    json!({
        "timestamp": t, "parent_frame_id": parent, "child_frame_id": child,
        "translation": xyz(&pose.translation.vector), "rotation": quat(&pose.rotation)
    })
}

/// The link transforms of one cycle: `world` → trunk (ground truth in W),
/// then each leg link relative to its parent in the URDF chain.
pub fn frame_transforms(robot: &Robot, sensors: &Sensors, truth: &GroundTruth) -> Value {
    let t = stamp(truth.header.t);
    let fk = robot.fk(&sensors.q);
    let poses: Vec<(&str, Isometry3<f64>)> = robot.link_poses(&fk).collect();
    let mut out = Vec::with_capacity(poses.len());
    let trunk_w = Isometry3::from_parts(
        Translation3::new(truth.trunk_pos[0], truth.trunk_pos[1], truth.trunk_pos[2]),
        unit(&truth.trunk_quat),
    );
    let Some(((trunk, trunk_b), legs)) = poses.split_first() else {
        return json!({ "transforms": out });
    };
    // FK puts B at the trunk link's frame (identity), so W → trunk is the truth.
    out.push(transform(&t, WORLD, trunk, &trunk_w));
    // Links come trunk first, then each leg from the hip down: a link's parent
    // is the previous link of the same side, or the trunk for the first one.
    let mut parent: (&str, Isometry3<f64>) = (trunk, *trunk_b);
    for (name, pose) in legs {
        let same_leg = side_of(parent.0).is_some() && side_of(parent.0) == side_of(name);
        if !same_leg {
            parent = (trunk, *trunk_b);
        }
        let rel = parent.1.inverse() * pose;
        out.push(transform(&t, parent.0, name, &rel));
        parent = (name, *pose);
    }
    json!({ "transforms": out })
}

fn side_of(name: &str) -> Option<&str> {
    name.split_once('_')
        .map(|(s, _)| s)
        .filter(|s| *s == "left" || *s == "right")
}

fn entity(t: &Value, id: &str, shapes: Value) -> Value {
    let mut e = json!({
        "timestamp": t, "frame_id": WORLD, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    });
    if let (Value::Object(e), Value::Object(s)) = (&mut e, shapes) {
        e.extend(s);
    }
    e
}

fn shape(p: Vector3<f64>, yaw: f64, size: [f64; 3], rgba: [f64; 4]) -> Value {
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    json!({
        "pose": {"position": xyz(&p), "orientation": quat(&q)},
        "size": {"x": size[0], "y": size[1], "z": size[2]},
        "color": {"r": rgba[0], "g": rgba[1], "b": rgba[2], "a": rgba[3]}
    })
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
/// given in S, placed in W through the truth's support foot).
pub fn scene_update(
    truth: &GroundTruth,
    plan: Option<&StepPlan>,
    foot: &FootGeometry,
    g: f64,
) -> Value {
    let t = stamp(truth.header.t);
    let dot = 0.03;
    let com = Vector3::new(truth.com[0], truth.com[1], truth.com[2]);
    let ground = truth.foot_pos[0][2].min(truth.foot_pos[1][2]);
    let mut entities = vec![entity(
        &t,
        "com",
        json!({"spheres": [shape(com, 0.0, [dot; 3], [0.9, 0.1, 0.1, 1.0])]}),
    )];
    if let Some(cp) = capture_point(truth, ground, g) {
        entities.push(entity(
            &t,
            "capture_point",
            json!({"spheres": [shape(cp, 0.0, [dot; 3], [0.1, 0.3, 0.9, 1.0])]}),
        ));
    }
    let feet: Vec<Value> = (0..2)
        .map(|i| {
            let p = truth.foot_pos[i];
            let a = if truth.contact[i] { 0.9 } else { 0.35 };
            shape(
                Vector3::new(p[0], p[1], p[2] + 0.001),
                yaw(&truth.foot_quat[i]),
                [foot.length, foot.width, 0.002],
                [0.5, 0.5, 0.5, a],
            )
        })
        .collect();
    entities.push(entity(&t, "feet", json!({ "cubes": feet })));
    if let Some(plan) = plan {
        let s = SupportFrame::new(truth, plan.lambda);
        let zmp = s.point(plan.z);
        entities.push(entity(
            &t,
            "zmp",
            json!({"spheres": [shape(zmp, 0.0, [dot; 3], [0.1, 0.8, 0.2, 1.0])]}),
        ));
        // F is relative to the CoM at the exchange, s (eqs. (21), (24)).
        let step = s.point([plan.s[0] + plan.f[0], plan.s[2] + plan.f[1]]);
        entities.push(entity(
            &t,
            "footstep_next",
            json!({"cubes": [shape(step, s.yaw + plan.f_theta, [foot.length, foot.width, 0.004], [1.0, 0.55, 0.0, 0.6])]}),
        ));
    }
    json!({ "deletions": [], "entities": entities })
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
        let v = frame_transforms(&robot, &s, &standing_truth());
        let tf = v["transforms"].as_array().unwrap();
        assert_eq!(tf.len(), 13);
        assert_eq!(tf[0]["parent_frame_id"], WORLD);
        assert_eq!(tf[0]["child_frame_id"], "trunk");
        assert_eq!(tf[0]["translation"]["z"], 0.6);
        assert_eq!(tf[0]["timestamp"]["sec"], 1);
        assert_eq!(tf[0]["timestamp"]["nsec"], 250_000_000);
        assert_eq!(tf[1]["parent_frame_id"], "trunk");
        assert_eq!(tf[1]["child_frame_id"], "left_hip_yaw_link");
        assert_eq!(tf[2]["parent_frame_id"], "left_hip_yaw_link");
        assert_eq!(tf[7]["parent_frame_id"], "trunk");
        assert_eq!(tf[12]["child_frame_id"], "right_foot");
        // Composing the chain gives back the FK pose of the foot in B.
        let fk = robot.fk(&s.q);
        let poses: Vec<_> = robot.link_poses(&fk).collect();
        let mut acc = Isometry3::identity();
        for t in &tf[1..7] {
            let tr = &t["translation"];
            let r = &t["rotation"];
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                r["w"].as_f64().unwrap(),
                r["x"].as_f64().unwrap(),
                r["y"].as_f64().unwrap(),
                r["z"].as_f64().unwrap(),
            ));
            let p = Translation3::new(
                tr["x"].as_f64().unwrap(),
                tr["y"].as_f64().unwrap(),
                tr["z"].as_f64().unwrap(),
            );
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
        let e = v["entities"].as_array().unwrap();
        let by_id = |id: &str| e.iter().find(|x| x["id"] == id).unwrap().clone();
        let zmp = &by_id("zmp")["spheres"][0]["pose"]["position"];
        assert!((zmp["x"].as_f64().unwrap() - 0.12).abs() < 1e-12);
        assert!((zmp["y"].as_f64().unwrap() - 0.04).abs() < 1e-12);
        let step = &by_id("footstep_next")["cubes"][0]["pose"]["position"];
        assert!((step["x"].as_f64().unwrap() - 0.25).abs() < 1e-12);
        assert!((step["y"].as_f64().unwrap() - (0.05 - 0.14)).abs() < 1e-12);
        // Capture point: c + ċ/ω with ω = √(9.81/0.55).
        let w = (9.81f64 / 0.55).sqrt();
        let cp = &by_id("capture_point")["spheres"][0]["pose"]["position"];
        assert!((cp["x"].as_f64().unwrap() - (0.1 + 0.2 / w)).abs() < 1e-12);
        assert!((cp["y"].as_f64().unwrap() - (-0.1 / w)).abs() < 1e-12);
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

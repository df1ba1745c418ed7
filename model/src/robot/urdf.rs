//! Reading and checking a URDF into a [`Robot`].
//!
//! The analytic kinematics needs a particular structure, so a file is
//! accepted only if it has it: the trunk as root, per leg the six revolute
//! joints `<side>_hip_yaw … <side>_ankle_roll` with axes z, x, y, y, y, x, no
//! rotated joint origins, the three hip axes through one point, the knee
//! straight below the hip and the ankle straight below the knee, the two ankle
//! axes through one point, and a box collision shape on each foot.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::description::{FootGeometry, JointInfo, JointLimit, Leg, LinkInfo, Robot, STANDING_LEG};
use super::{Side, DEFAULT_URDF, LEG_LINKS, TRUNK_LINK};
use capstep_interfaces::messages::LegJoints;

/// Why a robot description was rejected.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("cannot read robot description {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("robot description {origin}: not valid URDF: {message}")]
    Parse { origin: String, message: String },
    #[error("robot description {origin}: {what}")]
    Invalid { origin: String, what: String },
}

/// Axes the analytic IK assumes, in joint order.
const AXES: [[f64; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
];
/// Tolerance on the structural checks (axes, zero offsets, equal feet), m or rad.
const EPS: f64 = 1e-9;

impl Robot {
    /// The robot shipped with capstep, [`super::DEFAULT_URDF`].
    ///
    /// The embedded file is checked by this crate's tests, so this cannot fail
    /// at run time for a released build.
    pub fn builtin() -> Robot {
        match Robot::from_urdf_str(DEFAULT_URDF, "model/robot.urdf (embedded)") {
            Ok(r) => r,
            Err(e) => unreachable!("the embedded robot.urdf is checked by the tests: {e}"),
        }
    }

    /// Reads and checks the URDF file at `path`.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Robot, RobotError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            path: path.to_owned(),
            source,
        })?;
        Robot::from_urdf_str(&text, &path.display().to_string())
    }

    /// Parses and checks URDF text; `origin` names it in error messages.
    pub fn from_urdf_str(text: &str, origin: &str) -> Result<Robot, RobotError> {
        let urdf = urdf_rs::read_from_string(text).map_err(|e| RobotError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        let bad = |what: String| RobotError::Invalid {
            origin: origin.to_owned(),
            what,
        };
        build(&urdf).map_err(bad)
    }
}

fn build(urdf: &urdf_rs::Robot) -> Result<Robot, String> {
    let mut known = vec![TRUNK_LINK.to_owned()];
    for side in Side::BOTH {
        known.extend(LEG_LINKS.iter().map(|l| format!("{}{l}", side.prefix())));
    }
    if let Some(l) = urdf.links.iter().find(|l| !known.contains(&l.name)) {
        return Err(format!(
            "unexpected link `{}`: the model knows only `trunk` and the six links of each leg ({})",
            l.name,
            LEG_LINKS.join(", ")
        ));
    }
    if let Some(j) = urdf.joints.iter().find(|j| j.child.link == TRUNK_LINK) {
        return Err(format!(
            "joint `{}` has the trunk as child: the trunk must be the root",
            j.name
        ));
    }
    let trunk = link_info(urdf, TRUNK_LINK)?;
    let left = leg(urdf, Side::Left)?;
    let right = leg(urdf, Side::Right)?;
    if urdf.joints.len() != 12 {
        return Err(format!(
            "expected the 12 leg joints, found {} joints",
            urdf.joints.len()
        ));
    }
    if left.hip.y <= 0.0 || right.hip.y >= 0.0 {
        return Err("the left hip must be at y > 0 and the right hip at y < 0 of the trunk".into());
    }
    if (left.hip + right.hip).norm() > EPS {
        return Err(format!(
            "the trunk origin must be the midpoint between the hip joints (left hip {:?}, right hip {:?})",
            left.hip.as_slice(),
            right.hip.as_slice()
        ));
    }
    if (left.thigh - right.thigh).abs() > EPS || (left.shank - right.shank).abs() > EPS {
        return Err("both legs must have the same thigh and shank lengths".into());
    }
    let foot = foot_geometry(urdf, Side::Left)?;
    let foot_r = foot_geometry(urdf, Side::Right)?;
    let same = (foot.length - foot_r.length).abs() < EPS
        && (foot.width - foot_r.width).abs() < EPS
        && (foot.thickness - foot_r.thickness).abs() < EPS
        && (foot.sole_offset - foot_r.sole_offset).norm() < EPS;
    if !same {
        return Err("both feet must have the same box and sole offset".into());
    }
    let robot = Robot {
        name: urdf.name.clone(),
        trunk,
        legs: [left, right],
        foot,
    };
    for side in Side::BOTH {
        if !robot.leg(side).within_limits(&STANDING_LEG, 0.0) {
            return Err(format!(
                "the standing pose {STANDING_LEG:?} is outside the {side:?} joint limits"
            ));
        }
    }
    Ok(robot)
}

fn find_link<'a>(urdf: &'a urdf_rs::Robot, name: &str) -> Result<&'a urdf_rs::Link, String> {
    let mut it = urdf.links.iter().filter(|l| l.name == name);
    match (it.next(), it.next()) {
        (Some(l), None) => Ok(l),
        (None, _) => Err(format!("missing link `{name}`")),
        (Some(_), Some(_)) => Err(format!("link `{name}` is defined twice")),
    }
}

fn finite3(v: &urdf_rs::Vec3) -> bool {
    v.0.iter().all(|x| x.is_finite())
}

fn pose(p: &urdf_rs::Pose, what: &str) -> Result<Isometry3<f64>, String> {
    if !finite3(&p.xyz) || !finite3(&p.rpy) {
        return Err(format!("{what}: origin is not finite"));
    }
    let [r, pi, y] = p.rpy.0;
    Ok(Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(r, pi, y),
    ))
}

fn link_info(urdf: &urdf_rs::Robot, name: &str) -> Result<LinkInfo, String> {
    let l = find_link(urdf, name)?;
    let i = &l.inertial;
    let what = format!("link `{name}` <inertial>");
    let m = i.mass.value;
    if !(m.is_finite() && m > 0.0) {
        return Err(format!("{what}: mass must be positive, found {m}"));
    }
    let o = pose(&i.origin, &what)?;
    let t = &i.inertia;
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    if !tensor.iter().all(|v| v.is_finite()) || tensor.cholesky().is_none() {
        return Err(format!("{what}: inertia must be positive definite"));
    }
    let rot = o.rotation.to_rotation_matrix();
    Ok(LinkInfo {
        name: name.to_owned(),
        mass: m,
        com: o.translation.vector,
        inertia: rot.matrix() * tensor * rot.matrix().transpose(),
    })
}

fn leg(urdf: &urdf_rs::Robot, side: Side) -> Result<Leg, String> {
    let p = side.prefix();
    let mut joints = Vec::with_capacity(6);
    let mut links = Vec::with_capacity(6);
    let mut parent = TRUNK_LINK.to_owned();
    for (i, jn) in LegJoints::NAMES.iter().enumerate() {
        let name = format!("{p}{jn}");
        let child = format!("{p}{}", LEG_LINKS[i]);
        let mut it = urdf.joints.iter().filter(|j| j.name == name);
        let j = match (it.next(), it.next()) {
            (Some(j), None) => j,
            (None, _) => return Err(format!("missing joint `{name}`")),
            (Some(_), Some(_)) => return Err(format!("joint `{name}` is defined twice")),
        };
        if j.joint_type != urdf_rs::JointType::Revolute {
            return Err(format!(
                "joint `{name}` must be revolute, found {:?}",
                j.joint_type
            ));
        }
        if j.parent.link != parent || j.child.link != child {
            return Err(format!(
                "joint `{name}` must connect `{parent}` to `{child}`, found `{}` to `{}`",
                j.parent.link, j.child.link
            ));
        }
        let origin = pose(&j.origin, &format!("joint `{name}`"))?;
        if origin.rotation.angle() > EPS {
            return Err(format!("joint `{name}`: origin rpy must be 0 0 0"));
        }
        let axis = Vector3::from(j.axis.xyz.0);
        if (axis - Vector3::from(AXES[i])).norm() > EPS {
            return Err(format!(
                "joint `{name}`: axis must be {:?}, found {:?}",
                AXES[i], j.axis.xyz.0
            ));
        }
        let lim = &j.limit;
        let limit = JointLimit {
            lower: lim.lower,
            upper: lim.upper,
            effort: lim.effort,
            velocity: lim.velocity,
        };
        check_limit(&name, i, &limit)?;
        joints.push(JointInfo {
            name,
            origin,
            axis: Unit::new_normalize(axis),
            limit,
        });
        links.push(link_info(urdf, &child)?);
        parent = child;
    }
    let t = |i: usize| joints[i].origin.translation.vector;
    for i in [1, 2, 5] {
        if t(i).norm() > EPS {
            return Err(format!(
                "joint `{}` must have a zero origin offset (intersecting hip / ankle axes)",
                joints[i].name
            ));
        }
    }
    for i in [3, 4] {
        let v = t(i);
        if v.x.abs() > EPS || v.y.abs() > EPS || v.z >= 0.0 {
            return Err(format!(
                "joint `{}` must be straight below its parent joint (origin 0 0 -l, l > 0)",
                joints[i].name
            ));
        }
    }
    let hip = t(0);
    let (thigh, shank) = (-t(3).z, -t(4).z);
    let sole = foot_geometry(urdf, side)?.sole_offset;
    let joints: [JointInfo; 6] = joints.try_into().map_err(|_| "six joints".to_string())?;
    let links: [LinkInfo; 6] = links.try_into().map_err(|_| "six links".to_string())?;
    Ok(Leg {
        side,
        joints,
        links,
        hip,
        thigh,
        shank,
        sole,
    })
}

/// Checks the limits the analytic IK relies on: knee in [0, π) (one knee
/// branch), rolls within ±π/2 (unique Euler extraction), others within ±π.
fn check_limit(name: &str, i: usize, l: &JointLimit) -> Result<(), String> {
    let ok = l.lower.is_finite()
        && l.upper.is_finite()
        && l.lower < l.upper
        && l.effort.is_finite()
        && l.effort > 0.0
        && l.velocity.is_finite()
        && l.velocity > 0.0;
    if !ok {
        return Err(format!(
            "joint `{name}` <limit>: need finite lower < upper and positive effort and velocity, found {l:?}"
        ));
    }
    let (lo, hi) = match i {
        3 => (0.0, std::f64::consts::PI),
        1 | 5 => (-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2),
        _ => (-std::f64::consts::PI, std::f64::consts::PI),
    };
    if l.lower < lo || l.upper > hi || ((i == 1 || i == 5) && l.upper >= hi) {
        return Err(format!(
            "joint `{name}` <limit>: the analytic IK needs limits within [{lo:.4}, {hi:.4}], found [{}, {}]",
            l.lower, l.upper
        ));
    }
    Ok(())
}

fn foot_geometry(urdf: &urdf_rs::Robot, side: Side) -> Result<FootGeometry, String> {
    let name = format!("{}foot", side.prefix());
    let l = find_link(urdf, &name)?;
    let c = match l.collision.as_slice() {
        [c] => c,
        _ => return Err(format!("link `{name}` needs exactly one <collision> box")),
    };
    let size = match &c.geometry {
        urdf_rs::Geometry::Box { size } => size.0,
        g => {
            return Err(format!(
                "link `{name}`: the collision must be a box, found {g:?}"
            ))
        }
    };
    if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(format!(
            "link `{name}`: box size must be positive, found {size:?}"
        ));
    }
    let o = pose(&c.origin, &format!("link `{name}` <collision>"))?;
    if o.rotation.angle() > EPS {
        return Err(format!(
            "link `{name}` <collision>: origin rpy must be 0 0 0"
        ));
    }
    let centre = o.translation.vector;
    Ok(FootGeometry {
        length: size[0],
        width: size[1],
        thickness: size[2],
        sole_offset: centre - Vector3::new(0.0, 0.0, size[2] / 2.0),
    })
}

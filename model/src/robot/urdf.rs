//! Reading and checking a URDF into a [`Robot`].
//!
//! The legs are found by their axis sequence, whatever the names
//! ([`tree::Tree::find_legs`]), or named by a robot config. The kinematics
//! needs a particular structure, so a file is accepted only if it has it:
//! one root link (the trunk, its origin midway between the hip yaw joints),
//! per leg six revolute (or continuous) joints with axes z, x, y, y, y, x and
//! no rotated origins, the knee straight below the hip pitch joint and the
//! ankle straight below the knee, the two ankle axes through one point, and a
//! box on each foot. The hip axes may be offset from each other (the IK then
//! refines its closed form against FK). Links fixed to another are merged into
//! it; a massless one fixed to the foot is its sole frame, and must lie on the
//! sole. Any other moving joint is refused.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::config::RobotConfig;
use super::description::{FootGeometry, JointInfo, JointLimit, Leg, LinkInfo, Robot, STANDING_LEG};
use super::{Side, DEFAULT_URDF};

mod tree;

use tree::Tree;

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
    #[error("{0}")]
    Config(#[from] capstep_interfaces::config::ConfigError),
}

/// Tolerance on the structural checks (axes, zero offsets, equal feet), m or rad.
const EPS: f64 = 1e-9;
/// Largest distance of a sole frame link from the foot box's bottom face
/// centre, m.
const SOLE_TOL: f64 = 1e-3;

/// The text of the URDF file at `path` (for a caller that also needs the
/// text itself, e.g. the simulator's rapier loader).
pub fn read_urdf(path: &Path) -> Result<String, RobotError> {
    std::fs::read_to_string(path).map_err(|source| RobotError::Io {
        path: path.to_owned(),
        source,
    })
}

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

    /// The robot of a node's `--robot PATH`, or the builtin one without it.
    pub fn from_arg(path: Option<&Path>) -> Result<Robot, RobotError> {
        Robot::from_args(path, None)
    }

    /// The robot of a node's `--robot PATH [--robot-config CONFIG]`, or the
    /// builtin one without a path.
    pub fn from_args(path: Option<&Path>, config: Option<&Path>) -> Result<Robot, RobotError> {
        let Some(path) = path else {
            return Ok(Robot::builtin());
        };
        Robot::from_urdf_file_with(path, &RobotConfig::from_arg(config)?)
    }

    /// Reads and checks the URDF file at `path`.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Robot, RobotError> {
        Robot::from_urdf_file_with(path, &RobotConfig::default())
    }

    /// Reads and checks the URDF file at `path`, completed by a robot config.
    pub fn from_urdf_file_with(
        path: impl AsRef<Path>,
        config: &RobotConfig,
    ) -> Result<Robot, RobotError> {
        let path = path.as_ref();
        let text = read_urdf(path)?;
        Robot::from_urdf_str_with(&text, &path.display().to_string(), config)
    }

    /// Parses and checks URDF text; `origin` names it in error messages.
    pub fn from_urdf_str(text: &str, origin: &str) -> Result<Robot, RobotError> {
        Robot::from_urdf_str_with(text, origin, &RobotConfig::default())
    }

    /// Parses and checks URDF text completed by a robot config.
    pub fn from_urdf_str_with(
        text: &str,
        origin: &str,
        config: &RobotConfig,
    ) -> Result<Robot, RobotError> {
        let urdf = urdf_rs::read_from_string(text).map_err(|e| RobotError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        let bad = |what: String| RobotError::Invalid {
            origin: origin.to_owned(),
            what,
        };
        build(&urdf, config).map_err(bad)
    }
}

fn build(urdf: &urdf_rs::Robot, config: &RobotConfig) -> Result<Robot, String> {
    let tree = Tree::new(urdf)?;
    let chains = match &config.legs {
        Some(named) => vec![tree.named_leg(&named[0])?, tree.named_leg(&named[1])?],
        None => tree.find_legs()?,
    };
    if let Some(j) = urdf
        .joints
        .iter()
        .find(|j| tree::movable(j) && !chains.iter().flatten().any(|n| *n == j.name))
    {
        return Err(format!(
            "joint `{}` moves but is not one of a leg's six: capstep drives the legs only \
             (make it fixed)",
            j.name
        ));
    }
    let trunk = link_info(&tree, tree.root)?;
    let mut legs = Vec::with_capacity(2);
    for chain in &chains {
        legs.push(leg(&tree, chain, config)?);
    }
    let (mut a, mut b) = (legs.remove(0), legs.remove(0));
    if a.hip.y < b.hip.y {
        std::mem::swap(&mut a, &mut b);
    }
    a.side = Side::Left;
    b.side = Side::Right;
    let (left, right) = (a, b);
    if left.hip.y <= 0.0 || right.hip.y >= 0.0 {
        return Err(
            "one hip must be at y > 0 (left) and the other at y < 0 (right) of the trunk".into(),
        );
    }
    let yaw = |l: &Leg| l.joints[0].origin.translation.vector;
    if (yaw(&left) + yaw(&right)).norm() > EPS {
        return Err(format!(
            "the trunk origin must be the midpoint between the hip yaw joints `{}` {:?} and `{}` {:?}",
            left.joints[0].name,
            yaw(&left).as_slice(),
            right.joints[0].name,
            yaw(&right).as_slice()
        ));
    }
    if (left.thigh - right.thigh).abs() > EPS || (left.shank - right.shank).abs() > EPS {
        return Err("both legs must have the same thigh and shank lengths".into());
    }
    let foot = foot_geometry(&tree, &left, config)?;
    let foot_r = foot_geometry(&tree, &right, config)?;
    let same = (foot.length - foot_r.length).abs() < EPS
        && (foot.width - foot_r.width).abs() < EPS
        && (foot.thickness - foot_r.thickness).abs() < EPS
        && (foot.sole_offset - foot_r.sole_offset).norm() < EPS;
    if !same {
        return Err("both feet must have the same box and sole offset".into());
    }
    let (mut left, mut right) = (left, right);
    left.sole = foot.sole_offset;
    right.sole = foot_r.sole_offset;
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

fn finite3(v: &urdf_rs::Vec3) -> bool {
    v.0.iter().all(|x| x.is_finite())
}

pub(super) fn pose(p: &urdf_rs::Pose, what: &str) -> Result<Isometry3<f64>, String> {
    if !finite3(&p.xyz) || !finite3(&p.rpy) {
        return Err(format!("{what}: origin is not finite"));
    }
    let [r, pi, y] = p.rpy.0;
    Ok(Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(r, pi, y),
    ))
}

/// Mass, CoM and inertia about the CoM of one rigid body, in a link's frame.
type Body = (f64, Vector3<f64>, Matrix3<f64>);

/// A link's own mass properties: `None` for a massless one (a frame).
fn own_inertial(l: &urdf_rs::Link) -> Result<Option<Body>, String> {
    let i = &l.inertial;
    let what = format!("link `{}` <inertial>", l.name);
    let m = i.mass.value;
    if m == 0.0 {
        return Ok(None);
    }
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
    Ok(Some((
        m,
        o.translation.vector,
        rot.matrix() * tensor * rot.matrix().transpose(),
    )))
}

/// The mass properties of link `name` with everything fixed to it (merged
/// by the parallel-axis theorem), in its frame.
fn link_info(tree: &Tree, name: &str) -> Result<LinkInfo, String> {
    let l = tree.links[name];
    let mut bodies: Vec<Body> = own_inertial(l)?.into_iter().collect();
    for (d, p) in tree.fixed_descendants(name)? {
        if let Some((m, c, i)) = own_inertial(d)? {
            let r = p.rotation.to_rotation_matrix();
            bodies.push((
                m,
                p.transform_point(&c.into()).coords,
                r.matrix() * i * r.matrix().transpose(),
            ));
        }
    }
    let (mass, com, inertia) = match bodies.as_slice() {
        [] => {
            return Err(format!(
                "link `{name}` <inertial>: mass must be positive, found 0"
            ))
        }
        // One body: its numbers as written.
        [(m, c, i)] => (*m, *c, *i),
        many => {
            let mass: f64 = many.iter().map(|b| b.0).sum();
            let com = many.iter().map(|b| b.1 * b.0).sum::<Vector3<f64>>() / mass;
            let inertia = many
                .iter()
                .map(|(m, c, i)| {
                    let d = c - com;
                    i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m
                })
                .sum();
            (mass, com, inertia)
        }
    };
    Ok(LinkInfo {
        name: name.to_owned(),
        mass,
        com,
        inertia,
    })
}

/// The leg of the six joints `names`, hip yaw to ankle roll; its side is
/// set by the caller from the hip's y.
fn leg(tree: &Tree, names: &[&str; 6], config: &RobotConfig) -> Result<Leg, String> {
    let mut joints = Vec::with_capacity(6);
    let mut links = Vec::with_capacity(6);
    for (i, name) in names.iter().enumerate() {
        let j = tree.joints[name];
        let origin = pose(&j.origin, &format!("joint `{name}`"))?;
        if origin.rotation.angle() > EPS {
            return Err(format!("joint `{name}`: origin rpy must be 0 0 0"));
        }
        let axis = Vector3::from(j.axis.xyz.0);
        let limit = match (config.limits.get(*name), j.joint_type.clone()) {
            (Some(l), _) => *l,
            (None, urdf_rs::JointType::Continuous) => {
                return Err(format!(
                    "joint `{name}` is continuous: give its limits in the robot config \
                     ([limits.{name}] lower, upper, effort, velocity)"
                ))
            }
            (None, _) => JointLimit {
                lower: j.limit.lower,
                upper: j.limit.upper,
                effort: j.limit.effort,
                velocity: j.limit.velocity,
            },
        };
        check_limit(name, i, &limit)?;
        joints.push(JointInfo {
            name: (*name).to_owned(),
            origin,
            axis: Unit::new_normalize(axis),
            limit,
        });
        links.push(link_info(tree, &j.child.link)?);
    }
    let t = |i: usize| joints[i].origin.translation.vector;
    if t(5).norm() > EPS {
        return Err(format!(
            "joint `{}` must have a zero origin offset (intersecting ankle axes)",
            joints[5].name
        ));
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
    // The hip pitch joint: the hip centre when the three hip axes meet.
    let hip = t(0) + t(1) + t(2);
    let spherical_hip = t(1).norm() <= EPS && t(2).norm() <= EPS;
    let (thigh, shank) = (-t(3).z, -t(4).z);
    let joints: [JointInfo; 6] = joints.try_into().map_err(|_| "six joints".to_string())?;
    let links: [LinkInfo; 6] = links.try_into().map_err(|_| "six links".to_string())?;
    Ok(Leg {
        side: Side::Left,
        joints,
        links,
        hip,
        spherical_hip,
        thigh,
        shank,
        sole: Vector3::zeros(),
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

/// The sole of a leg's foot link: its collision box (or the robot config's
/// `[foot]`), the sole centre at the box's bottom face, and a sole frame
/// link fixed to the foot, if there is one, on that face.
fn foot_geometry(tree: &Tree, leg: &Leg, config: &RobotConfig) -> Result<FootGeometry, String> {
    let name = leg.links[5].name.as_str();
    let (size, centre) = match &config.foot {
        Some(f) => (f.size, Vector3::from(f.centre)),
        None => {
            let l = tree.links[name];
            let c = match l.collision.as_slice() {
                [c] => c,
                _ => {
                    return Err(format!(
                        "link `{name}` (the foot) needs exactly one <collision> box, \
                         or a [foot] size in the robot config"
                    ))
                }
            };
            let size = match &c.geometry {
                urdf_rs::Geometry::Box { size } => size.0,
                g => {
                    return Err(format!(
                        "link `{name}` (the foot): the collision must be a box, found {g:?} \
                         (or give a [foot] size in the robot config)"
                    ))
                }
            };
            let o = pose(&c.origin, &format!("link `{name}` <collision>"))?;
            if o.rotation.angle() > EPS {
                return Err(format!(
                    "link `{name}` <collision>: origin rpy must be 0 0 0"
                ));
            }
            (size, o.translation.vector)
        }
    };
    if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(format!(
            "link `{name}`: box size must be positive, found {size:?}"
        ));
    }
    let sole_offset = centre - Vector3::new(0.0, 0.0, size[2] / 2.0);
    // A massless frame fixed to the foot and named as a sole, or the only
    // massless frame fixed to it: it must lie on the sole.
    let frames: Vec<_> = tree
        .fixed_descendants(name)?
        .into_iter()
        .filter(|(l, _)| l.inertial.mass.value == 0.0 && l.collision.is_empty())
        .collect();
    let sole_frame = match frames.as_slice() {
        [one] => Some(one),
        many => many.iter().find(|(l, _)| l.name.contains("sole")),
    };
    if let Some((l, p)) = sole_frame {
        let d = p.translation.vector - sole_offset;
        if d.norm() > SOLE_TOL || p.rotation.angle() > EPS {
            return Err(format!(
                "link `{}` (the sole frame of `{name}`) must be at the centre of the foot box's \
                 bottom face {:?} with rpy 0 0 0, found {:?}",
                l.name,
                sole_offset.as_slice(),
                p.translation.vector.as_slice()
            ));
        }
    }
    Ok(FootGeometry {
        length: size[0],
        width: size[1],
        thickness: size[2],
        sole_offset,
    })
}

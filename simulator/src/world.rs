//! Builds the rapier world: the robot loaded from its URDF as one
//! reduced-coordinate multibody, position motors on its twelve leg joints,
//! and a ground plane, with the robot standing on it.
//!
//! Solver settings (speed vs accuracy): `num_solver_iterations` substeps per
//! physics step (config, default 4: about 3× slower than 1, but with 1 the
//! held robot's trunk drifts 21 mm in 30 s instead of 2.1 mm), PGS
//! iterations per substep (config, default 4: a loaded sole creeps with
//! fewer), Coulomb
//! friction (one friction constraint per contact point, more accurate than
//! rapier's default "simplified" model), contact skin 0 (no gap between sole
//! and ground), contact recycling off so that every step recomputes the sole
//! contacts, and the ground's stiffness as the natural frequency of rapier's
//! contact constraint with a fixed body (config `contact_hz`).

use std::path::Path;

use capstep_interfaces::{LegJoints, Legs};
use rapier3d::math::{Pose, Real, Vector};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::{SimConfig, SimError};

/// One actuated joint: its multibody link and its torque limit.
#[derive(Debug, Clone, Copy)]
pub struct JointRef {
    pub handle: MultibodyJointHandle,
    /// Link id inside the robot's multibody.
    pub link: usize,
    /// Torque limit, N·m.
    pub effort: f64,
}

/// One foot: its body and its sole.
#[derive(Debug, Clone, Copy)]
pub struct FootRef {
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    /// Pose of the sole centre in the foot body frame (z along the sole normal).
    pub sole: Pose,
    /// Half extents of the sole box, m.
    pub half_extents: Vector,
}

/// The rapier world and the handles the simulator needs.
pub struct World {
    pub physics: PhysicsWorld,
    pub trunk: RigidBodyHandle,
    /// The trunk's reference point (midpoint between the hip joints) in the
    /// trunk body frame, m.
    pub trunk_reference: Vector,
    /// Joints in [`Legs::to_array`] order.
    pub joints: [JointRef; 12],
    /// Feet, left then right.
    pub feet: [FootRef; 2],
    pub ground: ColliderHandle,
    /// Every body of the robot.
    pub bodies: Vec<RigidBodyHandle>,
    /// Total mass m, kg.
    pub mass: f64,
}

impl World {
    /// Loads `cfg.urdf`, sets the standing pose and places the soles on the ground.
    pub fn build(cfg: &SimConfig, standing: &Legs) -> Result<Self, SimError> {
        let dt = cfg.dt() as Real;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -cfg.gravity as Real);
        let p = &mut physics.integration_parameters;
        p.dt = dt;
        p.num_solver_iterations = cfg.solver_iterations;
        p.friction_model = FrictionModel::Coulomb;
        p.contact_recycling = false;
        p.static_contact_softness.natural_frequency = cfg.contact_hz as Real;
        p.num_internal_pgs_iterations = cfg.pgs_iterations;

        let options = UrdfLoaderOptions {
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(cfg.friction as Real)
                .contact_skin(0.0),
            ..Default::default()
        };
        // The file read once, for the robot model (which finds the leg
        // joints by their axes) and for rapier.
        let config = capstep_model::robot::RobotConfig::from_arg(cfg.robot_config.as_deref())
            .map_err(|e| SimError::Robot(e.to_string()))?;
        let path = &cfg.urdf;
        let text =
            capstep_model::robot::read_urdf(path).map_err(|e| SimError::Robot(e.to_string()))?;
        let model = capstep_model::robot::Robot::from_urdf_str_with(
            &text,
            &path.display().to_string(),
            &config,
        )
        .map_err(|e| SimError::Robot(e.to_string()))?;
        let (robot, urdf) = load(path, &text, options, &model, config.foot.as_ref())?;
        // The loader's joints keep the order of the URDF's (minus merged ones);
        // name each by the URDF joint it was built from.
        let joint_names: Vec<String> = robot
            .joints
            .iter()
            .map(|j| urdf.joints[j.source_urdf_joint_index()].name.clone())
            .collect();
        let handles = robot.insert_using_multibody_joints(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );

        let mut joints = Vec::with_capacity(12);
        let mut foot_bodies = Vec::with_capacity(2);
        let mut trunk = None;
        let mut hips = Vec::new();
        for side in capstep_model::robot::Side::BOTH {
            for (name, joint) in LegJoints::NAMES.iter().zip(&model.leg(side).joints) {
                let full = joint.name.clone();
                let missing = || SimError::Robot(format!("the URDF has no joint '{full}'"));
                let uj = urdf
                    .joints
                    .iter()
                    .find(|j| j.name == full)
                    .ok_or_else(missing)?;
                let i = joint_names
                    .iter()
                    .position(|n| *n == full)
                    .ok_or_else(missing)?;
                let h = &handles.joints[i];
                let mj = h.joint.ok_or_else(|| {
                    SimError::Robot(format!("joint '{full}' is not a multibody joint"))
                })?;
                let link = physics
                    .multibody_joints
                    .rigid_body_link(h.link2)
                    .ok_or_else(|| SimError::Robot(format!("joint '{full}' has no link")))?
                    .id;
                let effort = cfg.effort.unwrap_or(uj.limit.effort);
                if !(effort.is_finite() && effort > 0.0) && cfg.kp > 0.0 {
                    return Err(SimError::Robot(format!(
                        "joint '{full}' has no torque limit (URDF limit effort = {})",
                        uj.limit.effort
                    )));
                }
                joints.push(JointRef {
                    handle: mj,
                    link,
                    effort,
                });
                if *name == "hip_yaw" {
                    trunk = Some(h.link1);
                    hips.push(uj.origin.xyz);
                }
                if *name == "ankle_roll" {
                    foot_bodies.push(h.link2);
                }
            }
        }
        let trunk = trunk.ok_or_else(|| SimError::Robot("no trunk".into()))?;
        let trunk_reference = Vector::new(
            ((hips[0][0] + hips[1][0]) / 2.0) as Real,
            ((hips[0][1] + hips[1][1]) / 2.0) as Real,
            ((hips[0][2] + hips[1][2]) / 2.0) as Real,
        );
        let mut feet = Vec::with_capacity(2);
        for b in foot_bodies {
            feet.push(foot(&physics, b)?);
        }
        let joints: [JointRef; 12] = joints
            .try_into()
            .map_err(|_| SimError::Robot("joints".into()))?;
        let feet: [FootRef; 2] = feet
            .try_into()
            .map_err(|_| SimError::Robot("feet".into()))?;

        let ground = physics.colliders.insert(
            ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::Z))
                .friction(cfg.friction as Real)
                .contact_skin(0.0)
                .build(),
        );
        let bodies: Vec<RigidBodyHandle> = handles.links.iter().map(|l| l.body).collect();
        for &b in &bodies {
            physics.bodies[b].recompute_mass_properties_from_colliders(&physics.colliders);
        }
        let mass = bodies
            .iter()
            .map(|&b| physics.bodies[b].mass() as f64)
            .sum();

        let mut world = Self {
            physics,
            trunk,
            trunk_reference,
            joints,
            feet,
            ground,
            bodies,
            mass,
        };
        world.set_pose(standing, cfg.drop_height as Real)?;
        Ok(world)
    }

    /// Puts every joint at `q` (rad), the trunk upright, and the lowest sole
    /// corner at height `clearance` above the ground z = 0, at rest.
    fn set_pose(&mut self, q: &Legs, clearance: Real) -> Result<(), SimError> {
        let handle = self.joints[0].handle;
        let (mb, _) = self
            .physics
            .multibody_joints
            .get_mut(handle)
            .ok_or_else(|| SimError::Robot("robot multibody missing".into()))?;
        let mut disp: Vec<Real> = vec![0.0; mb.ndofs()];
        for (j, &qi) in self.joints.iter().zip(q.to_array().iter()) {
            let link = mb
                .link(j.link)
                .ok_or_else(|| SimError::Robot("link".into()))?;
            let cur = link.joint().coords()[3];
            disp[link.assembly_id()] = qi as Real - cur;
        }
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&self.physics.bodies, false);
        mb.update_rigid_bodies(&mut self.physics.bodies, true);

        // Lowest sole corner after the joints moved.
        let mut zmin = Real::INFINITY;
        for f in &self.feet {
            let pose = *self.physics.bodies[f.body].position() * f.sole;
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    let c = Vector::new(sx * f.half_extents.x, sy * f.half_extents.y, 0.0);
                    zmin = zmin.min(pose.transform_point(c).z);
                }
            }
        }
        let root = self.physics.bodies[self.trunk]
            .position()
            .prepend_translation(Vector::ZERO);
        let lifted = Pose::from_translation(Vector::new(0.0, 0.0, clearance - zmin)) * root;
        self.physics.bodies[self.trunk].set_position(lifted, true);
        let (mb, _) = self
            .physics
            .multibody_joints
            .get_mut(handle)
            .ok_or_else(|| SimError::Robot("robot multibody missing".into()))?;
        mb.forward_kinematics(&self.physics.bodies, true);
        mb.update_rigid_bodies(&mut self.physics.bodies, true);
        mb.generalized_velocity_mut().fill(0.0);
        for &b in &self.bodies {
            let rb = &mut self.physics.bodies[b];
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
        }
        Ok(())
    }
}

/// Loads the URDF `text` of the file at `path`, its collision meshes
/// replaced by boxes ([`crate::meshes`]; `foot` is the robot config's sole
/// box), each with a warning.
fn load(
    path: &Path,
    text: &str,
    options: UrdfLoaderOptions,
    model: &capstep_model::robot::Robot,
    foot: Option<&capstep_model::robot::FootBox>,
) -> Result<(UrdfRobot, rapier3d_urdf::urdf_rs::Robot), SimError> {
    let mut urdf = rapier3d_urdf::urdf_rs::read_from_string(text)
        .map_err(|e| SimError::Robot(format!("cannot load {}: {e:#}", path.display())))?;
    let feet = capstep_model::robot::Side::BOTH.map(|s| model.leg(s).links[5].name.as_str());
    for w in crate::meshes::replace_meshes(&mut urdf, &feet, foot) {
        tracing::warn!("{}: {w}", path.display());
    }
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    Ok((UrdfRobot::from_robot(&urdf, options, dir), urdf))
}

/// The sole of a foot body: its (single) box collider's bottom face.
fn foot(physics: &PhysicsWorld, body: RigidBodyHandle) -> Result<FootRef, SimError> {
    let rb = &physics.bodies[body];
    for &ch in rb.colliders() {
        let co = &physics.colliders[ch];
        if let Some(cuboid) = co.shape().as_cuboid() {
            let local = co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            let he = cuboid.half_extents;
            let sole = local * Pose::from_translation(Vector::new(0.0, 0.0, -he.z));
            return Ok(FootRef {
                body,
                collider: ch,
                sole,
                half_extents: he,
            });
        }
    }
    Err(SimError::Robot(
        "a foot link has no box collision shape (the sole)".into(),
    ))
}

//! The simulator core: pure with respect to I/O and clocks. One call of
//! [`Sim::step`] is one control cycle: the joint targets of cycle k are held
//! for one control period (a whole number of physics steps), then the sensors
//! and ground truth of cycle k + 1 are read.

use capstep_interfaces::{GroundTruth, Header, Legs, Sensors};
use rapier3d::math::{Real, Vector};
use rapier3d::prelude::{JointAxis, MotorModel};

use crate::measure::{self, v3};
use crate::noise::{quantize, Rng};
use crate::world::World;
use crate::{SimConfig, SimError};

/// The standing pose of the shared robot description
/// ([`capstep_model::robot::STANDING_LEG`] on both legs): trunk upright,
/// soles flat, ankles straight below the hips.
pub fn default_standing() -> Legs {
    let leg = capstep_model::robot::STANDING_LEG;
    Legs {
        left: leg,
        right: leg,
    }
}

/// What the controller (or the hold mode) commands for one control period.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CycleInput {
    /// Joint position targets q*, rad.
    pub q: Legs,
    /// Joint rate targets q̇* (feed-forward), rad/s.
    pub qd: Legs,
    /// Feed-forward torques τ_ff, N·m, added to each servo's PD torque.
    pub tau: Legs,
    /// Impulse J on the trunk, N·s in W, applied in the first physics step of the period.
    pub push: Option<[f64; 3]>,
}

/// The readings of one cycle. `header.stamp_ns` is left 0: the process
/// shell stamps it at publication.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Observation {
    pub sensors: Sensors,
    pub truth: GroundTruth,
}

/// How a push changed the robot's momentum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushMeasurement {
    /// Sim time of the push, s.
    pub at: f64,
    /// Commanded impulse J, N·s in W.
    pub impulse: [f64; 3],
    /// Change of the robot's total linear momentum Σ mᵢ vᵢ from right before
    /// to right after the (instantaneous) push, N·s in W: Σ mᵢ Jᵢ Δq̇ with Jᵢ
    /// the linear body Jacobian of link i at its CoM (the map rapier sets the
    /// link velocities with). No other force acts in between, so it equals J
    /// when the push is delivered in full. In the air, where no contact
    /// impulse muddies the balance, the test suite checks it against Newton:
    /// Δp over the push's physics step = J − m g dt ẑ.
    pub momentum_change: [f64; 3],
    /// The same over the physics step that starts with the push: Δp minus
    /// gravity's −m g dt ẑ and the ground's contact impulses of that step as
    /// rapier reports them, N·s in W. A cross-check only: rapier's reported
    /// contact impulses close the momentum balance of a step to about 1–2 %.
    pub momentum_change_step: [f64; 3],
}

/// The simulated robot.
pub struct Sim {
    cfg: SimConfig,
    world: World,
    steps_per_cycle: usize,
    /// Cycle number of the latest observation.
    k: u64,
    targets: CycleInput,
    rng: Rng,
    /// CoM height of the standing pose at start, m.
    nominal_com_height: f64,
    fallen: bool,
    /// Trunk CoM velocity at the previous cycle (for the accelerometer), W.
    prev_trunk_vel: [f64; 3],
    pushes: Vec<PushMeasurement>,
    standing: Legs,
    /// Each sole's normal-impulse moment and sum over this control period's
    /// physics steps ([`measure::sole_pressure`]): its centre of pressure.
    pressure: [([f64; 3], f64); 2],
}

impl Sim {
    /// Builds the world in the standing pose. `standing` comes from the config
    /// or, when absent there, must be given here.
    pub fn new(cfg: SimConfig, standing: Legs) -> Result<Self, SimError> {
        cfg.validate()?;
        let standing = cfg.standing.unwrap_or(standing);
        let steps_per_cycle = cfg.steps_per_cycle()?;
        let world = World::build(&cfg, &standing)?;
        let (com, _) = measure::com_and_momentum(&world);
        let mut sim = Self {
            rng: Rng::new(cfg.noise.seed),
            cfg,
            world,
            steps_per_cycle,
            k: 0,
            targets: CycleInput {
                q: standing,
                ..Default::default()
            },
            nominal_com_height: com[2],
            fallen: false,
            prev_trunk_vel: [0.0; 3],
            pushes: Vec::new(),
            standing,
            pressure: [([0.0; 3], 0.0); 2],
        };
        sim.apply_motors();
        Ok(sim)
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The standing pose the robot started in (and `--hold` keeps), rad.
    pub fn standing(&self) -> Legs {
        self.standing
    }

    /// Cycle number of the latest observation.
    pub fn k(&self) -> u64 {
        self.k
    }

    /// Sim time of cycle `k`, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.steps_per_cycle as f64 / self.cfg.physics_hz
    }

    /// Control period, s.
    pub fn period(&self) -> f64 {
        self.steps_per_cycle as f64 / self.cfg.physics_hz
    }

    /// Total mass m, kg.
    pub fn mass(&self) -> f64 {
        self.world.mass
    }

    /// CoM height of the initial standing pose, m.
    pub fn nominal_com_height(&self) -> f64 {
        self.nominal_com_height
    }

    /// Every push applied so far, with its measured momentum change.
    pub fn pushes(&self) -> &[PushMeasurement] {
        &self.pushes
    }

    /// The world, read-only (for tests and benchmarks).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Sensors and ground truth of the current cycle. Draws sensor noise, so
    /// call it exactly once per cycle for reproducible noisy streams.
    pub fn observe(&mut self) -> Observation {
        let header = Header {
            k: self.k,
            t: self.time(),
            stamp_ns: 0,
        };
        let w = &self.world;
        let (q, qd) = measure::joint_state(w);
        let trunk = &w.physics.bodies[w.trunk];
        let rot = *trunk.rotation();
        let inv = rot.inverse();
        let vel = v3(trunk.linvel());
        let gyro_b = v3(inv * trunk.angvel());
        // Specific force f = R⁻¹ (a − g) with a the trunk CoM acceleration,
        // averaged over the last control period (finite difference of v).
        let t = self.period();
        let a = Vector::new(
            ((vel[0] - self.prev_trunk_vel[0]) / t) as Real,
            ((vel[1] - self.prev_trunk_vel[1]) / t) as Real,
            ((vel[2] - self.prev_trunk_vel[2] + self.cfg.gravity * t) / t) as Real,
        );
        let accel_b = v3(inv * a);
        self.prev_trunk_vel = vel;
        let (imp, touch) = measure::foot_contacts(w);
        let dt = self.cfg.dt();
        let foot_force = [imp[0][2].max(0.0) / dt, imp[1][2].max(0.0) / dt];
        let (com, momentum) = measure::com_and_momentum(w);
        let (cop, normal_impulse) = measure::center_of_pressure(w);
        let (foot_pos, foot_quat) = measure::feet(w);
        let trunk_pos = v3(trunk.position().transform_point(w.trunk_reference));
        let trunk_quat = measure::quat(&rot);
        let up = rot * Vector::Z;
        let tilt = (up.z as f64).clamp(-1.0, 1.0).acos();
        if tilt > self.cfg.fall_tilt
            || com[2] < self.cfg.fall_height_fraction * self.nominal_com_height
        {
            self.fallen = true;
        }
        let torque = self.torques(&q, &qd);

        let n = self.cfg.noise;
        let mut foot_cop = self.sole_cops();
        let rng = &mut self.rng;
        let q_meas = q.map(|x| quantize(rng.perturb(x, n.q_std), n.q_quantum));
        let qd_meas = qd.map(|x| rng.perturb(x, n.qd_std));
        let gyro = gyro_b.map(|x| rng.perturb(x, n.gyro_std));
        let accel = accel_b.map(|x| rng.perturb(x, n.accel_std));
        for (xy, (_, j)) in foot_cop.chunks_mut(2).zip(self.pressure) {
            if j > 0.0 {
                for v in xy {
                    *v = rng.perturb(*v, n.cop_std);
                }
            }
        }

        let sensors = Sensors {
            header,
            q: Legs::from_array(q_meas),
            qd: Legs::from_array(qd_meas),
            imu_orientation: trunk_quat,
            gyro,
            accel,
            foot_force,
            foot_cop,
        };
        let truth = GroundTruth {
            header,
            com,
            com_vel: momentum.map(|p| p / w.mass),
            trunk_pos,
            trunk_quat,
            foot_pos,
            foot_quat,
            momentum,
            contact: touch,
            cop,
            ground_force: normal_impulse / dt,
            fallen: self.fallen,
            torque: Legs::from_array(torque),
        };
        Observation { sensors, truth }
    }

    /// Each sole's centre of pressure over the last control period in its
    /// own frame, x and y (m): left then right, zeros for a sole that
    /// carried nothing.
    fn sole_cops(&self) -> [f64; 4] {
        let mut out = [0.0; 4];
        for (i, f) in self.world.feet.iter().enumerate() {
            let (m, j) = self.pressure[i];
            if j <= 0.0 {
                continue;
            }
            let sole = *self.world.physics.bodies[f.body].position() * f.sole;
            let p = Vector::new((m[0] / j) as Real, (m[1] / j) as Real, (m[2] / j) as Real);
            let local = sole.inverse_transform_point(p);
            out[2 * i] = local.x as f64;
            out[2 * i + 1] = local.y as f64;
        }
        out
    }

    /// Commanded torque τ = clamp(kp (q* − q) + kd (q̇* − q̇) + τ_ff, ±effort)
    /// of the targets in force, N·m (rapier does not report the applied
    /// torque).
    fn torques(&self, q: &[f64; 12], qd: &[f64; 12]) -> [f64; 12] {
        let qt = self.targets.q.to_array();
        let qdt = self.targets.qd.to_array();
        let ff = self.targets.tau.to_array();
        let mut tau = [0.0; 12];
        for i in 0..12 {
            let e = self.world.joints[i].effort;
            let raw = self.cfg.kp * (qt[i] - q[i]) + self.cfg.kd * (qdt[i] - qd[i]) + ff[i];
            tau[i] = if e > 0.0 { raw.clamp(-e, e) } else { 0.0 };
        }
        tau
    }

    /// Applies `input` for one control period and returns the observation of
    /// the next cycle. Non-finite targets are rejected without stepping
    /// ([`SimError::BadTargets`]): the caller holds the previous targets, as
    /// servos would. A non-finite push is ignored.
    pub fn step(&mut self, input: &CycleInput) -> Result<Observation, SimError> {
        if !(input.q.is_finite() && input.qd.is_finite() && input.tau.is_finite()) {
            return Err(SimError::BadTargets(self.k));
        }
        self.targets = CycleInput {
            push: None,
            ..*input
        };
        self.apply_motors();
        let push = input.push.filter(|j| j.iter().all(|x| x.is_finite()));
        self.pressure = [([0.0; 3], 0.0); 2];
        for s in 0..self.steps_per_cycle {
            match push {
                Some(j) if s == 0 => self.push_step(j),
                _ => self.physics_step(),
            }
            let step = measure::sole_pressure(&self.world);
            for (acc, (m, j)) in self.pressure.iter_mut().zip(step) {
                acc.1 += j;
                for (sum, v) in acc.0.iter_mut().zip(m) {
                    *sum += v;
                }
            }
        }
        self.k += 1;
        Ok(self.observe())
    }

    /// One physics step, no push.
    pub fn physics_step(&mut self) {
        self.world.physics.step();
    }

    /// One physics step preceded by the push: the impulse J on the trunk's CoM
    /// is delivered as the generalized velocity change Δq̇ = M⁻¹ Jₜᵀ J, with
    /// Jₜ the trunk's linear body Jacobian and M the multibody's joint-space
    /// mass matrix at the current configuration. (`apply_impulse` on a
    /// multibody link is lost, and a force J/dt held for one step delivers
    /// only about (n−1)/n of J with n solver substeps: measured 0.79 J at n = 4.)
    fn push_step(&mut self, j: [f64; 3]) {
        let dt = self.cfg.dt();
        let at = self.time();
        let (_, p0) = measure::com_and_momentum(&self.world);
        let instantaneous = self.kick(j);
        self.physics_step();
        let (_, p1) = measure::com_and_momentum(&self.world);
        let contact = measure::robot_contact_impulse(&self.world);
        let gravity = [0.0, 0.0, -self.world.mass * self.cfg.gravity * dt];
        let mut step = [0.0; 3];
        for a in 0..3 {
            step[a] = p1[a] - p0[a] - gravity[a] - contact[a];
        }
        self.pushes.push(PushMeasurement {
            at,
            impulse: j,
            momentum_change: instantaneous,
            momentum_change_step: step,
        });
    }

    /// Adds Δq̇ = M⁻¹ Jₜᵀ J to the generalized velocities (J in N·s, W) and
    /// returns the change of the total linear momentum it caused,
    /// Δp = Σᵢ mᵢ Jᵢ Δq̇ (Jᵢ: linear body Jacobian of link i at its CoM, the
    /// map rapier uses to set the link velocities), N·s in W.
    fn kick(&mut self, j: [f64; 3]) -> [f64; 3] {
        let w = &mut self.world;
        let links: Vec<(usize, f64)> = w
            .bodies
            .iter()
            .filter_map(|&b| {
                let id = w.physics.multibody_joints.rigid_body_link(b)?.id;
                Some((id, w.physics.bodies[b].mass() as f64))
            })
            .collect();
        let Some(trunk_link) = w
            .physics
            .multibody_joints
            .rigid_body_link(w.trunk)
            .map(|l| l.id)
        else {
            return [0.0; 3];
        };
        let Some((mb, _)) = w.physics.multibody_joints.get_mut(w.joints[0].handle) else {
            return [0.0; 3];
        };
        // Refreshes the kinematics, the body Jacobians and M (with dt = 0: no
        // damping terms) at the current configuration.
        let _ = mb.dof_inverse_inertia(&w.physics.bodies);
        let p = rapier3d::na::Vector3::new(j[0] as Real, j[1] as Real, j[2] as Real);
        // Generalized impulse Jₜᵀ J.
        let mut dqd = mb.body_jacobian(trunk_link).fixed_rows::<3>(0).transpose() * p;
        // No kinematic DoFs, so M's factorization is in the plain DoF order.
        mb.inv_augmented_mass().solve_mut(&mut dqd);
        let mut dp = [0.0; 3];
        for &(id, m) in &links {
            let dv = mb.body_jacobian(id).fixed_rows::<3>(0) * &dqd;
            for a in 0..3 {
                dp[a] += m * dv[a] as f64;
            }
        }
        let mut v = mb.generalized_velocity_mut();
        v += &dqd;
        dp
    }

    /// Sets every joint motor to the targets in force. The feed-forward
    /// torque enters as the target shift τ_ff / kp, which adds exactly τ_ff
    /// to the motor's kp (q* − q) + kd (q̇* − q̇).
    fn apply_motors(&mut self) {
        let ff = self.targets.tau.to_array();
        let shift = |i: usize| {
            if self.cfg.kp > 0.0 {
                ff[i] / self.cfg.kp
            } else {
                0.0
            }
        };
        let q: [f64; 12] = std::array::from_fn(|i| self.targets.q.to_array()[i] + shift(i));
        let qd = self.targets.qd.to_array();
        let (kp, kd) = (self.cfg.kp as Real, self.cfg.kd as Real);
        let Some((mb, _)) = self
            .world
            .physics
            .multibody_joints
            .get_mut(self.world.joints[0].handle)
        else {
            return;
        };
        // With kp = kd = 0 rapier's motor degenerates into a rigid velocity
        // lock (its compliance 1/(dt² kp + dt kd) is taken as 0), so gains of
        // zero mean "motors off": no torque at all.
        let off = kp == 0.0 && kd == 0.0;
        for (i, j) in self.world.joints.iter().enumerate() {
            let max_force = if off { 0.0 } else { j.effort as Real };
            if let Some(link) = mb.link_mut(j.link) {
                let data = &mut link.joint.data;
                data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                data.set_motor(JointAxis::AngX, q[i] as Real, qd[i] as Real, kp, kd);
                data.set_motor_max_force(JointAxis::AngX, max_force);
            }
        }
    }
}

//! The motion generator core, paper §VIII: each cycle, shift the pivot by the
//! ZMP offsets, advance the LIP by Δt, blend in the measured CoM state with ξ
//! (eq. 25), move the swing foot along its spline, and turn the CoM and foot
//! poses into joint targets by IK.

use capstep_balance::controller::{Balance, BalanceInput};
use capstep_interfaces::messages::{
    Header, JointTargets, Legs, MotionState, State, StepPlan, LAMBDA_LEFT_SUPPORT,
};
use capstep_model::lip;
use capstep_model::robot::{Robot, Side};

use crate::legs::LegTargets;
use crate::params::MotionParams;
use crate::swing::{Axis, SwingFoot};

/// What the motion core reads in one cycle.
#[derive(Debug, Clone, Copy, Default)]
pub struct MotionInput {
    pub header: Header,
    /// The balance layer's step parameters for this cycle, if they arrived.
    pub plan: Option<StepPlan>,
    /// The estimator's CoM state, if it arrived (closed loop).
    pub measured: Option<State>,
    /// The velocity command V in force, for the in-process balance law.
    pub v: [f64; 3],
    /// Normal force under each sole (left, right), N: early contact, and
    /// the feed-forward's split of the weight while both soles carry.
    pub foot_force: [f64; 2],
}

/// What the motion core produces in one cycle.
#[derive(Debug, Clone, Copy)]
pub struct MotionOutput {
    pub targets: JointTargets,
    pub state: MotionState,
    /// True when a leg pose was out of reach and IK returned the nearest one.
    pub ik_clamped: bool,
    /// True when this cycle's step parameters came from the in-process
    /// balance law on the motion's own state (inner loop), not the balance
    /// process.
    pub inner_loop: bool,
}

/// The step parameters the motion uses, from either source.
#[derive(Debug, Clone, Copy)]
struct Plan {
    z: [f64; 2],
    t: f64,
    /// Half step time τ of the nominal gait, eq. (15), s.
    tau: f64,
    f: [f64; 2],
    f_theta: f64,
}

/// The pendulum state c = (c_x, ċ_x, c_y, ċ_y) after `t` about the pivot
/// shifted by z, eq. (1) on each axis.
fn propagate_pendulum(c_const: f64, c: [f64; 4], z: [f64; 2], t: f64) -> [f64; 4] {
    let mut out = c;
    for (axis, z) in [(0, z[0]), (2, z[1])] {
        let (x, xd) = lip::propagate(c_const, c[axis] - z, c[axis + 1], t);
        out[axis] = x + z;
        out[axis + 1] = xd;
    }
    out
}

/// The motion generator. Pure: no I/O, no clocks.
#[derive(Debug, Clone)]
pub struct MotionCore {
    params: MotionParams,
    dt: f64,
    legs: LegTargets,
    /// The balance law for the inner loop (paper Fig. 3).
    balance: Balance,
    lambda: i8,
    /// Motion pendulum state (cx, ċx, cy, ċy) in S.
    c: [f64; 4],
    /// ZMP offset (zx, zy) applied to the pivot.
    z: [f64; 2],
    swing: SwingFoot,
    /// Footstep the swing foot is heading to, in S: x, y (m), yaw (rad).
    goal: [f64; 3],
    t_since: f64,
    t_rem: f64,
    steps: u32,
    /// Support foot pose in W by odometry: x, y, yaw.
    support_pose: [f64; 3],
    q_last: Option<Legs>,
    generation: u64,
    /// The CoM reference point's height above the support sole less
    /// `com_height`, m: see [`MotionCore::exchange_support`]; 0 again by the
    /// swing's apex.
    height_offset: f64,
}

impl MotionCore {
    /// Starts standing on the left foot in the robot's standing pose, with the
    /// CoM reference point at rest where that pose puts it.
    pub fn new(params: MotionParams, balance: Balance, dt: f64, robot: Robot) -> Self {
        let legs = LegTargets::new(robot, params);
        let (c, swing_pose) = legs.standing_state(Side::Left);
        Self {
            params,
            dt,
            legs,
            balance,
            lambda: LAMBDA_LEFT_SUPPORT,
            c,
            z: [0.0; 2],
            swing: SwingFoot::at_rest(swing_pose),
            goal: [swing_pose[0], swing_pose[1], swing_pose[3]],
            t_since: 0.0,
            t_rem: params.fallback_step_time,
            height_offset: 0.0,
            steps: 0,
            support_pose: [0.0; 3],
            q_last: None,
            generation: 0,
        }
    }

    /// Takes over from a published [`MotionState`] (hot-swap, restart).
    pub fn from_state(
        params: MotionParams,
        balance: Balance,
        dt: f64,
        robot: Robot,
        s: &MotionState,
    ) -> Self {
        let mut core = Self::new(params, balance, dt, robot);
        core.adopt(s);
        core.generation = s.generation + 1;
        core
    }

    /// Overwrites the part of the state that [`MotionState`] carries with `s`
    /// (a hot-swap successor keeping in step with the running process while
    /// it shadows it), keeping what the message does not carry (e.g. the
    /// inner loop's balance memory) and this core's own generation.
    pub fn adopt(&mut self, s: &MotionState) {
        let [x, y, z, yaw] = s.swing;
        let [vx, vy, vz, vyaw] = s.swing_vel;
        let ax = |p, v| Axis { p, v };
        self.lambda = s.lambda;
        self.c = s.c;
        self.z = s.z;
        self.swing = SwingFoot {
            x: ax(x, vx),
            y: ax(y, vy),
            z: ax(z, vz),
            yaw: ax(yaw, vyaw),
        };
        self.goal = [x, y, yaw];
        self.t_since = s.phase;
        self.t_rem = s.t_remaining;
        self.steps = s.steps;
        self.support_pose = s.support_pose;
        self.q_last = Some(s.q);
        self.height_offset = s.height_offset;
    }

    /// The generation of the process running this core (0 for the first,
    /// one more for each takeover).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Sets the generation: a standby that takes over from a process of
    /// generation g is g + 1.
    pub fn set_generation(&mut self, generation: u64) {
        self.generation = generation;
    }

    pub fn params(&self) -> &MotionParams {
        &self.params
    }

    /// The support sign λ of the motion's own support leg.
    pub fn lambda(&self) -> i8 {
        self.lambda
    }

    /// One control cycle. Every NaN or ±∞ of `input` is removed first
    /// ([`crate::guard::screen`]).
    pub fn step(&mut self, input: &MotionInput) -> MotionOutput {
        let input = &crate::guard::screen(input).0;
        let dt = self.dt;
        let c_const = self.balance.params().c;
        let closed_loop = !self.params.open_loop;
        // The measured CoM state, when the estimator agrees on the support
        // leg (it sees an exchange a few cycles after the motion makes it).
        let measured = input
            .measured
            .filter(|m| {
                closed_loop
                    && m.valid
                    && m.lambda == self.lambda
                    && m.c.iter().all(|v| v.is_finite())
            })
            .map(|m| m.c);
        let (plan, external) = self.choose_plan(input);
        self.z = plan.z;
        self.t_rem = plan.t.max(0.0);
        // Back to the pendulum height, linearly, by the swing's apex time τ
        // (the descent and the next touch-down then have the nominal
        // geometry), or by the exchange if that comes first.
        let to_apex = (plan.tau - self.t_since).min(self.t_rem);
        self.height_offset -= self.height_offset * (dt / to_apex.max(dt)).min(1.0);
        // F is relative to the CoM at T, eqs. (21), (24): predicted from the
        // measured state when the plan is the balance process's (it planned
        // from that state), else from the motion pendulum.
        let [zx, zy] = plan.z;
        let base = match measured {
            Some(m) if external && self.params.goal_from_measured => m,
            _ => self.c,
        };
        let cx = lip::propagate(c_const, base[0] - zx, base[1], self.t_rem).0 + zx;
        let cy = lip::propagate(c_const, base[2] - zy, base[3], self.t_rem).0 + zy;
        self.goal = [cx + plan.f[0], cy + plan.f[1], plan.f_theta];
        // Support exchange within this cycle: at T (paper §VIII: "if the step
        // time T is near zero"), or now on early ground contact.
        let swing_side = Side::of_support(self.lambda).other();
        let min_phase = self.params.min_contact_phase;
        let early_contact = self.t_since >= min_phase
            && input.foot_force[swing_side.index()] > self.params.contact_force;
        let due = self.t_rem < dt && self.t_since + self.t_rem >= min_phase;
        if due || early_contact {
            let t1 = if due { self.t_rem } else { 0.0 };
            self.advance_pendulum(t1);
            if due {
                self.swing = SwingFoot::at_rest([self.goal[0], self.goal[1], 0.0, self.goal[2]]);
            }
            self.exchange_support();
            self.advance_pendulum(dt - t1);
            self.t_since = dt - t1;
            self.t_rem = (self.t_rem - self.t_since).max(0.0);
        } else {
            // Blend in the measured state, eq. (25). ĉ is of this cycle's
            // instant; the paper blends it into the pendulum Δt later, which
            // pulls the commanded CoM back by ξ ċ Δt every cycle: a robot
            // that follows it executes the pendulum with ≈ (1 − ξ) C instead
            // of C. `blend_at_measurement` blends ĉ into the state of its own
            // instant and then advances both.
            let xi = blend_per_cycle(self.params.xi, dt);
            let at_measurement = self.params.blend_at_measurement;
            if let (true, Some(m)) = (at_measurement, measured) {
                blend(&mut self.c, &m, xi);
            }
            self.advance_pendulum(dt);
            self.swing.step(
                self.goal,
                self.t_since,
                self.t_rem,
                dt,
                plan.tau,
                self.params.step_height,
                self.params.touchdown_speed,
            );
            self.t_since += dt;
            self.t_rem = (self.t_rem - dt).max(0.0);
            if let (false, Some(m)) = (at_measurement, measured) {
                blend(&mut self.c, &m, xi);
            }
        }
        let (q, ik_clamped) = self.legs.joint_targets(
            self.lambda,
            &self.c,
            &self.swing,
            self.height_offset,
            self.q_last.as_ref(),
        );
        let qd = match self.q_last {
            Some(last) => {
                let (a, b) = (q.to_array(), last.to_array());
                Legs::from_array(std::array::from_fn(|i| (a[i] - b[i]) / dt))
            }
            None => Legs::default(),
        };
        let tau = if self.params.feedforward {
            self.feedforward(&q, &plan, input.foot_force)
        } else {
            Legs::default()
        };
        self.q_last = Some(q);
        MotionOutput {
            targets: JointTargets {
                header: input.header,
                q,
                qd,
                tau,
                generation: self.generation,
            },
            state: self.state(input.header),
            ik_clamped,
            inner_loop: !external,
        }
    }

    /// This cycle's step parameters and whether they are the balance
    /// process's. Its plan counts only if made for our support leg; otherwise
    /// (inner loop, balance missing or late) the law runs on our own state.
    fn choose_plan(&mut self, input: &MotionInput) -> (Plan, bool) {
        // The in-process law runs every cycle, used or not: its memory (the
        // last steps' durations) then follows the motion's own steps, and a
        // successor that shadows this core for a few steps has the same.
        let own = self.balance.step(BalanceInput {
            c: self.c,
            lambda: self.lambda,
            v: input.v,
            elapsed: Some(self.t_since),
        });
        let external = input.plan.filter(|p| {
            !self.params.open_loop && p.valid && p.lambda == self.lambda && plan_is_finite(p)
        });
        match external {
            Some(p) => (
                Plan {
                    z: p.z,
                    t: p.t_step,
                    tau: p.tau,
                    f: p.f,
                    f_theta: p.f_theta,
                },
                true,
            ),
            None => (
                Plan {
                    z: own.z,
                    t: own.t_used,
                    tau: own.tau,
                    f: own.f,
                    f_theta: own.f_theta,
                },
                false,
            ),
        }
    }

    /// The published state of the core.
    pub fn state(&self, header: Header) -> MotionState {
        MotionState {
            header,
            lambda: self.lambda,
            c: self.c,
            z: self.z,
            swing: self.swing.pose(),
            swing_vel: self.swing.velocity(),
            phase: self.t_since,
            t_remaining: self.t_rem,
            steps: self.steps,
            support_pose: self.support_pose,
            q: self.q_last.unwrap_or_default(),
            open_loop: self.params.open_loop,
            generation: self.generation,
            height_offset: self.height_offset,
        }
    }

    /// Servo torque feed-forward: the inverse dynamics of the motion model's
    /// own next two cycles from here (the LIP of eq. (1) about z, and the
    /// swing foot's spline), standing on the support sole. The measured-state
    /// blend (25) and re-plans move the targets in jumps that no servo should
    /// be asked to accelerate; the model's prediction has none. While both
    /// soles carry (`foot_force`, N), the torques of standing on either sole
    /// are mixed in proportion to their loads, so that the weight passes from
    /// one leg to the other as the ground takes it, not in one cycle.
    fn feedforward(&self, q: &Legs, plan: &Plan, foot_force: [f64; 2]) -> Legs {
        let (dt, c_const) = (self.dt, self.balance.params().c);
        let mut history = [*q; 3];
        let (mut c, mut swing, mut t_since, mut t_rem) =
            (self.c, self.swing, self.t_since, self.t_rem);
        for next in history.iter_mut().skip(1) {
            c = propagate_pendulum(c_const, c, self.z, dt);
            swing.step(
                self.goal,
                t_since,
                t_rem,
                dt,
                plan.tau,
                self.params.step_height,
                self.params.touchdown_speed,
            );
            t_since += dt;
            t_rem = (t_rem - dt).max(0.0);
            *next = self
                .legs
                .joint_targets(self.lambda, &c, &swing, self.height_offset, Some(q))
                .0;
        }
        let [q0, q1, q2] = &history;
        let (robot, side, g) = (
            self.legs.robot(),
            Side::of_support(self.lambda),
            lip::GRAVITY,
        );
        let on = |side: Side| {
            let tau = robot.single_support_torques([q0, q1, q2], dt, side, g);
            robot.limit_to_sole(&tau, q, side, g)
        };
        let w = load_share(foot_force, side.other());
        if w == 0.0 {
            return on(side);
        }
        let (a, b) = (on(side).to_array(), on(side.other()).to_array());
        Legs::from_array(std::array::from_fn(|i| (1.0 - w) * a[i] + w * b[i]))
    }

    /// Advances the motion pendulum by `t` about the pivot shifted by z.
    fn advance_pendulum(&mut self, t: f64) {
        self.c = propagate_pendulum(self.balance.params().c, self.c, self.z, t);
    }

    /// The swing foot becomes the support foot: re-express the pendulum and
    /// the old support foot in the new support frame, flip λ. A sole that
    /// meets the ground early is still `fz` above the support sole in the
    /// model: the new frame starts there, with the trunk `fz` lower above it
    /// and the old support sole `fz` below it, so that neither leg's target
    /// jumps (snapping it to the ground made the new support leg `fz`
    /// longer in one cycle: a push-off and a hop, BENCHMARKS.md "Flights").
    fn exchange_support(&mut self) {
        let [fx, fy, fz, fyaw] = self.swing.pose();
        self.height_offset -= fz;
        let (s, co) = fyaw.sin_cos();
        // p_new = R(-yaw) (p_old - f)
        let rot = |x: f64, y: f64| (co * x + s * y, -s * x + co * y);
        let (cx, cy) = rot(self.c[0] - fx, self.c[2] - fy);
        let (vx, vy) = rot(self.c[1], self.c[3]);
        self.c = [cx, vx, cy, vy];
        let (ox, oy) = rot(-fx, -fy);
        self.swing = SwingFoot::at_rest([ox, oy, -fz, -fyaw]);
        self.goal = [ox, oy, -fyaw];
        self.z = [0.0; 2];
        // Odometry of the support foot in W.
        let [wx, wy, wyaw] = self.support_pose;
        let (ws, wc) = wyaw.sin_cos();
        self.support_pose = [wx + wc * fx - ws * fy, wy + ws * fx + wc * fy, wyaw + fyaw];
        self.lambda = -self.lambda;
        self.t_since = 0.0;
        self.t_rem = self.params.fallback_step_time;
        self.steps += 1;
    }
}

/// The share of the weight on sole `side` by the measured loads (N): 0
/// while it carries nothing.
fn load_share(foot_force: [f64; 2], side: Side) -> f64 {
    let on = foot_force[side.index()].max(0.0);
    let off = foot_force[side.other().index()].max(0.0);
    if on > 0.0 {
        on / (on + off)
    } else {
        0.0
    }
}

fn plan_is_finite(p: &StepPlan) -> bool {
    p.z.iter().chain(p.f.iter()).all(|v| v.is_finite())
        && p.t_step.is_finite()
        && p.f_theta.is_finite()
}

/// Eq. (25): `c ← (1 − ξ) c + ξ ĉ`, componentwise.
fn blend(c: &mut [f64; 4], measured: &[f64; 4], xi: f64) {
    for (c, m) in c.iter_mut().zip(measured) {
        *c = (1.0 - xi) * *c + xi * m;
    }
}

/// The period ξ of eq. (25) is given for, s: one cycle at 100 Hz.
pub const XI_PERIOD: f64 = 0.01;

/// ξ for a cycle of `dt` s: the blend that pulls the pendulum towards the
/// measurement as fast per second as ξ does per [`XI_PERIOD`],
/// 1 − (1 − ξ)^(dt / XI_PERIOD). At 100 Hz it is ξ itself.
pub fn blend_per_cycle(xi: f64, dt: f64) -> f64 {
    if (dt - XI_PERIOD).abs() < 1e-12 {
        xi
    } else {
        1.0 - (1.0 - xi).powf(dt / XI_PERIOD)
    }
}

#[cfg(test)]
mod tests {
    use super::{blend_per_cycle, XI_PERIOD};

    #[test]
    fn the_load_share_of_a_sole_follows_the_measured_forces() {
        use super::load_share;
        use capstep_model::robot::Side;
        assert_eq!(load_share([100.0, 0.0], Side::Left), 1.0);
        assert_eq!(load_share([0.0, 100.0], Side::Left), 0.0);
        assert_eq!(load_share([30.0, 90.0], Side::Right), 0.75);
        assert_eq!(load_share([-5.0, 40.0], Side::Right), 1.0);
        assert_eq!(load_share([0.0, 0.0], Side::Right), 0.0);
    }

    #[test]
    fn with_both_soles_loaded_the_feed_forward_mixes_the_two_supports() {
        use super::{MotionCore, Plan};
        use crate::MotionParams;
        use capstep_balance::controller::Balance;
        use capstep_balance::params::Params;
        use capstep_model::robot::Robot;
        let core = MotionCore::new(
            MotionParams::default(),
            Balance::new(Params::default()).unwrap(),
            0.005,
            Robot::builtin(),
        );
        let q = core.legs.robot().standing_pose();
        let plan = Plan {
            z: [0.0; 2],
            t: 0.3,
            tau: 0.148,
            f: [0.0, -0.18],
            f_theta: 0.0,
        };
        // The core starts on the left sole.
        let left = core.feedforward(&q, &plan, [130.0, 0.0]).to_array();
        let right = core.feedforward(&q, &plan, [0.0, 130.0]).to_array();
        let none = core.feedforward(&q, &plan, [0.0, 0.0]).to_array();
        let quarter = core.feedforward(&q, &plan, [30.0, 90.0]).to_array();
        assert_eq!(left, none, "in the air: the planned support");
        assert!(left.iter().zip(&right).any(|(a, b)| (a - b).abs() > 1.0));
        for i in 0..12 {
            let want = 0.25 * left[i] + 0.75 * right[i];
            assert!(
                (quarter[i] - want).abs() < 1e-9,
                "joint {i}: {} vs {want}",
                quarter[i]
            );
        }
    }

    #[test]
    fn the_blend_pulls_as_fast_per_second_at_any_rate() {
        assert_eq!(blend_per_cycle(0.1, XI_PERIOD), 0.1);
        for (dt, n) in [(0.001, 10), (0.002, 5), (0.005, 2)] {
            let xi = blend_per_cycle(0.1, dt);
            // n cycles of dt leave the same share of the old state as one
            // cycle of XI_PERIOD: (1 − ξ_dt)^n = 1 − ξ.
            let left = (1.0 - xi).powi(n);
            assert!((left - 0.9).abs() < 1e-12, "dt {dt}: {left}");
            assert!(xi < 0.1);
        }
        assert_eq!(blend_per_cycle(0.0, 0.001), 0.0);
        assert_eq!(blend_per_cycle(1.0, 0.001), 1.0);
    }
}

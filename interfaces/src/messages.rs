//! The messages of one control cycle: fixed-size `#[repr(C)]` structs sent
//! zero-copy over iceoryx2.
//!
//! Frames (SI units, right-handed, x forward, y left, z up):
//! - **W**, world: fixed to the ground, x along the robot's initial heading.
//! - **S**, support: origin at the centre of the support foot's sole on the
//!   ground, x along the support foot's heading, z up. The paper's `c, s, z`
//!   are expressed in S.
//! - **B**, trunk: origin at the CoM reference point between the hip joints.
//!
//! Every cycle message carries a [`Header`] with the cycle number `k`, the sim
//! time, and the sensor time stamp of cycle `k`, which every layer copies from
//! its input so that the end-to-end latency can be measured at the simulator.

#[cfg(feature = "bus")]
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Support sign λ of a left-foot support phase. λ is the sign of the lateral
/// support exchange location, eq. (10): with the left foot on the ground the CoM
/// swings to its right, so s_y < 0.
pub const LAMBDA_LEFT_SUPPORT: i8 = -1;
/// Support sign λ of a right-foot support phase (the CoM passes to its left).
pub const LAMBDA_RIGHT_SUPPORT: i8 = 1;

/// Stamp of one cycle, copied from input to output by every layer.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::Header"))]
#[repr(C)]
pub struct Header {
    /// Cycle number, counted by the simulator from 0.
    pub k: u64,
    /// Sim time of the cycle's sensor reading, s.
    pub t: f64,
    /// Monotonic clock (CLOCK_MONOTONIC) when the simulator published
    /// `Sensors[k]`, ns. Travels unchanged to `JointTargets[k]`.
    pub stamp_ns: u64,
}

/// The six joints of one leg, in kinematic order from the hip, rad (angles),
/// rad/s (rates) or N·m (torques).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::LegJoints"))]
#[repr(C)]
pub struct LegJoints {
    pub hip_yaw: f64,
    pub hip_roll: f64,
    pub hip_pitch: f64,
    pub knee: f64,
    pub ankle_pitch: f64,
    pub ankle_roll: f64,
}

impl LegJoints {
    pub const NAMES: [&'static str; 6] = [
        "hip_yaw",
        "hip_roll",
        "hip_pitch",
        "knee",
        "ankle_pitch",
        "ankle_roll",
    ];

    pub fn to_array(self) -> [f64; 6] {
        [
            self.hip_yaw,
            self.hip_roll,
            self.hip_pitch,
            self.knee,
            self.ankle_pitch,
            self.ankle_roll,
        ]
    }

    pub fn from_array(a: [f64; 6]) -> Self {
        Self {
            hip_yaw: a[0],
            hip_roll: a[1],
            hip_pitch: a[2],
            knee: a[3],
            ankle_pitch: a[4],
            ankle_roll: a[5],
        }
    }

    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

/// Both legs' joints.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::Legs"))]
#[repr(C)]
pub struct Legs {
    pub left: LegJoints,
    pub right: LegJoints,
}

impl Legs {
    pub fn is_finite(&self) -> bool {
        self.left.is_finite() && self.right.is_finite()
    }

    /// Left leg first, then right, each in [`LegJoints::NAMES`] order.
    pub fn to_array(self) -> [f64; 12] {
        let mut a = [0.0; 12];
        a[..6].copy_from_slice(&self.left.to_array());
        a[6..].copy_from_slice(&self.right.to_array());
        a
    }

    pub fn from_array(a: [f64; 12]) -> Self {
        let mut l = [0.0; 6];
        let mut r = [0.0; 6];
        l.copy_from_slice(&a[..6]);
        r.copy_from_slice(&a[6..]);
        Self {
            left: LegJoints::from_array(l),
            right: LegJoints::from_array(r),
        }
    }
}

/// What a real robot's sensors report in cycle k. Simulator → estimator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::Sensors"))]
#[repr(C)]
pub struct Sensors {
    pub header: Header,
    /// Measured joint angles, rad.
    pub q: Legs,
    /// Measured joint rates, rad/s.
    pub qd: Legs,
    /// IMU attitude of the trunk, unit quaternion (w, x, y, z), B → W.
    pub imu_orientation: [f64; 4],
    /// Gyro, trunk angular velocity in B, rad/s.
    pub gyro: [f64; 3],
    /// Accelerometer, specific force in B, m/s².
    pub accel: [f64; 3],
    /// Normal contact force under each sole (left, right), N.
    pub foot_force: [f64; 2],
    /// Centre of pressure under each sole, in that sole's frame (x forward,
    /// y left of the sole centre): left x, y, then right x, y, m; 0 while
    /// the sole carries nothing. The load cells of `foot_force`.
    #[serde(default)]
    pub foot_cop: [f64; 4],
}

/// Estimator output: the CoM state relative to the support foot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::State"))]
#[repr(C)]
pub struct State {
    pub header: Header,
    /// CoM state c = (cx, ċx, cy, ċy) in S, m and m/s.
    pub c: [f64; 4],
    /// Support sign λ, see [`LAMBDA_LEFT_SUPPORT`].
    pub lambda: i8,
    /// True in the cycle in which a support exchange was detected.
    pub support_exchange: bool,
    /// False when the input was invalid and this is the last valid state, held.
    pub valid: bool,
    /// Support exchanges counted since start.
    pub steps: u32,
    /// Swing-foot pose in S from forward kinematics: x, y, z (m), yaw (rad).
    pub swing_foot: [f64; 4],
    /// Trunk roll, pitch, yaw relative to the support foot, rad.
    pub trunk_rpy: [f64; 3],
}

/// Velocity command V = (Vx, Vy, Vθ) in force for cycle k, in the robot's
/// heading frame: m/s, m/s, rad/s. Published by the simulator each cycle from
/// the scenario and the latest [`CommandRequest`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::Command"))]
#[repr(C)]
pub struct Command {
    pub header: Header,
    pub v: [f64; 3],
}

/// The push applied in cycle k (zero when none): an impulse on the trunk, N·s,
/// in W. Published by the simulator each cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::Push"))]
#[repr(C)]
pub struct Push {
    pub header: Header,
    pub impulse: [f64; 3],
    /// True in the cycle in which a push was applied.
    pub active: bool,
    /// Pushes applied since start, this one included.
    pub count: u32,
}

/// A request from `capstep cmd` to change V; latched by the simulator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "bus",
    derive(ZeroCopySend),
    type_name("capstep::CommandRequest")
)]
#[repr(C)]
pub struct CommandRequest {
    pub seq: u64,
    pub v: [f64; 3],
}

/// A request from `capstep push`: an impulse on the trunk at the next cycle,
/// N·s in W.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "bus",
    derive(ZeroCopySend),
    type_name("capstep::PushRequest")
)]
#[repr(C)]
pub struct PushRequest {
    pub seq: u64,
    pub impulse: [f64; 3],
}

/// Balance output: the step parameters of paper §VII, in S.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::StepPlan"))]
#[repr(C)]
pub struct StepPlan {
    pub header: Header,
    /// Support sign λ the plan was computed for.
    pub lambda: i8,
    /// The velocity command V the plan was computed for (after limits).
    pub v: [f64; 3],
    /// Nominal support-exchange state s = (sx, ṡx, sy, ṡy), eqs. (10)–(13).
    pub s: [f64; 4],
    /// ZMP offset z = (zx, zy) from the support foot centre, eqs. (16), (22).
    pub z: [f64; 2],
    /// Whether zx, zy lies on a bound of the foot (`zmp_x`, `zmp_y`).
    pub z_at_bound: [bool; 2],
    /// Time until the support exchange T, s, eq. (17). When `t_valid` is false
    /// the CoM never reaches the exchange location and T is the fallback the
    /// controller chose.
    pub t_step: f64,
    pub t_valid: bool,
    /// Next footstep F = (Fx, Fy) relative to the CoM at T, eqs. (21), (24).
    pub f: [f64; 2],
    /// Heading of the next footstep relative to the support foot, rad (Vθ).
    pub f_theta: f64,
    /// Half step time τ, s, eq. (15).
    pub tau: f64,
    /// False when the input was invalid and this is the last valid plan, held.
    pub valid: bool,
}

/// Joint position targets for cycle k. Motion → simulator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "bus",
    derive(ZeroCopySend),
    type_name("capstep::JointTargets")
)]
#[repr(C)]
pub struct JointTargets {
    pub header: Header,
    /// Target joint angles, rad.
    pub q: Legs,
    /// Target joint rates (feed-forward), rad/s.
    pub qd: Legs,
    /// Feed-forward joint torques, N·m: what the motion needs of each servo
    /// beyond its position error (inverse dynamics of the commanded motion).
    pub tau: Legs,
    /// Which motion process produced this: its generation, counted by swaps.
    pub generation: u64,
}

/// The motion layer's internal state, published each cycle so a replacement
/// can take over (hot-swap) and the log shows it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "bus",
    derive(ZeroCopySend),
    type_name("capstep::MotionState")
)]
#[repr(C)]
pub struct MotionState {
    pub header: Header,
    /// Support sign λ of the motion's own support leg.
    pub lambda: i8,
    /// Motion pendulum state (cx, ċx, cy, ċy) in S, eq. (25).
    pub c: [f64; 4],
    /// ZMP offset applied to the motion pendulum's pivot (zx, zy), m.
    pub z: [f64; 2],
    /// Commanded swing-foot pose in S: x, y, z (m), yaw (rad).
    pub swing: [f64; 4],
    /// Commanded swing-foot velocity in S: m/s, m/s, m/s, rad/s.
    pub swing_vel: [f64; 4],
    /// Time since the last support exchange, s.
    pub phase: f64,
    /// Time left until the planned support exchange, s.
    pub t_remaining: f64,
    /// Support exchanges since start.
    pub steps: u32,
    /// Support foot pose in W by the motion's own odometry: x, y (m), yaw (rad).
    pub support_pose: [f64; 3],
    /// Last joint targets sent.
    pub q: Legs,
    /// True while running the inner (open) loop.
    pub open_loop: bool,
    /// Generation of the process that published this.
    pub generation: u64,
    /// Height of the CoM reference point above the support sole less the
    /// pendulum's `com_height`, m: nonzero after a touch-down before the
    /// plan, back to 0 by the swing's apex time τ.
    #[serde(default)]
    pub height_offset: f64,
}

/// Simulator ground truth, for logging and evaluation only: no controller
/// layer may read it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "bus",
    derive(ZeroCopySend),
    type_name("capstep::GroundTruth")
)]
#[repr(C)]
pub struct GroundTruth {
    pub header: Header,
    /// Whole-body CoM position in W, m.
    pub com: [f64; 3],
    /// Whole-body CoM velocity in W, m/s.
    pub com_vel: [f64; 3],
    /// Trunk position (CoM reference point between the hips) in W, m.
    pub trunk_pos: [f64; 3],
    /// Trunk attitude, unit quaternion (w, x, y, z), B → W.
    pub trunk_quat: [f64; 4],
    /// Sole centre of each foot (left, right) in W, m.
    pub foot_pos: [[f64; 3]; 2],
    /// Attitude of each foot (left, right), (w, x, y, z), foot → W.
    pub foot_quat: [[f64; 4]; 2],
    /// Total linear momentum in W, kg·m/s.
    pub momentum: [f64; 3],
    /// Whether each foot (left, right) touches the ground.
    pub contact: [bool; 2],
    /// Centre of pressure of the ground's contact forces on the robot (the
    /// true ZMP) in W, m; zero while nothing touches.
    pub cop: [f64; 3],
    /// Total normal force of the ground on the robot, N.
    pub ground_force: f64,
    /// True once the robot has fallen (tilt > 45° or CoM below half height).
    pub fallen: bool,
    /// Commanded joint torque of each joint (computed, rapier does not report
    /// applied motor torques), N·m.
    pub torque: Legs,
}

/// The logger's acknowledgement: every message up to cycle `k` is recorded.
/// In lockstep the simulator keeps at most [`LOG_LAG`] cycles ahead of it, so
/// the logger never loses a sample (a topic buffers 512 per subscriber).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::LogAck"))]
#[repr(C)]
pub struct LogAck {
    pub k: u64,
}

/// Cycles the simulator may run ahead of the logger's [`LogAck`] in lockstep.
pub const LOG_LAG: u64 = 256;

impl Message for LogAck {
    const TOPIC: &'static str = "log_ack";
}

/// [`Handover::phase`]: the successor shadows the running motion process and
/// is ready to take over (`k`: the last cycle it shadowed).
pub const HANDOVER_READY: u8 = 1;
/// The running process accepts: it publishes JointTargets through `k − 1`,
/// the successor from `k` on.
pub const HANDOVER_ACCEPT: u8 = 2;
/// The successor publishes from cycle `k`: sent just before JointTargets[k].
pub const HANDOVER_ACTIVE: u8 = 3;
/// The running process resumed publishing at cycle `k` (the successor did
/// not take over); the successor must exit.
pub const HANDOVER_ABORT: u8 = 4;
/// Motion's standby killed the process it watches, whose JointTargets[k]
/// had not come by the standby's deadline (realtime), and published cycle
/// `k` in its place: `pid` is the standby's.
pub const HANDOVER_FENCED: u8 = 5;

/// The hot-swap handshake between two motion processes (see
/// `capstep_motion::node`): never both, never neither, publish a cycle's
/// JointTargets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "bus", derive(ZeroCopySend), type_name("capstep::Handover"))]
#[repr(C)]
pub struct Handover {
    /// [`HANDOVER_READY`], [`HANDOVER_ACCEPT`], [`HANDOVER_ACTIVE`],
    /// [`HANDOVER_ABORT`] or [`HANDOVER_FENCED`].
    pub phase: u8,
    /// Generation of the successor (the running process's + 1).
    pub generation: u64,
    /// The cycle the phase refers to (see the phase constants).
    pub k: u64,
    /// Process id of the sender.
    pub pid: u32,
    /// READY: cycles shadowed, and how many of them gave exactly the running
    /// process's MotionState.
    pub shadowed: u32,
    pub matched: u32,
    /// READY: largest |q_shadow − q_running| over the shadowed cycles, rad.
    pub dq_max: f64,
    /// FENCED: how long after Sensors[k] the standby fenced, s.
    pub late_s: f64,
}

impl Message for Handover {
    const TOPIC: &'static str = "motion_handover";
}

/// [`ProcessEvent::kind`]: a supervised process ended unexpectedly.
pub const EVENT_EXITED: u8 = 1;
/// The launcher started a replacement after [`EVENT_EXITED`].
pub const EVENT_RESTARTED: u8 = 2;
/// A hot-swap completed: `pid` took over from `old_pid` at cycle `header.k`.
pub const EVENT_SWAPPED: u8 = 3;
/// A hot-swap failed; the running process kept running.
pub const EVENT_SWAP_FAILED: u8 = 4;
/// The watchdog found `pid` stalled (no output for `watchdog_cycles`
/// periods) and killed it; [`EVENT_EXITED`] follows.
pub const EVENT_STALLED: u8 = 5;
/// A scenario's `[[process_fault]]` was applied to `pid` (`code`: 1 stall,
/// 2 kill, 3 delay).
pub const EVENT_FAULT: u8 = 6;

/// What the launcher saw happen to its processes, for the log
/// (`/capstep/events`): a restart's gap is marked by EXITED … RESTARTED.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(
    feature = "bus",
    derive(ZeroCopySend),
    type_name("capstep::ProcessEvent")
)]
#[repr(C)]
pub struct ProcessEvent {
    /// The last cycle the launcher had seen (Sensors) when it happened.
    pub header: Header,
    /// [`EVENT_EXITED`], [`EVENT_RESTARTED`], [`EVENT_SWAPPED`],
    /// [`EVENT_SWAP_FAILED`], [`EVENT_STALLED`] or [`EVENT_FAULT`].
    pub kind: u8,
    /// The process's name in the launch file, UTF-8, NUL-padded.
    pub process: [u8; 16],
    pub pid: u32,
    /// The process it replaced (RESTARTED, SWAPPED), else 0.
    pub old_pid: u32,
    /// EXITED: the exit code, or -1 when a signal ended it.
    pub code: i32,
    /// EXITED: the signal that ended it, else 0.
    pub signal: i32,
    /// Restarts of this process so far.
    pub restarts: u32,
}

impl ProcessEvent {
    /// `name` NUL-padded (cut at 16 bytes on a character boundary).
    pub fn name_bytes(name: &str) -> [u8; 16] {
        let mut out = [0u8; 16];
        let mut n = 0;
        for (i, c) in name.char_indices() {
            if i + c.len_utf8() > 16 {
                break;
            }
            n = i + c.len_utf8();
        }
        out[..n].copy_from_slice(&name.as_bytes()[..n]);
        out
    }

    /// The process name.
    pub fn process_name(&self) -> String {
        let end = self.process.iter().position(|b| *b == 0).unwrap_or(16);
        String::from_utf8_lossy(&self.process[..end]).into_owned()
    }
}

impl Message for ProcessEvent {
    const TOPIC: &'static str = "events";
}

/// A message type with its topic name. The service name on the bus is
/// `capstep/<instance>/<TOPIC>`; with the `bus` feature every message can be
/// sent zero-copy.
#[cfg(feature = "bus")]
pub trait Message:
    ZeroCopySend + Copy + Default + core::fmt::Debug + Serialize + for<'de> Deserialize<'de> + 'static
{
    const TOPIC: &'static str;
}

/// A message type with its topic name (the data alone, without the `bus`
/// feature).
#[cfg(not(feature = "bus"))]
pub trait Message:
    Copy + Default + core::fmt::Debug + Serialize + for<'de> Deserialize<'de> + 'static
{
    const TOPIC: &'static str;
}

macro_rules! topics {
    ($($ty:ty => $name:literal),* $(,)?) => {
        $(impl Message for $ty { const TOPIC: &'static str = $name; })*
        /// Every topic name, in cycle order.
        pub const TOPICS: &[&str] = &[$($name),*];
    };
}

topics! {
    Sensors => "sensors",
    Command => "command",
    Push => "push",
    State => "state",
    StepPlan => "step_plan",
    JointTargets => "joint_targets",
    MotionState => "motion_state",
    GroundTruth => "ground_truth",
    CommandRequest => "cmd_request",
    PushRequest => "push_request",
}

//! The estimator core: one [`Sensors`] sample in, one [`State`] out.

use capstep_interfaces::messages::{Header, Sensors, State};
use capstep_model::angle::wrap;
use capstep_model::robot::{Fk, Robot, Side};
use nalgebra::{
    Isometry2, Isometry3, Point2, Point3, Quaternion, Translation3, UnitQuaternion, Vector2,
    Vector3,
};

use crate::{LipFilter, Params, SupportTracker, VelocityFit};

/// Sensors → CoM state `c = (c_x, ċ_x, c_y, ċ_y)` in S and support sign λ.
///
/// - Kinematics: `Robot::fk_with_attitude` of the measured joint angles and
///   the IMU attitude (B → W) gives every pose in the frame with B's origin
///   and W's axes; the IMU's yaw cancels out of everything reported.
/// - S: origin at the support sole centre, z along W's z (up), x along the
///   support sole's x axis projected on the ground (its heading).
/// - `c_x, c_y`: the CoM reference point (origin of B, between the hips,
///   paper §I) in S, unfiltered.
/// - `ċ_x, ċ_y`: slope of the least-squares line through the last
///   `velocity_window` positions of the reference point relative to the
///   support sole ([`VelocityFit`], lag (N − 1)/2 cycles for an accelerating
///   CoM), then turned into S. The positions are kept in W's axes (the IMU's),
///   not in S: a support sole that slips in yaw turns S, and differences in S
///   would add that turn (ω × c) to ċ, which the pendulum (1) does not feel.
///   Only the IMU's yaw change over the window enters. At a support exchange
///   the stored positions are moved to the new sole, so ċ stays continuous
///   (the feet are assumed still on the ground then).
///   With `lip_accel_std` > 0 the same positions go through the pendulum's
///   Kalman filter ([`LipFilter`]) instead: no lag on a pendulum swing, a
///   third of the fit's noise (the fit still decides when ċ is valid). Its
///   lateral pivot is the soles' measured centre of pressure (`foot_cop`),
///   its sagittal one the sole centre ([`lateral_pivot`]).
/// - Non-finite joint angles or attitude, or a time that does not advance:
///   the last valid state is held with `valid = false` and counted
///   ([`Estimator::rejected_inputs`]). Non-finite sole forces count as
///   unloaded, a non-finite centre of pressure as none; joint rates, gyro
///   and accelerometer are not used.
#[derive(Debug, Clone)]
pub struct Estimator {
    robot: Robot,
    params: Params,
    tracker: SupportTracker,
    fit: VelocityFit,
    /// The pendulum's Kalman filter (`lip_accel_std` > 0).
    lip: Option<LipFilter>,
    /// ċ of the complementary filter (`accel_time`), W's axes, m/s.
    filtered: Option<Vector2<f64>>,
    last: Option<State>,
    last_t: Option<f64>,
    steps: u32,
    /// Samples rejected (non-finite or non-unit attitude, non-finite joint
    /// angles, time not advancing): each held the last valid state.
    rejected: u64,
}

/// Unit quaternion from (w, x, y, z), if finite and of roughly unit norm.
fn attitude(q: &[f64; 4]) -> Option<UnitQuaternion<f64>> {
    let q = Quaternion::new(q[0], q[1], q[2], q[3]);
    let n = q.norm();
    (n.is_finite() && (0.5..=1.5).contains(&n)).then(|| UnitQuaternion::from_quaternion(q))
}

/// The support frame S of `side`'s sole, in the frame of `fk`.
fn support_frame(fk: &Fk, side: Side) -> Isometry3<f64> {
    let sole = fk.sole(side);
    let x = sole.rotation * Vector3::x();
    Isometry3::from_parts(
        Translation3::from(sole.translation.vector),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), x.y.atan2(x.x)),
    )
}

impl Estimator {
    /// An estimator for `robot`; fails with a message naming the bad key.
    pub fn new(robot: Robot, params: Params) -> Result<Self, String> {
        params.validate()?;
        let lip = (params.lip_accel_std > 0.0).then(|| {
            let h = robot.standing_com_over_left_sole().z;
            LipFilter::new(
                (capstep_model::lip::GRAVITY / h).sqrt(),
                params.lip_accel_std,
                params.lip_position_std,
            )
        });
        Ok(Self {
            lip,
            robot,
            params,
            tracker: SupportTracker::new(params),
            fit: VelocityFit::new(params.velocity_window),
            filtered: None,
            last: None,
            last_t: None,
            steps: 0,
            rejected: 0,
        })
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Sensor samples rejected so far; each one held the last valid state.
    pub fn rejected_inputs(&self) -> u64 {
        self.rejected
    }

    /// Support sign λ currently assumed.
    pub fn lambda(&self) -> i8 {
        self.tracker.lambda()
    }

    /// One cycle.
    pub fn step(&mut self, s: &Sensors) -> State {
        let t = s.header.t;
        let Some(att) = attitude(&s.imu_orientation) else {
            return self.hold(s.header);
        };
        let time_ok = t.is_finite() && self.last_t.is_none_or(|t0| t > t0);
        if !s.q.is_finite() || !time_ok {
            return self.hold(s.header);
        }
        if self.last_t.is_some_and(|t0| t - t0 > self.params.max_gap) {
            self.fit.reset();
            self.filtered = None;
            if let Some(lip) = &mut self.lip {
                lip.reset();
            }
        }
        let dt = self.last_t.map(|t0| t - t0);
        self.last_t = Some(t);
        let fk = self.robot.fk_with_attitude(&s.q, &att);
        let heights = Side::BOTH.map(|side| fk.sole(side).translation.vector.z);
        let old = self.tracker.support();
        let upd = self.tracker.update(heights, s.foot_force);
        let frame = support_frame(&fk, upd.support);
        let sole_xy = |side: Side| fk.sole(side).translation.vector.xy();
        if upd.exchanged {
            // Stored c − old sole become c − new sole.
            let shift = sole_xy(old) - sole_xy(upd.support);
            self.fit.reframe(&Isometry2::new(shift, 0.0));
            if let Some(lip) = &mut self.lip {
                lip.reframe(shift);
            }
            self.steps = self.steps.saturating_add(1);
        }
        // CoM reference point (origin of B) in S, eq. notation c of §V.
        let com = fk.com_reference();
        let c = frame.inverse_transform_point(&Point3::from(com));
        let rel = Point2::from(com.xy() - sole_xy(upd.support));
        self.fit.push(t, rel);
        let fit = match &mut self.lip {
            // Valid once the line fit would be, for the same start-up.
            Some(lip) => {
                let pivot = lateral_pivot(&fk, s, upd.support, &frame.rotation);
                Some(lip.update_about(t, rel, pivot)).filter(|_| self.fit.ready())
            }
            None => self.fit.velocity(),
        };
        let v_w = match (self.params.accel_time, fit, self.filtered, dt) {
            (tc, Some(v_fit), Some(v0), Some(dt))
                if tc > 0.0 && s.accel.iter().all(|a| a.is_finite()) =>
            {
                // Specific force f in B: the acceleration is R f + g.
                let a = att * Vector3::from(s.accel);
                let predicted = v0 + a.xy() * dt;
                Some(predicted + (v_fit - predicted) * (dt / tc).min(1.0))
            }
            _ => fit,
        };
        self.filtered = v_w;
        let v = v_w.map(|v| (frame.rotation.inverse() * Vector3::new(v.x, v.y, 0.0)).xy());
        let swing = fk.sole(upd.support.other());
        let sw = frame.inverse_transform_point(&Point3::from(swing.translation.vector));
        let sw_x = frame.rotation.inverse() * (swing.rotation * Vector3::x());
        let (roll, pitch, yaw) = (frame.rotation.inverse() * att).euler_angles();
        let vv = v.unwrap_or_default();
        let state = State {
            header: s.header,
            c: [c.x, vv.x, c.y, vv.y],
            lambda: self.tracker.lambda(),
            support_exchange: upd.exchanged,
            valid: v.is_some(),
            steps: self.steps,
            swing_foot: [sw.x, sw.y, sw.z, wrap(sw_x.y.atan2(sw_x.x))],
            trunk_rpy: [roll, pitch, yaw],
        };
        if state.valid {
            self.last = Some(state);
        }
        state
    }

    /// The last valid state with this cycle's header and `valid = false`.
    fn hold(&mut self, header: Header) -> State {
        self.rejected += 1;
        let mut st = self.last.unwrap_or(State {
            lambda: self.tracker.lambda(),
            steps: self.steps,
            ..State::default()
        });
        st.header = header;
        st.valid = false;
        st.support_exchange = false;
        st
    }
}

/// The pendulum's pivot for [`LipFilter::update_about`], relative to the
/// `support` sole in W's axes (m): laterally the measured centre of pressure
/// of the loaded soles (`foot_force`-weighted) less the whole-body CoM's
/// offset from the CoM reference point (eq. (1) holds for the whole body,
/// whose CoP it is); sagittally the sole centre. On the spot the sagittal
/// CoP follows the swing leg's angular momentum, not the trunk's
/// acceleration (BENCHMARKS.md, "The measured CoP as the pivot"). Zero when
/// no sole carries or a reading is not finite. (A log recorded before
/// `foot_cop` reads zeros: the sole centres.)
fn lateral_pivot(fk: &Fk, s: &Sensors, support: Side, rot: &UnitQuaternion<f64>) -> Vector2<f64> {
    let mut sum = Vector3::zeros();
    let mut total = 0.0;
    for side in Side::BOTH {
        let f = s.foot_force[side.index()];
        let [x, y] = [
            s.foot_cop[2 * side.index()],
            s.foot_cop[2 * side.index() + 1],
        ];
        if !(f.is_finite() && x.is_finite() && y.is_finite()) {
            return Vector2::zeros();
        }
        if f > 0.0 {
            sum += f * fk
                .sole(side)
                .transform_point(&Point3::new(x, y, 0.0))
                .coords;
            total += f;
        }
    }
    if total <= 0.0 {
        return Vector2::zeros();
    }
    let cop = sum / total;
    let offset = fk.com - fk.com_reference();
    let p = cop - fk.sole(support).translation.vector - offset;
    let lateral = rot.inverse() * Vector3::new(p.x, p.y, 0.0);
    (rot * Vector3::new(0.0, lateral.y, 0.0)).xy()
}

//! Deterministic, distinctive messages of every type, for end-to-end checks of
//! the bus (`capstep bus-probe`, tests) and of anything that stores messages:
//! every field is non-default and differs from every other field, bools are
//! true, signs are mixed, and the floats include values that only survive an
//! exact round trip (0.1 + 0.2, -0.0, the smallest subnormal, 1e300).

use crate::messages::*;

/// One message of every type. `variant` shifts every number, so two publishers
/// (e.g. on two instances) send distinguishable sets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeSamples {
    pub sensors: Sensors,
    pub command: Command,
    pub push: Push,
    pub state: State,
    pub step_plan: StepPlan,
    pub joint_targets: JointTargets,
    pub motion_state: MotionState,
    pub ground_truth: GroundTruth,
    pub cmd_request: CommandRequest,
    pub push_request: PushRequest,
}

/// Called by [`ProbeSamples::for_each`] with each sample and its type.
pub trait SampleVisitor {
    type Error;
    fn visit<T: Message>(&mut self, sample: &T) -> Result<(), Self::Error>;
}

/// Hands out a distinct float per field: ±(n + 1)·(0.1 + 0.2) + 1000·variant.
struct Seq {
    n: u64,
    variant: u64,
}

impl Seq {
    fn f(&mut self) -> f64 {
        self.n += 1;
        let sign = if self.n.is_multiple_of(2) { -1.0 } else { 1.0 };
        sign * self.n as f64 * (0.1 + 0.2) + 1000.0 * self.variant as f64
    }
    fn arr<const N: usize>(&mut self) -> [f64; N] {
        core::array::from_fn(|_| self.f())
    }
    fn legs(&mut self) -> Legs {
        Legs::from_array(self.arr())
    }
    fn header(&mut self) -> Header {
        self.n += 1;
        Header {
            k: 1_000_000 * (self.variant + 1) + self.n,
            t: self.f(),
            stamp_ns: 0xdead_beef_0000_0000 + self.n,
        }
    }
    fn count(&mut self) -> u32 {
        self.n += 1;
        4_000_000_000 + self.n as u32 + self.variant as u32
    }
}

impl ProbeSamples {
    pub fn new(variant: u64) -> Self {
        let mut s = Seq { n: 0, variant };
        Self {
            sensors: Sensors {
                header: s.header(),
                q: s.legs(),
                qd: s.legs(),
                imu_orientation: s.arr(),
                // Values only an exact round trip preserves.
                gyro: [-0.0, 5e-324, -1e300],
                accel: s.arr(),
                foot_force: s.arr(),
                foot_cop: s.arr(),
            },
            command: Command {
                header: s.header(),
                v: s.arr(),
            },
            push: Push {
                header: s.header(),
                impulse: s.arr(),
                active: true,
                count: s.count(),
            },
            state: State {
                header: s.header(),
                c: s.arr(),
                lambda: LAMBDA_LEFT_SUPPORT,
                support_exchange: true,
                valid: true,
                steps: s.count(),
                swing_foot: s.arr(),
                trunk_rpy: s.arr(),
            },
            step_plan: StepPlan {
                header: s.header(),
                lambda: LAMBDA_LEFT_SUPPORT,
                v: s.arr(),
                s: s.arr(),
                z: s.arr(),
                z_at_bound: [true, true],
                t_step: s.f(),
                t_valid: true,
                f: s.arr(),
                f_theta: s.f(),
                tau: s.f(),
                valid: true,
            },
            joint_targets: JointTargets {
                header: s.header(),
                q: s.legs(),
                qd: s.legs(),
                tau: s.legs(),
                generation: u64::MAX - variant,
            },
            motion_state: MotionState {
                header: s.header(),
                lambda: LAMBDA_LEFT_SUPPORT,
                c: s.arr(),
                z: s.arr(),
                swing: s.arr(),
                swing_vel: s.arr(),
                phase: s.f(),
                t_remaining: s.f(),
                steps: s.count(),
                support_pose: s.arr(),
                q: s.legs(),
                open_loop: true,
                generation: u64::MAX - 1 - variant,
                height_offset: s.f(),
            },
            ground_truth: GroundTruth {
                header: s.header(),
                com: s.arr(),
                com_vel: s.arr(),
                trunk_pos: s.arr(),
                trunk_quat: s.arr(),
                foot_pos: [s.arr(), s.arr()],
                foot_quat: [s.arr(), s.arr()],
                momentum: s.arr(),
                contact: [true, true],
                cop: s.arr(),
                ground_force: s.f(),
                fallen: true,
                torque: s.legs(),
            },
            cmd_request: CommandRequest {
                seq: u64::MAX - 2 - variant,
                v: s.arr(),
            },
            push_request: PushRequest {
                seq: u64::MAX - 3 - variant,
                impulse: s.arr(),
            },
        }
    }

    /// Calls `v.visit(sample)` for every sample, in [`TOPICS`] order.
    pub fn for_each<V: SampleVisitor>(&self, v: &mut V) -> Result<(), V::Error> {
        v.visit(&self.sensors)?;
        v.visit(&self.command)?;
        v.visit(&self.push)?;
        v.visit(&self.state)?;
        v.visit(&self.step_plan)?;
        v.visit(&self.joint_targets)?;
        v.visit(&self.motion_state)?;
        v.visit(&self.ground_truth)?;
        v.visit(&self.cmd_request)?;
        v.visit(&self.push_request)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Collects every sample's topic and its JSON numbers.
    struct Collect(Vec<(&'static str, serde_json::Value)>);
    impl SampleVisitor for Collect {
        type Error = serde_json::Error;
        fn visit<T: Message>(&mut self, sample: &T) -> Result<(), Self::Error> {
            self.0.push((T::TOPIC, serde_json::to_value(sample)?));
            Ok(())
        }
    }

    fn leaves(v: &serde_json::Value, out: &mut Vec<serde_json::Value>) {
        match v {
            serde_json::Value::Array(a) => a.iter().for_each(|x| leaves(x, out)),
            serde_json::Value::Object(o) => o.values().for_each(|x| leaves(x, out)),
            x => out.push(x.clone()),
        }
    }

    #[test]
    fn samples_cover_every_topic_with_distinct_non_default_fields() {
        let mut c = Collect(Vec::new());
        ProbeSamples::new(0).for_each(&mut c).unwrap();
        let topics: Vec<_> = c.0.iter().map(|(t, _)| *t).collect();
        assert_eq!(topics, TOPICS);

        let mut all = Vec::new();
        for (_, v) in &c.0 {
            leaves(v, &mut all);
        }
        // Numbers as their exact JSON text: u64 near u64::MAX stay distinct.
        let mut numbers: Vec<String> = Vec::new();
        for leaf in &all {
            match leaf {
                serde_json::Value::Bool(b) => assert!(*b),
                serde_json::Value::Number(n) => numbers.push(n.to_string()),
                other => panic!("unexpected leaf {other}"),
            }
        }
        // Nothing is zero except the one deliberate -0.0; every number is
        // distinct except λ = -1, which State, StepPlan and MotionState share.
        let zeros: Vec<_> = numbers
            .iter()
            .filter(|x| x.parse::<f64>() == Ok(0.0))
            .collect();
        assert_eq!(zeros, ["-0.0"]);
        let mut distinct = numbers.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), numbers.len() - 2);
        assert_eq!(numbers.iter().filter(|x| *x == "-1").count(), 3);
        assert!(numbers.len() > 200, "{}", numbers.len());
    }

    #[test]
    fn variants_shift_every_float_by_1000() {
        let (a, b) = (ProbeSamples::new(0), ProbeSamples::new(1));
        assert_eq!(a.sensors.header.t, -2.0 * (0.1 + 0.2));
        assert_eq!(b.sensors.header.t, -2.0 * (0.1 + 0.2) + 1000.0);
        assert!((b.state.c[1] - a.state.c[1] - 1000.0).abs() < 1e-9);
        assert_ne!(a.cmd_request.seq, b.cmd_request.seq);
        assert_ne!(a.ground_truth.header.k, b.ground_truth.header.k);
    }
}

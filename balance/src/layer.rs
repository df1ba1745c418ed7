//! The balance layer as the pipeline runs it: [`Balance`] fed by the
//! estimator's `State[k]` and the `Command[k]` in force, producing
//! `StepPlan[k]`. Pure, so the process shell, replay verification and tests
//! all run the same code.

use capstep_interfaces::messages::{Command, State, StepPlan};

use crate::controller::{Balance, BalanceInput, BalanceOutput};

/// One balance layer: the controller plus what it tracks across cycles.
#[derive(Debug, Clone)]
pub struct BalanceLayer {
    balance: Balance,
    /// V in force: the last command seen.
    v: [f64; 3],
    /// Sim time of the last observed support exchange, s.
    last_exchange: Option<f64>,
    last_steps: Option<u32>,
    last_lambda: Option<i8>,
    /// Inputs with a NaN or ±∞ seen: states whose plan was held, and
    /// commands not latched.
    nonfinite: u64,
    /// The last plan made from a finite state.
    last_plan: Option<StepPlan>,
}

impl BalanceLayer {
    pub fn new(balance: Balance) -> Self {
        Self {
            balance,
            v: [0.0; 3],
            last_exchange: None,
            last_steps: None,
            last_lambda: None,
            nonfinite: 0,
            last_plan: None,
        }
    }

    /// States and commands with a NaN or ±∞ seen so far (each one held the
    /// last valid plan, or kept the last V).
    pub fn nonfinite_inputs(&self) -> u64 {
        self.nonfinite
    }

    /// One cycle: `command` is `Command[k]` when it arrived (V is latched;
    /// a non-finite V is not, the last one stays). A state with a NaN or ±∞
    /// holds the last valid plan (`valid = false`) without running the
    /// controller; see [`BalanceLayer::nonfinite_inputs`].
    pub fn step(&mut self, state: &State, command: Option<&Command>) -> StepPlan {
        if let Some(c) = command {
            if c.v.iter().all(|x| x.is_finite()) {
                self.v = c.v;
            } else {
                self.nonfinite += 1;
            }
        }
        if !state_is_finite(state) {
            self.nonfinite += 1;
            // Before any plan: an invalid default one (motion ignores it).
            let held = self.last_plan.unwrap_or(StepPlan {
                lambda: state.lambda,
                ..StepPlan::default()
            });
            return StepPlan {
                header: state.header,
                valid: false,
                ..held
            };
        }
        let t = state.header.t;
        // An exchange: flagged, or seen in the step count or the support
        // sign (one that fell in a gap of the states). A count that goes
        // back is a restarted estimator, not an exchange.
        let counted = self.last_steps.is_some_and(|n| state.steps > n);
        let flipped = self.last_lambda.is_some_and(|l| l != state.lambda);
        if state.support_exchange || counted || flipped {
            self.last_exchange = Some(t);
        }
        self.last_steps = Some(state.steps);
        self.last_lambda = Some(state.lambda);
        let input = BalanceInput {
            c: state.c,
            lambda: state.lambda,
            v: self.v,
            elapsed: self.last_exchange.map(|t0| (t - t0).max(0.0)),
        };
        let mut out = self.balance.step(input);
        // A held (invalid) state gives a held plan.
        out.valid &= state.valid;
        let plan = step_plan(state, &out);
        self.last_plan = Some(plan);
        plan
    }
}

/// Every float of the state the layer reads is finite.
fn state_is_finite(s: &State) -> bool {
    s.header.t.is_finite() && s.c.iter().all(|x| x.is_finite())
}

/// The bus message of a plan.
pub fn step_plan(state: &State, out: &BalanceOutput) -> StepPlan {
    StepPlan {
        header: state.header,
        lambda: out.lambda,
        v: out.v,
        s: out.s,
        z: out.z,
        z_at_bound: out.z_at_bound,
        t_step: out.t_used,
        t_valid: out.t.is_some(),
        f: out.f,
        f_theta: out.f_theta,
        tau: out.tau,
        valid: out.valid,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use capstep_interfaces::messages::Header;

    fn state(t: f64, steps: u32, exchange: bool) -> State {
        State {
            header: Header {
                k: (t * 100.0) as u64,
                t,
                stamp_ns: 7,
            },
            c: [0.0, 0.0, -0.07, 0.2],
            lambda: -1,
            support_exchange: exchange,
            valid: true,
            steps,
            ..State::default()
        }
    }

    #[test]
    fn plan_matches_the_controller_and_carries_the_header() {
        let mut layer = BalanceLayer::new(Balance::new(Params::default()).unwrap());
        let cmd = Command {
            v: [0.1, 0.0, 0.0],
            ..Command::default()
        };
        let s = state(1.0, 3, false);
        let plan = layer.step(&s, Some(&cmd));
        let mut reference = Balance::new(Params::default()).unwrap();
        let out = reference.step(BalanceInput {
            c: s.c,
            lambda: -1,
            v: cmd.v,
            elapsed: None,
        });
        assert_eq!(plan, step_plan(&s, &out));
        assert_eq!(plan.header, s.header);
        // V is latched when Command[k] is missing.
        let plan2 = layer.step(&state(1.01, 3, false), None);
        assert_eq!(plan2.v, out.v);
    }

    #[test]
    fn minimum_step_time_counts_from_the_observed_exchange() {
        let p = Params::default();
        let mut layer = BalanceLayer::new(Balance::new(p).unwrap());
        layer.step(&state(1.0, 3, false), None);
        // Exchange seen at t = 1.02: 0.01 s later T >= t_min - 0.01.
        layer.step(&state(1.02, 4, true), None);
        let plan = layer.step(&state(1.03, 4, false), None);
        assert!(plan.t_step >= p.t_min - 0.01 - 1e-9, "T {}", plan.t_step);
    }

    #[test]
    fn a_restarted_estimator_is_not_an_exchange_but_a_missed_one_is_seen() {
        let p = Params::default();
        let plan_at = |states: &[State]| {
            let mut layer = BalanceLayer::new(Balance::new(p).unwrap());
            states.iter().map(|s| layer.step(s, None)).last().unwrap()
        };
        let exchange = state(1.0, 4, true);
        // Pushed outwards: the law wants the next step at once, t_min
        // after the exchange at the earliest.
        let pushed = |t, steps| State {
            c: [0.0, 0.0, -0.07, -0.6],
            ..state(t, steps, false)
        };
        // Its step count starts over: the step's time still counts from 1.0.
        let restarted = plan_at(&[exchange, pushed(1.2, 0)]);
        let on = plan_at(&[exchange, pushed(1.2, 4)]);
        assert_eq!(restarted.t_step, on.t_step);
        assert!(on.t_step < p.t_min, "T {}", on.t_step);
        // The support changed while no state came: an exchange at 1.2.
        let flipped = State {
            lambda: 1,
            ..state(1.2, 0, false)
        };
        let flagged = State {
            lambda: 1,
            ..state(1.2, 5, true)
        };
        assert_eq!(
            plan_at(&[exchange, flipped]).t_step,
            plan_at(&[exchange, flagged]).t_step
        );
    }

    #[test]
    fn non_finite_states_hold_the_last_plan_and_are_counted() {
        let mut layer = BalanceLayer::new(Balance::new(Params::default()).unwrap());
        // Before any plan: an invalid default plan, no panic.
        let mut bad = state(0.99, 3, false);
        bad.c[0] = f64::NAN;
        let first = layer.step(&bad, None);
        assert!(!first.valid);
        assert_eq!(first.header, bad.header);
        assert_eq!(first.lambda, -1);
        let cmd = Command {
            v: [0.1, 0.0, 0.0],
            ..Command::default()
        };
        let good = layer.step(&state(1.0, 3, false), Some(&cmd));
        assert!(good.valid);
        let specials = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::from_bits(0x7ff8_0000_0000_0001),
        ];
        for (i, x) in specials.into_iter().enumerate() {
            let mut s = state(1.01 + 0.01 * i as f64, 3, false);
            s.c[i] = x;
            let held = layer.step(&s, Some(&cmd));
            assert!(!held.valid);
            assert_eq!(held.header, s.header);
            // The last valid plan, bit for bit.
            assert_eq!(
                StepPlan {
                    header: good.header,
                    valid: true,
                    ..held
                },
                good
            );
        }
        assert_eq!(layer.nonfinite_inputs(), 5);
        // A non-finite command is not latched: V stays (0.1, 0, 0).
        let nan_cmd = Command {
            v: [f64::NAN, f64::INFINITY, 0.0],
            ..Command::default()
        };
        let next = layer.step(&state(1.1, 3, false), Some(&nan_cmd));
        assert!(next.valid);
        assert_eq!(next.v, good.v);
        assert_eq!(layer.nonfinite_inputs(), 6);
        // Finite again: planning resumes, every number finite.
        let after = layer.step(&state(1.11, 3, false), None);
        assert!(after.valid && after.t_step.is_finite() && after.f.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn an_invalid_state_holds_an_invalid_plan() {
        let mut layer = BalanceLayer::new(Balance::new(Params::default()).unwrap());
        let mut s = state(1.0, 0, false);
        s.valid = false;
        assert!(!layer.step(&s, None).valid);
    }
}

//! The motion layer's input boundary: every NaN or ±∞ is removed before the
//! core sees it (pure; [`crate::MotionCore::step`] calls [`screen`] first,
//! the process shell calls it too, to count and warn).
//!
//! - A StepPlan with any non-finite number is dropped: the core runs the
//!   balance law on its own pendulum state (the paper's inner loop).
//! - A measured State with a non-finite CoM state c is dropped: no blend.
//! - A non-finite velocity command V becomes V = 0 (walk on the spot).
//! - A non-finite sole force becomes 0 N (no early-contact exchange).
//!
//! A State or StepPlan marked invalid (`valid == false`: an estimator that
//! has no velocity yet, as after a restart, or that holds its last state on
//! bad sensors) is dropped in the same way, but not counted as removed.

use capstep_interfaces::{State, StepPlan};

use crate::MotionInput;

/// What [`screen`] removed from one cycle's input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Screened {
    pub plan: bool,
    pub measured: bool,
    pub v: bool,
    pub foot_force: bool,
}

impl Screened {
    /// Something was removed.
    pub fn any(&self) -> bool {
        self.plan || self.measured || self.v || self.foot_force
    }
}

fn plan_is_finite(p: &StepPlan) -> bool {
    p.v.iter()
        .chain(&p.s)
        .chain(&p.z)
        .chain(&p.f)
        .chain(&[p.t_step, p.f_theta, p.tau])
        .all(|x| x.is_finite())
}

fn state_is_finite(s: &State) -> bool {
    s.c.iter().all(|x| x.is_finite())
}

/// `input` without its invalid and non-finite parts, and which non-finite
/// parts were removed. The identity on a valid input whose numbers are all
/// finite.
pub fn screen(input: &MotionInput) -> (MotionInput, Screened) {
    let mut out = *input;
    out.plan = input.plan.filter(|p| p.valid);
    out.measured = input.measured.filter(|m| m.valid);
    let mut what = Screened::default();
    if out.plan.is_some_and(|p| !plan_is_finite(&p)) {
        out.plan = None;
        what.plan = true;
    }
    if out.measured.is_some_and(|m| !state_is_finite(&m)) {
        out.measured = None;
        what.measured = true;
    }
    if !input.v.iter().all(|x| x.is_finite()) {
        out.v = [0.0; 3];
        what.v = true;
    }
    for f in out.foot_force.iter_mut() {
        if !f.is_finite() {
            *f = 0.0;
            what.foot_force = true;
        }
    }
    (out, what)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{MotionCore, MotionParams};
    use capstep_balance::{Balance, Params};
    use capstep_interfaces::Header;
    use capstep_model::robot::Robot;

    const SPECIALS: [f64; 4] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN];

    fn input(k: u64) -> MotionInput {
        MotionInput {
            header: Header {
                k,
                t: k as f64 * 0.01,
                stamp_ns: 0,
            },
            plan: None,
            measured: None,
            v: [0.1, 0.0, 0.0],
            foot_force: [30.0, 30.0],
        }
    }

    #[test]
    fn finite_input_passes_unchanged() {
        let mut i = input(3);
        i.plan = Some(StepPlan {
            valid: true,
            t_step: 0.3,
            ..StepPlan::default()
        });
        i.measured = Some(State {
            valid: true,
            c: [-0.0, 5e-324, 0.1, 1.0],
            ..State::default()
        });
        let (o, what) = screen(&i);
        assert_eq!(what, Screened::default());
        assert!(!what.any());
        assert_eq!(format!("{o:?}"), format!("{i:?}"));
    }

    /// An estimator without a velocity yet (after a restart) marks its State
    /// invalid, and balance its plan: the core runs the inner loop on its
    /// own pendulum, exactly as with neither.
    #[test]
    fn invalid_state_and_plan_are_dropped_uncounted() {
        let mut i = input(3);
        i.plan = Some(StepPlan {
            valid: false,
            t_step: 0.3,
            ..StepPlan::default()
        });
        i.measured = Some(State {
            valid: false,
            c: [0.0, 0.5, 0.1, 0.0],
            ..State::default()
        });
        let (o, what) = screen(&i);
        assert!(o.plan.is_none() && o.measured.is_none());
        assert!(!what.any());
        let new_core = || {
            MotionCore::new(
                MotionParams::default(),
                Balance::new(Params::default()).unwrap(),
                0.01,
                Robot::builtin(),
            )
        };
        let (mut a, mut b) = (new_core(), new_core());
        let bare = MotionInput {
            plan: None,
            measured: None,
            ..i
        };
        for k in 0..20 {
            let (ik, bk) = (
                MotionInput {
                    header: input(k).header,
                    ..i
                },
                MotionInput {
                    header: input(k).header,
                    ..bare
                },
            );
            let (oa, ob) = (a.step(&ik), b.step(&bk));
            assert_eq!((oa.state, oa.targets), (ob.state, ob.targets));
        }
    }

    #[test]
    fn each_non_finite_part_is_removed() {
        for x in SPECIALS {
            let mut i = input(1);
            let mut p = StepPlan {
                valid: true,
                ..StepPlan::default()
            };
            p.f[1] = x;
            i.plan = Some(p);
            i.measured = Some(State {
                valid: true,
                c: [0.0, x, 0.0, 0.0],
                ..State::default()
            });
            i.v = [0.2, x, 0.0];
            i.foot_force = [x, 12.5];
            let (o, what) = screen(&i);
            assert_eq!(
                what,
                Screened {
                    plan: true,
                    measured: true,
                    v: true,
                    foot_force: true
                }
            );
            assert!(o.plan.is_none() && o.measured.is_none());
            assert_eq!(o.v, [0.0; 3]);
            assert_eq!(o.foot_force, [0.0, 12.5]);
        }
    }

    /// The core fed NaN and ±∞ in every input for many cycles keeps
    /// producing finite joint targets, continuous with those of a clean run.
    #[test]
    fn the_core_never_outputs_a_non_finite_target() {
        let robot = Robot::builtin();
        let balance = Balance::new(Params::default()).unwrap();
        let mut clean = MotionCore::new(
            MotionParams::default(),
            balance.clone(),
            0.01,
            robot.clone(),
        );
        let mut dirty = MotionCore::new(MotionParams::default(), balance, 0.01, robot);
        for k in 0..200u64 {
            let i = input(k);
            let a = clean.step(&i);
            let mut d = i;
            if (50..60).contains(&k) {
                let x = SPECIALS[k as usize % SPECIALS.len()];
                d.v = [x; 3];
                d.foot_force = [x; 2];
                d.plan = Some(StepPlan {
                    valid: true,
                    lambda: dirty.lambda(),
                    t_step: x,
                    ..StepPlan::default()
                });
                d.measured = Some(State {
                    valid: true,
                    lambda: dirty.lambda(),
                    c: [x; 4],
                    ..State::default()
                });
            }
            let b = dirty.step(&d);
            let q = b.targets.q.to_array();
            assert!(q.iter().all(|v| v.is_finite()), "k {k}: {q:?}");
            if k < 50 {
                assert_eq!(a.targets.q.to_array(), q, "k {k}");
            }
        }
    }
}

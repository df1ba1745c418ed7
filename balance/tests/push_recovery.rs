//! Closed loop in the pendulum world, ZMP bounded to the foot and steps to
//! the reach: pushes from 16 directions at 10 phases of the step are absorbed
//! and the gait returns to the limit cycle (F and T within 1 % of nominal).

use capstep_balance::push::{directions, phases, run, Outcome, Trial};
use capstep_balance::{Law, Params};

/// Push magnitude for direction `dir` (0 forward, π/2 outward): the ellipse
/// through 0.4 m/s sagittal, 0.3 m/s outward and 0.2 m/s inward.
fn magnitude(dir: f64) -> f64 {
    let lateral = if dir.sin() >= 0.0 { 0.3 } else { 0.2 };
    1.0 / ((dir.cos() / 0.4).powi(2) + (dir.sin() / lateral).powi(2)).sqrt()
}

fn sweep(p: &Params, v: [f64; 3]) -> Vec<(f64, f64, Outcome)> {
    let mut out = Vec::new();
    for dir in directions() {
        for phase in phases() {
            let trial = Trial {
                v,
                lambda: 1,
                phase,
                dir,
                dv: magnitude(dir),
            };
            out.push((dir, phase, run(p, &trial)));
        }
    }
    out
}

#[test]
fn capstep_absorbs_pushes_from_every_direction_and_phase() {
    let p = Params::default();
    for v in [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]] {
        let results = sweep(&p, v);
        let failed: Vec<_> = results.iter().filter(|r| !r.2.absorbed()).collect();
        assert!(failed.is_empty(), "V {v:?}: not absorbed: {failed:?}");
        let worst = results.iter().filter_map(|r| r.2.steps).max().unwrap();
        assert!(worst <= 10, "V {v:?}: slowest recovery {worst} steps");
    }
}

#[test]
fn outward_pushes_are_recovered_laterally_within_one_step() {
    // Paper §IX: after a lateral push the robot returns to its nominal
    // oscillation after one (capture) step. The steps after it have the
    // nominal lateral footstep (step time and F_x follow one step later:
    // the capture step's wider stance lengthens the next step).
    let p = Params::default();
    for phase in phases() {
        for dv in [0.1, 0.2, 0.3] {
            let trial = Trial {
                v: [0.0; 3],
                lambda: 1,
                phase,
                dir: std::f64::consts::FRAC_PI_2,
                dv,
            };
            let o = run(&p, &trial);
            // 0 when the lateral ZMP alone restored the exchange speed
            assert!(
                o.lateral_steps.is_some_and(|s| s <= 1),
                "phase {phase} dv {dv}: {o:?}"
            );
            assert!(
                o.steps.is_some_and(|s| s <= 2),
                "phase {phase} dv {dv}: {o:?}"
            );
        }
    }
}

#[test]
fn literal_paper_law_loses_small_inward_pushes() {
    // The known problem: (16) moves the pivot beyond the capture point after
    // an inward push, (17) has no solution, the CoM falls over the support
    // foot. capstep absorbs the same push.
    let trial = Trial {
        v: [0.0; 3],
        lambda: 1,
        phase: 0.1,
        dir: -std::f64::consts::FRAC_PI_2,
        dv: 0.15,
    };
    let paper = Params {
        law: Law::Paper,
        ..Params::default()
    };
    assert!(run(&paper, &trial).fallen);
    assert!(run(&Params::default(), &trial).absorbed());
}

#[test]
fn a_step_after_an_inward_push_ends_by_t_max() {
    // A push towards the support foot can leave the CoM almost at rest
    // beside it, where eq. (16)'s ZMP moves it on only slowly. `t_max` counts
    // from the exchange: the lateral ZMP must end the step by then, however
    // long each cycle's own plan would wait (up to 2 s on the robot when it
    // was a horizon that receded with every cycle).
    use capstep_balance::nominal::nominal;
    use capstep_balance::pendulum_world::Tick;
    use capstep_balance::push::{pushed_world, DT};
    let p = Params::default();
    let v = [0.0; 3];
    let t_step = nominal(&p, 1.0, v).t_step;
    let mut longest: f64 = 0.0;
    for phase in phases() {
        for dv in [0.1, 0.15, 0.2, 0.25] {
            let trial = Trial {
                v,
                lambda: 1,
                phase,
                dir: -std::f64::consts::FRAC_PI_2,
                dv,
            };
            let (mut w, pushed) = pushed_world(&p, &trial).expect("walking at the push");
            assert_eq!(w.run_steps(v, 6), Tick::Walking, "phase {phase} dv {dv}");
            for s in &w.steps[pushed..] {
                longest = longest.max(s.duration);
                assert!(
                    s.duration <= p.t_max + DT,
                    "phase {phase} dv {dv}: a {:.3} s step",
                    s.duration
                );
            }
        }
    }
    // Some push did stretch its step well beyond the nominal one.
    assert!(longest > 2.0 * t_step, "longest step {longest:.3} s");
}

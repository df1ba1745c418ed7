//! The simulator's push grades (`simulator/src/evaluate.rs`) in the
//! [`PendulumWorld`]: what the ideal pendulum of this law and these
//! parameters scores on paper-fig5's pushes, the ceiling of the gait issue's
//! target 3.
//!
//! The simulator grades a push by the footsteps after it until two
//! consecutive ones are within 10 % of the last ones before it, in step
//! vector and step time ([`What::Both`]), and by the paper's criterion
//! (§IX: "returns to its nominal oscillation amplitude after one step"),
//! each stance's apex, the CoM's least lateral distance from its sole
//! ([`What::Apex`]).

use crate::params::Params;
use crate::pendulum_world::{PendulumWorld, StepRecord, Tick};
use crate::push::walking_world;

/// The simulator's grade: steps after the push (the records from `n_push`
/// on) before the first pair of consecutive steps within `tol` of the
/// reference (the mean of the last two steps of the same λ before the push);
/// `None` if never.
fn grade(recs: &[StepRecord], n_push: usize, tol: f64, what: What) -> Option<usize> {
    // The footstep of record i: from the sole it left to the one it landed on.
    let step = |i: usize| -> Option<[f64; 2]> {
        let (a, b) = (recs.get(i.checked_sub(1)?)?.foot, recs.get(i)?.foot);
        Some([b[0] - a[0], b[1] - a[1]])
    };
    let reference = |lambda: i8| -> Option<([f64; 2], f64)> {
        let idx: Vec<usize> = (1..n_push)
            .rev()
            .filter(|&i| recs[i].lambda == lambda)
            .take(2)
            .collect();
        if idx.is_empty() {
            return None;
        }
        let n = idx.len() as f64;
        let mut s = [0.0; 2];
        let mut t = 0.0;
        for &i in &idx {
            let v = step(i)?;
            s = [s[0] + v[0] / n, s[1] + v[1] / n];
            t += recs[i].duration / n;
        }
        Some((s, t))
    };
    let good = |i: usize| -> bool {
        let (Some((r, rt)), Some(s)) = (reference(recs[i].lambda), step(i)) else {
            return false;
        };
        let err = (s[0] - r[0]).hypot(s[1] - r[1]);
        let step_ok = err <= tol * r[0].hypot(r[1]);
        let time_ok = (recs[i].duration - rt).abs() <= tol * rt;
        match what {
            What::Both => step_ok && time_ok,
            What::Footstep => step_ok,
            What::Time => time_ok,
            What::Apex => unreachable!("graded by grade_apex"),
        }
    };
    (n_push..recs.len().saturating_sub(1))
        .find(|&i| good(i) && good(i + 1))
        .map(|i| i - n_push)
}

/// What the grade compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum What {
    /// Step vector and step time, as the simulator does.
    Both,
    Footstep,
    Time,
    /// The paper's criterion: each stance's apex, the CoM's least lateral
    /// distance from its sole (the simulator's `amplitude_steps_to_recover`).
    Apex,
}

/// The paper's grade: steps after the push before the first pair whose
/// stances' apexes are within `tol` of the mean of the last two before it
/// (of steps with the same λ).
fn grade_apex(recs: &[StepRecord], apex: &[f64], n_push: usize, tol: f64) -> Option<usize> {
    let reference = |lambda: i8| -> Option<f64> {
        let prior: Vec<f64> = (0..n_push)
            .rev()
            .filter(|&i| recs[i].lambda == lambda && apex[i].is_finite())
            .take(2)
            .map(|i| apex[i])
            .collect();
        (!prior.is_empty()).then(|| prior.iter().sum::<f64>() / prior.len() as f64)
    };
    let good = |i: usize| reference(recs[i].lambda).is_some_and(|r| (apex[i] - r).abs() <= tol * r);
    (n_push..recs.len().saturating_sub(1))
        .find(|&i| good(i) && good(i + 1))
        .map(|i| i - n_push)
}

/// The spot walk after four steps on its limit cycle (the grade's
/// reference), pushed by `dv` m/s in direction `dir` (0 forward, π/2
/// outward) `t` s into a right-foot step, then 12 steps; the steps completed
/// before the push, and each step's apex (its stance's least lateral
/// distance of the CoM from the sole, m; ∞ for the warm-up steps).
fn pushed(p: &Params, t: f64, dir: f64, dv: f64) -> Option<(PendulumWorld, usize, Vec<f64>)> {
    let v = [0.0; 3];
    let mut w = walking_world(p, v, 1)?;
    let mut apex = vec![f64::INFINITY; w.steps.len()];
    let mut least = f64::INFINITY;
    let mut tick = |w: &mut PendulumWorld, apex: &mut Vec<f64>| -> bool {
        let n = w.steps.len();
        if w.tick(v) == Tick::Fallen {
            return false;
        }
        if w.steps.len() > n {
            apex.push(least);
            least = f64::INFINITY;
        }
        let sole = w.steps.last().map_or([0.0; 3], |s| s.foot);
        least = least.min((w.com_world()[1] - sole[1]).abs());
        true
    };
    while w.steps.len() < 6 {
        if !tick(&mut w, &mut apex) {
            return None;
        }
    }
    let n0 = w.steps.len();
    while w.elapsed + 1e-9 < t && w.steps.len() == n0 {
        if !tick(&mut w, &mut apex) {
            return None;
        }
    }
    let l = f64::from(w.lambda);
    w.push([dv * dir.cos(), l * dv * dir.sin()]);
    let n_push = w.steps.len();
    while w.steps.len() < n_push + 12 {
        if !tick(&mut w, &mut apex) {
            return None;
        }
    }
    Some((w, n_push, apex))
}

/// The pendulum fell before the grade (or the parameters are invalid).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fell;

/// The steps to recover from a push of `dv` m/s in direction `dir` (0
/// forward, π/2 outward, −π/2 inward) `t` s into a step on the spot,
/// graded by `what` with the simulator's 10 %.
pub fn fig5_grade(
    p: &Params,
    t: f64,
    dir: f64,
    dv: f64,
    what: What,
) -> Result<Option<usize>, Fell> {
    let (w, n_push, apex) = pushed(p, t, dir, dv).ok_or(Fell)?;
    Ok(match what {
        What::Apex => grade_apex(&w.steps, &apex, n_push, 0.1),
        _ => grade(&w.steps, n_push, 0.1, what),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nominal::nominal;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn the_ideal_pendulum_takes_paper_fig5s_lateral_pushes_in_one_step_by_the_papers_criterion() {
        // paper-fig5's 3 N·s on 13.5 kg, outward and inward, at 12 phases.
        let p = Params::default();
        let t_step = nominal(&p, 1.0, [0.0; 3]).t_step;
        let (mut both_two, mut n) = (0, 0);
        for dir in [FRAC_PI_2, -FRAC_PI_2] {
            for i in 0..12 {
                let t = i as f64 / 12.0 * t_step;
                let g = |what| fig5_grade(&p, t, dir, 3.0 / 13.5, what).expect("no fall");
                // The paper's claim (§IX): the amplitude back after one step;
                // so is the footstep.
                assert!(g(What::Apex).is_some_and(|s| s <= 1), "{dir} {i}");
                assert!(g(What::Footstep).is_some_and(|s| s <= 1), "{dir} {i}");
                // The step time takes one more: the report's grade, which
                // asks both, is 2 at most phases.
                let both = g(What::Both).expect("recovered");
                assert!(both <= 2, "{dir} {i}");
                both_two += usize::from(both == 2);
                n += 1;
            }
        }
        assert!(both_two * 4 >= n * 3, "{both_two} of {n} take 2");
    }

    #[test]
    fn the_ideal_pendulum_takes_paper_fig5s_sagittal_pushes_in_one_step() {
        // 6 N·s from behind: the report's grade, at 12 phases.
        let p = Params::default();
        let t_step = nominal(&p, 1.0, [0.0; 3]).t_step;
        for i in 0..12 {
            let t = i as f64 / 12.0 * t_step;
            let g = fig5_grade(&p, t, 0.0, 6.0 / 13.5, What::Both).expect("no fall");
            assert!(g.is_some_and(|s| s <= 1), "{i}: {g:?}");
        }
    }
}

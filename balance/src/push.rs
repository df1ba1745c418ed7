//! Push-recovery trials in the [`PendulumWorld`]: a velocity change of the
//! CoM at a phase of a step, then the steps needed to return to the limit
//! cycle.

use crate::controller::Balance;
use crate::nominal::nominal;
use crate::params::Params;
use crate::pendulum_world::{nominal_start, PendulumWorld, StepRecord, Tick};

/// Control period of the trials, s.
pub const DT: f64 = 0.01;
/// Steps simulated after the push.
pub const STEPS_AFTER: usize = 30;
/// Trailing nominal steps required to call the gait recovered.
pub const TRAILING: usize = 3;
/// Relative tolerance of "back on the limit cycle".
pub const TOL: f64 = 0.01;

/// One push: at `phase` ∈ [0, 1) of the nominal step time of a step with
/// support `lambda`, a CoM velocity change of `dv` m/s in direction `dir`
/// (rad) of the support frame measured towards the outside: 0 forward,
/// π/2 outward (away from the support foot, +λ y), −π/2 inward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    pub v: [f64; 3],
    pub lambda: i8,
    pub phase: f64,
    pub dir: f64,
    pub dv: f64,
}

/// How a trial went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outcome {
    pub fallen: bool,
    /// Steps from the pushed one (included) until every later step has F and
    /// T within 1 % of nominal; `None` if not recovered within the trial.
    pub steps: Option<usize>,
    /// Same, for the lateral footstep F_y only.
    pub lateral_steps: Option<usize>,
}

impl Outcome {
    pub fn absorbed(&self) -> bool {
        !self.fallen && self.steps.is_some()
    }
}

/// Whether a step is on the limit cycle of V, within `TOL`.
pub fn is_nominal(p: &Params, v: [f64; 3], r: &StepRecord, lateral_only: bool) -> bool {
    let n = nominal(p, f64::from(r.lambda), v);
    let f_nom = [n.s[0], n.s[2]];
    let scale = f_nom[0].hypot(f_nom[1]);
    let fy_ok = (r.f[1] - f_nom[1]).abs() <= TOL * f_nom[1].abs();
    if lateral_only {
        return fy_ok;
    }
    fy_ok
        && (r.f[0] - f_nom[0]).abs() <= TOL * scale
        && (r.duration - n.t_step).abs() <= TOL * n.t_step
}

/// Steps until all later records are nominal (with at least `TRAILING` of them).
fn steps_to_recover(p: &Params, v: [f64; 3], recs: &[StepRecord], lateral: bool) -> Option<usize> {
    let first_bad_from_end = recs.iter().rposition(|r| !is_nominal(p, v, r, lateral));
    let j = first_bad_from_end.map_or(0, |i| i + 1);
    (recs.len() - j >= TRAILING).then_some(j)
}

/// A world walking at V on its limit cycle, just after an exchange onto
/// support `lambda`, with two warm-up steps done.
pub fn walking_world(p: &Params, v: [f64; 3], lambda: i8) -> Option<PendulumWorld> {
    let balance = Balance::new(*p).ok()?;
    let mut w = PendulumWorld::new(balance, DT, lambda, nominal_start(p, lambda, v));
    (w.run_steps(v, 2) == Tick::Walking).then_some(w)
}

/// The walking world of `trial` just after its push, and the number of
/// steps completed before it; None when it fell first (or the parameters are
/// invalid).
pub fn pushed_world(p: &Params, trial: &Trial) -> Option<(PendulumWorld, usize)> {
    let mut w = walking_world(p, trial.v, trial.lambda)?;
    let t_push = trial.phase * nominal(p, f64::from(trial.lambda), trial.v).t_step;
    let n0 = w.steps.len();
    while w.elapsed + 1e-9 < t_push && w.steps.len() == n0 {
        if w.tick(trial.v) == Tick::Fallen {
            return None;
        }
    }
    let l = f64::from(w.lambda);
    w.push([trial.dv * trial.dir.cos(), l * trial.dv * trial.dir.sin()]);
    let n_push = w.steps.len();
    Some((w, n_push))
}

/// Runs one trial. Invalid parameters count as a fall.
pub fn run(p: &Params, trial: &Trial) -> Outcome {
    let fallen = Outcome {
        fallen: true,
        steps: None,
        lateral_steps: None,
    };
    let Some((mut w, n_push)) = pushed_world(p, trial) else {
        return fallen;
    };
    if w.run_steps(trial.v, STEPS_AFTER) == Tick::Fallen {
        return fallen;
    }
    let recs = &w.steps[n_push..];
    Outcome {
        fallen: false,
        steps: steps_to_recover(p, trial.v, recs, false),
        lateral_steps: steps_to_recover(p, trial.v, recs, true),
    }
}

/// Largest Δv (m/s) absorbed in direction `dir` at `phase`, by bisection to
/// `resolution` on [0, cap].
pub fn largest_absorbed(p: &Params, base: Trial, cap: f64, resolution: f64) -> f64 {
    largest(
        |dv| run(p, &Trial { dv, ..base }).absorbed(),
        cap,
        resolution,
    )
}

/// Largest x on [0, `cap`] with `ok(x)`, by bisection to `resolution`
/// (`ok` taken as monotone: true below some x, false above).
pub fn largest(ok: impl Fn(f64) -> bool, cap: f64, resolution: f64) -> f64 {
    if ok(cap) {
        return cap;
    }
    let (mut lo, mut hi) = (0.0, cap);
    while hi - lo > resolution {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The 16 push directions, rad (0 forward, π/2 outward).
pub fn directions() -> [f64; 16] {
    std::array::from_fn(|i| i as f64 * std::f64::consts::PI / 8.0)
}

/// The 10 push phases, fractions of the nominal step time.
pub fn phases() -> [f64; 10] {
    std::array::from_fn(|i| i as f64 / 10.0)
}

//! The balance controller: one cycle of paper §VII, `Balance::step`.
//!
//! Input and output are in S, the frame of the current support foot
//! (x forward along the foot, y left, origin at the sole centre).

use capstep_model::lip;

use crate::lateral::{self, Mirrored};
use crate::nominal::{nominal, Nominal};
use crate::params::{Law, ParamError, Params};
use crate::{sagittal, turn};

/// What the balance controller sees in one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceInput {
    /// CoM state c = (c_x, ċ_x, c_y, ċ_y) relative to the support foot, in S,
    /// m and m/s.
    pub c: [f64; 4],
    /// Support sign λ (±1): the sign of s_y, eq. (10); −1 left-foot support.
    pub lambda: i8,
    /// Velocity command V = (V_x, V_y, V_θ) in the robot's heading frame,
    /// m/s, m/s, rad/s. The heading frame is taken as S: while turning, S
    /// leads the smoothly turning heading by θ/4 on one step and lags it by
    /// θ/4 on the next (θ the opening of `turn.rs`), zero on average, where
    /// the mean of the two feet's headings would lag it on both steps.
    pub v: [f64; 3],
    /// Time since the last support exchange, s, when known. Enables the
    /// minimum-step-time bound, and counts capstep's `t_max` from the
    /// exchange.
    pub elapsed: Option<f64>,
}

/// The step parameters of one cycle, in S.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceOutput {
    /// λ the plan is for.
    pub lambda: i8,
    /// V after the velocity limits.
    pub v: [f64; 3],
    /// Nominal support-exchange state s = (s_x, ṡ_x, s_y, ṡ_y), eqs. (10)–(13).
    pub s: [f64; 4],
    /// ZMP offset z = (z_x, z_y) from the support foot centre, eqs. (16), (22), m.
    pub z: [f64; 2],
    /// Whether z_x, z_y lies on one of its bounds `zmp_x`, `zmp_y`: the
    /// balance layer spent all the ZMP the foot allows.
    pub z_at_bound: [bool; 2],
    /// First time the CoM reaches the support-exchange location s_y moving
    /// away from the support foot, eq. (17), s; `None` when it never does.
    pub t: Option<f64>,
    /// The step time used for F and z_x, s: `t`, else a fallback (0 when the
    /// CoM is already beyond s_y, the nominal step time otherwise), and at
    /// least the remaining minimum step time.
    pub t_used: f64,
    /// Next footstep F = (F_x, F_y) relative to the CoM at `t_used`, eqs. (21),
    /// (24), bounded to the reach, m.
    pub f: [f64; 2],
    /// Heading of the next footstep relative to the support foot, rad.
    pub f_theta: f64,
    /// Half step time τ, eq. (15), s.
    pub tau: f64,
    /// Nominal step duration, s.
    pub t_step: f64,
    /// False when the input was invalid and this is the last valid plan (or
    /// the standing-still plan) held.
    pub valid: bool,
}

impl BalanceOutput {
    /// True when every number is finite.
    pub fn is_finite(&self) -> bool {
        self.v
            .iter()
            .chain(&self.s)
            .chain(&self.z)
            .chain(&self.f)
            .chain([&self.t_used, &self.f_theta, &self.tau, &self.t_step])
            .all(|x| x.is_finite())
            && self.t.is_none_or(f64::is_finite)
    }
}

/// A nominal and the (λ, V) it was computed for.
type CachedNominal = (f64, [f64; 3], Nominal);

/// The balance controller: parameters, the last valid plan, and the
/// duration of the previous step (for the turning rate, see `turn.rs`).
#[derive(Debug, Clone)]
pub struct Balance {
    params: Params,
    last: Option<BalanceOutput>,
    /// Predicted end (elapsed + T) of the step of the last valid input, s.
    last_end: Option<f64>,
    /// Duration of the previous step, s, once a support exchange was seen.
    prev_duration: Option<f64>,
    /// The nominals of the last two (λ, V): they depend on nothing else.
    nominal_cache: [Option<CachedNominal>; 2],
}

impl Balance {
    /// A controller with validated parameters.
    pub fn new(params: Params) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            last: None,
            last_end: None,
            prev_duration: None,
            nominal_cache: [None; 2],
        })
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// One control cycle. Never panics; every output is finite. Invalid input
    /// (non-finite numbers, λ ∉ {−1, 1}, negative elapsed time) holds the last
    /// valid plan with `valid = false`.
    pub fn step(&mut self, input: BalanceInput) -> BalanceOutput {
        if let Some(last) = &self.last {
            if last.lambda != input.lambda {
                self.prev_duration = self.last_end;
            }
        }
        let cache = &mut self.nominal_cache;
        let mut nominal_of = |p: &Params, l: f64, v: [f64; 3]| {
            for (cl, cv, n) in cache.iter().flatten() {
                if *cl == l && *cv == v {
                    return *n;
                }
            }
            let n = nominal(p, l, v);
            cache.swap(0, 1);
            cache[0] = Some((l, v, n));
            n
        };
        match cycle_core(&self.params, &input, self.prev_duration, &mut nominal_of) {
            Some(out) => {
                self.last = Some(out);
                self.last_end = input.elapsed.map(|e| e + out.t_used);
                out
            }
            None => {
                let held = self
                    .last
                    .unwrap_or_else(|| standing(&self.params, input.lambda));
                BalanceOutput {
                    valid: false,
                    ..held
                }
            }
        }
    }
}

/// The plan for standing still (V = 0, z = 0, nominal step), for when no
/// valid input was ever seen.
fn standing(p: &Params, lambda: i8) -> BalanceOutput {
    let l = if lambda == 1 { 1.0 } else { -1.0 };
    let n = nominal(p, l, [0.0; 3]);
    BalanceOutput {
        lambda: l as i8,
        v: [0.0; 3],
        s: n.s,
        z: [0.0; 2],
        z_at_bound: [false; 2],
        t: None,
        t_used: n.t_step,
        f: [n.s[0], n.s[2]],
        f_theta: 0.0,
        tau: n.tau,
        t_step: n.t_step,
        valid: false,
    }
}

/// `x` bounded to [lo, hi]; unlike `f64::clamp` it never panics (bounds from
/// an overflowed state may be NaN; the result is then rejected as
/// non-finite).
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

/// V bounded to the configured limits.
pub fn bound_velocity(p: &Params, v: [f64; 3]) -> [f64; 3] {
    [
        v[0].clamp(-p.vx_max, p.vx_max),
        v[1].clamp(-p.vy_max, p.vy_max),
        v[2].clamp(-p.vtheta_max, p.vtheta_max),
    ]
}

/// One cycle of the control law, pure. `None` for invalid input or if a
/// number overflowed.
pub fn cycle(p: &Params, input: &BalanceInput) -> Option<BalanceOutput> {
    cycle_with(p, input, None)
}

/// [`cycle`], given the duration of the previous step (s), when known.
pub fn cycle_with(
    p: &Params,
    input: &BalanceInput,
    prev_duration: Option<f64>,
) -> Option<BalanceOutput> {
    cycle_core(p, input, prev_duration, &mut nominal)
}

fn cycle_core(
    p: &Params,
    input: &BalanceInput,
    prev_duration: Option<f64>,
    nominal_of: &mut dyn FnMut(&Params, f64, [f64; 3]) -> Nominal,
) -> Option<BalanceOutput> {
    let finite = input.c.iter().chain(&input.v).all(|x| x.is_finite());
    let elapsed_ok = input.elapsed.is_none_or(|e| e.is_finite() && e >= 0.0);
    if !finite || !elapsed_ok || !(input.lambda == 1 || input.lambda == -1) {
        return None;
    }
    let l = f64::from(input.lambda);
    let v = bound_velocity(p, input.v);
    let n: Nominal = nominal_of(p, l, v);
    let s = n.s;
    let [cx, cxd, cy, cyd] = input.c;

    // Lateral ZMP (16) and step time (17) in the mirrored frame.
    let m = Mirrored {
        y: l * cy,
        yd: l * cyd,
        s: l * s[2],
        sd: l * s[3],
    };
    // capstep: the step must come before the sagittal capture step leaves
    // the reach.
    let t_reach = match p.law {
        Law::Capstep => sagittal::reach_time(p, cx, cxd, s, n.t_step),
        Law::Paper => None,
    };
    // capstep: the step ends by t_max after the exchange that began it (a
    // deadline, not a horizon that recedes with every cycle).
    let horizon = p.t_max - input.elapsed.unwrap_or(0.0);
    let lat = lateral::plan(p, &m, t_reach.map_or(horizon, |t| t.min(horizon)));
    let zy = l * lat.z;

    // Step time used: T, a fallback, and the minimum step time.
    let fallback = if m.y >= m.s {
        0.0
    } else {
        n.t_step - input.elapsed.unwrap_or(0.0)
    };
    let mut t_used = lat.t.unwrap_or(fallback).max(0.0);
    if let Some(tr) = t_reach {
        // capstep: step early, when the CoM then moves away from the
        // support foot (the lateral step (21) holds for any such state).
        let (_, yd) = lip::propagate(p.c, m.y - lat.z, m.yd, tr);
        if tr < t_used && yd > 0.0 {
            t_used = tr;
        }
    }
    if let Some(e) = input.elapsed {
        t_used = t_used.max(p.t_min - e);
    }

    // Lateral step (20), (21) from c' = c − z_y, bounded to the separation.
    let (yt, yt_dot) = lip::propagate(p.c, cy - zy, cyd, t_used);
    let cy_t = zy + yt;
    // capstep: a CoM that falls over the support foot (its capture point
    // beyond the outer edge, where no pivot turns it back) runs away from the
    // next foot too, which must land on the other side; that foot goes down
    // as close as the separation allows, its pivot nearest the capture point
    // (`capturability`), and the step after it catches the CoM. Else (21).
    let falls_over = p.law == Law::Capstep && lip::capture_point(p.c, m.y, m.yd) < p.zmp_y[0];
    let fy = if falls_over {
        l * p.step_y[0] - cy_t
    } else {
        l * (yt_dot * yt_dot / (p.c * p.c) + p.alpha * p.alpha).sqrt()
    };
    let fy = l * clamp(l * fy, p.step_y[0] - l * cy_t, p.step_y[1] - l * cy_t);

    // Sagittal ZMP (22) and step (23), (24) from c'' = c' − z_x.
    let zx = sagittal::zmp(p, cx, cxd, s, t_used);
    let (_, xt_dot) = lip::propagate(p.c, cx - zx, cxd, t_used);
    let fx = sagittal::step(p, xt_dot, s, n.tau, n.t_step).clamp(p.step_x[0], p.step_x[1]);

    // The two steps the next footstep's heading change spans.
    let pair = match (prev_duration, input.elapsed) {
        (Some(prev), Some(e)) if prev.is_finite() => prev + e + t_used,
        _ => 2.0 * n.t_step,
    };
    let out = BalanceOutput {
        lambda: input.lambda,
        v,
        s,
        z: [zx + 0.0, zy + 0.0], // + 0.0: no negative zero
        z_at_bound: [p.zmp_x.contains(&zx), p.zmp_y.contains(&lat.z)],
        t: lat.t,
        t_used,
        f: [fx, fy],
        f_theta: turn::footstep_heading(p, l, v[2], pair),
        tau: n.tau,
        t_step: n.t_step,
        valid: true,
    };
    out.is_finite().then_some(out)
}

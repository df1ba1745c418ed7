//! How closely the robot walks its plan: the run report's `gait` section.
//! Pure, fed one cycle at a time, like [`crate::evaluate`].
//!
//! Per segment of constant command, after its first `settle` seconds and
//! outside the recovery from a push (from the push until the footstep that
//! completes its recovery, or `recover_window` when it is not recovered) and
//! before a fall:
//! - the ZMP offset the balance layer spent: mean |z| and the share of cycles
//!   with z on a bound of the foot (`StepPlan::z_at_bound`);
//! - the touch-down error: the ground-truth touch-down of each new support
//!   foot minus the exchange the motion layer planned one cycle before it
//!   switched (its time then plus `MotionState::t_remaining`);
//! - early contacts: exchanges more than one cycle before the plan;
//! - the step-to-step spread of the ground-truth step time and lateral step;
//! - how far the ground's CoP is from the plan's z in single support on the
//!   plan's support foot: the paper's motion layer assumes "the resulting ZMP
//!   will be near the desired ZMP" (§VIII); this measures it.

use capstep_interfaces::messages::{GroundTruth, MotionState, StepPlan, LAMBDA_LEFT_SUPPORT};
use capstep_model::angle::yaw as yaw_of;
use serde::{Deserialize, Serialize};

use crate::evaluate::{Evaluation, Footstep};
use crate::record::Record;
use crate::report::nearest_rank;

/// Which cycles count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitConfig {
    /// Seconds skipped at the start of each segment.
    pub settle: f64,
    /// A push not recovered excludes this long after it, s.
    pub recover_window: f64,
    /// A touch-down belongs to the exchange planned within this of it, s.
    pub match_window: f64,
}

impl Default for GaitConfig {
    fn default() -> Self {
        Self {
            settle: 1.0,
            recover_window: crate::evaluate::EvalConfig::default().recover_window,
            match_window: 0.15,
        }
    }
}

/// Median and 95th percentile, nearest rank.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub p50: f64,
    pub p95: f64,
}

/// Mean and standard deviation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub mean: f64,
    pub std: f64,
}

/// The gait of one segment of constant command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaitSegment {
    pub from: f64,
    pub to: f64,
    pub commanded: [f64; 3],
    /// Control cycles counted.
    pub cycles: usize,
    /// Mean |z| (x, y), m.
    pub zmp_abs_mean: [f64; 2],
    /// Share of the cycles with z (x, y) on a bound, 1.
    pub zmp_at_bound: [f64; 2],
    /// Support exchanges counted.
    pub exchanges: usize,
    /// Ground-truth touch-down minus planned exchange, ms: the median, and
    /// the 95th percentile of its magnitude.
    pub touchdown_error_ms: Option<Percentiles>,
    /// Exchanges more than one cycle before the plan.
    pub early_contacts: usize,
    /// Ground-truth step time (touch-down to touch-down), s: the mean, and
    /// the standard deviation about each foot's own mean (the limit cycle of
    /// a sideways or turning walk has two steps, an inner and an outer one).
    pub step_time: Option<Spread>,
    /// Standard deviation of the lateral step |F_y| taken (ground truth)
    /// about each foot's own mean, m.
    pub step_y_std: Option<f64>,
    /// The ground-truth CoP minus the plan's z in single support, in the
    /// support sole's heading frame; `None` without such cycles (e.g. in a
    /// report written before this field, `#[serde(default)]`).
    #[serde(default)]
    pub cop_minus_z: Option<CopError>,
}

/// The CoP's offset from the plan's z, m: x along the sole's heading, y
/// towards the CoM's side of the sole (positive: between z and the CoM, so
/// less lever than the plan's pendulum has).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CopError {
    pub mean: [f64; 2],
    pub rms: [f64; 2],
    /// Cycles counted.
    pub cycles: usize,
}

/// One cycle as the gait sees it.
#[derive(Debug, Clone, Copy)]
struct Cycle {
    t: f64,
    v: [f64; 3],
    z: Option<([f64; 2], [bool; 2])>,
    /// CoP − z (see [`CopError`]), in single support on the plan's foot.
    cop_err: Option<[f64; 2]>,
}

/// A support exchange of the motion layer.
#[derive(Debug, Clone, Copy)]
struct Exchange {
    t: f64,
    /// The exchange time planned one cycle before, s.
    planned: f64,
    early: bool,
    /// The new support foot: 0 left, 1 right.
    foot: usize,
}

/// Collects the cycles; [`GaitEvaluator::finish`] grades them.
#[derive(Debug, Clone, Default)]
pub struct GaitEvaluator {
    cfg: GaitConfig,
    /// One per control cycle: a [`Record`], which a push never copies.
    cycles: Record<Cycle>,
    exchanges: Vec<Exchange>,
    last_motion: Option<MotionState>,
    period: f64,
}

impl GaitEvaluator {
    pub fn new(cfg: GaitConfig) -> Self {
        Self {
            cfg,
            ..Self::default()
        }
    }

    /// Cycle `t` (s) under command `v`, with the ground truth, and the
    /// balance layer's plan and the motion layer's state of that cycle when
    /// they arrived.
    pub fn observe(
        &mut self,
        t: f64,
        v: [f64; 3],
        truth: &GroundTruth,
        plan: Option<&StepPlan>,
        motion: Option<&MotionState>,
    ) {
        let plan = plan.filter(|p| p.valid);
        let z = plan.map(|p| (p.z, p.z_at_bound));
        let cop_err = plan.and_then(|p| cop_minus_z(truth, p));
        self.cycles.push(Cycle { t, v, z, cop_err });
        let Some(m) = motion else { return };
        if let Some(prev) = self.last_motion {
            let dt = t - prev.header.t;
            if dt > 0.0 {
                self.period = dt;
            }
            if m.lambda != prev.lambda {
                // The time left to T by this cycle's plan for the old support
                // leg (re-planned every cycle), else by the motion's last.
                let left = plan
                    .filter(|p| p.valid && p.t_valid && p.lambda == prev.lambda)
                    .map_or(prev.t_remaining, |p| p.t_step);
                self.exchanges.push(Exchange {
                    t,
                    planned: t + left,
                    early: left > self.period + 1e-9,
                    foot: if m.lambda == LAMBDA_LEFT_SUPPORT {
                        0
                    } else {
                        1
                    },
                });
            }
        }
        self.last_motion = Some(*m);
    }

    /// The gait per command segment, given the run's grade (footsteps,
    /// pushes) and the time it fell, if it did.
    pub fn finish(&self, eval: &Evaluation, fell_at: Option<f64>) -> Vec<GaitSegment> {
        let disturbed = |t: f64| {
            fell_at.is_some_and(|f| t >= f - self.cfg.settle)
                || eval.pushes.iter().any(|p| {
                    let end = p.recovered_at.unwrap_or(p.at + self.cfg.recover_window);
                    t >= p.at && t <= end
                })
        };
        let all = self.cycles.to_vec();
        let mut out = Vec::new();
        let mut start = 0;
        while start < all.len() {
            let v = all[start].v;
            let end = all[start..]
                .iter()
                .position(|c| c.v != v)
                .map_or(all.len(), |n| start + n);
            let (from, to) = (all[start].t, all[end - 1].t);
            let counts = |t: f64| t >= from + self.cfg.settle && t <= to && !disturbed(t);
            let cycles: Vec<&Cycle> = all[start..end].iter().filter(|c| counts(c.t)).collect();
            out.push(self.segment(eval, [from, to], v, &cycles, &counts));
            start = end;
        }
        out
    }

    fn segment(
        &self,
        eval: &Evaluation,
        [from, to]: [f64; 2],
        commanded: [f64; 3],
        cycles: &[&Cycle],
        counts: &dyn Fn(f64) -> bool,
    ) -> GaitSegment {
        let mut abs = [0.0; 2];
        let mut bound = [0.0; 2];
        let mut n = 0.0;
        for (z, at) in cycles.iter().filter_map(|c| c.z) {
            for a in 0..2 {
                abs[a] += z[a].abs();
                bound[a] += f64::from(u8::from(at[a]));
            }
            n += 1.0;
        }
        let mean = |x: [f64; 2]| if n > 0.0 { x.map(|s| s / n) } else { [0.0; 2] };
        let errs: Vec<[f64; 2]> = cycles.iter().filter_map(|c| c.cop_err).collect();
        let m = errs.len() as f64;
        let cop_minus_z = (!errs.is_empty()).then(|| CopError {
            mean: [0, 1].map(|a| errs.iter().map(|e| e[a]).sum::<f64>() / m),
            rms: [0, 1].map(|a| (errs.iter().map(|e| e[a] * e[a]).sum::<f64>() / m).sqrt()),
            cycles: errs.len(),
        });
        let exchanges: Vec<&Exchange> = self.exchanges.iter().filter(|e| counts(e.t)).collect();
        let errors: Vec<f64> = exchanges
            .iter()
            .filter_map(|e| nearest_touchdown(&eval.footsteps, e, self.cfg.match_window))
            .map(|td| td * 1e3)
            .collect();
        let steps: Vec<&Footstep> = eval.footsteps.iter().filter(|s| counts(s.t)).collect();
        let times: Vec<(usize, f64)> = steps
            .iter()
            .filter_map(|s| s.step_time.map(|t| (s.foot, t)))
            .collect();
        let widths: Vec<(usize, f64)> = steps.iter().map(|s| (s.foot, s.step[1].abs())).collect();
        GaitSegment {
            from,
            to,
            commanded,
            cycles: cycles.len(),
            zmp_abs_mean: mean(abs),
            zmp_at_bound: mean(bound),
            exchanges: exchanges.len(),
            touchdown_error_ms: (!errors.is_empty()).then(|| Percentiles {
                p50: nearest_rank(&errors, 0.5),
                p95: nearest_rank(&errors.iter().map(|e| e.abs()).collect::<Vec<_>>(), 0.95),
            }),
            early_contacts: exchanges.iter().filter(|e| e.early).count(),
            step_time: spread(&times),
            step_y_std: spread(&widths).map(|s| s.std),
            cop_minus_z,
        }
    }
}

/// The ground-truth CoP minus the plan's z (see [`CopError`]), when only the
/// plan's support sole touches the ground.
fn cop_minus_z(g: &GroundTruth, p: &StepPlan) -> Option<[f64; 2]> {
    let foot = if p.lambda == LAMBDA_LEFT_SUPPORT {
        0
    } else {
        1
    };
    if !g.contact[foot] || g.contact[1 - foot] {
        return None;
    }
    let (s, c) = yaw_of(&g.foot_quat[foot]).sin_cos();
    let f = g.foot_pos[foot];
    // In the sole's heading frame: R(−yaw) (p − f).
    let local = |p: [f64; 3]| {
        let (dx, dy) = (p[0] - f[0], p[1] - f[1]);
        [c * dx + s * dy, -s * dx + c * dy]
    };
    let (cop, com) = (local(g.cop), local(g.com));
    let inward = if com[1] >= 0.0 { 1.0 } else { -1.0 };
    Some([cop[0] - p.z[0], inward * (cop[1] - p.z[1])])
}

/// The touch-down of the exchange's new support foot nearest its plan, minus
/// the plan, s.
fn nearest_touchdown(steps: &[Footstep], e: &Exchange, window: f64) -> Option<f64> {
    steps
        .iter()
        .filter(|s| s.foot == e.foot)
        .map(|s| s.t - e.planned)
        .filter(|d| d.abs() <= window)
        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
}

/// The mean of the values of `x` (foot, value), and their standard
/// deviation about the mean of their own foot.
fn spread(x: &[(usize, f64)]) -> Option<Spread> {
    if x.is_empty() {
        return None;
    }
    let mean_of = |foot: Option<usize>| {
        let v: Vec<f64> = x
            .iter()
            .filter(|(f, _)| foot.is_none_or(|foot| *f == foot))
            .map(|(_, v)| *v)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let feet = [mean_of(Some(0)), mean_of(Some(1))];
    let var = x.iter().map(|(f, v)| (v - feet[*f]).powi(2)).sum::<f64>() / x.len() as f64;
    Some(Spread {
        mean: mean_of(None),
        std: var.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::PushOutcome;
    use capstep_interfaces::messages::Header;

    fn motion(t: f64, lambda: i8, t_remaining: f64) -> MotionState {
        MotionState {
            header: Header {
                k: (t * 200.0).round() as u64,
                t,
                stamp_ns: 0,
            },
            lambda,
            t_remaining,
            ..MotionState::default()
        }
    }

    fn plan(z: [f64; 2], at: [bool; 2], lambda: i8, t_step: f64) -> StepPlan {
        StepPlan {
            lambda,
            z,
            z_at_bound: at,
            t_step,
            t_valid: true,
            valid: true,
            ..StepPlan::default()
        }
    }

    /// A walk on the spot with 0.3 s steps: the motion plans each exchange
    /// 0.3 s after the last; the ground-truth foot lands `late` s after it
    /// (every 4th step also `jitter` s more), and every 5th exchange comes
    /// two cycles early.
    fn walk(late: f64, jitter: f64) -> (GaitEvaluator, Evaluation) {
        let dt = 0.005;
        let mut g = GaitEvaluator::new(GaitConfig::default());
        let mut footsteps = Vec::new();
        let mut next = 0.3;
        let mut lambda = LAMBDA_LEFT_SUPPORT;
        let mut n = 0;
        for k in 0..2000u64 {
            let t = k as f64 * dt;
            let early = n % 5 == 4;
            let switch_at = if early { next - 2.0 * dt } else { next };
            // The balance layer's plan of this cycle, for the support leg
            // the cycle began on.
            let (plan_lambda, plan_t) = (lambda, next - t);
            if t >= switch_at - 1e-9 {
                lambda = -lambda;
                let foot = if lambda == LAMBDA_LEFT_SUPPORT { 0 } else { 1 };
                let j = if n % 4 == 3 { jitter } else { 0.0 };
                let td = next + late + j;
                footsteps.push(Footstep {
                    t: td,
                    foot,
                    step: [0.0, if foot == 0 { 0.18 } else { -0.18 }],
                    step_time: Some(0.3 + j),
                    apex: None,
                });
                next += 0.3;
                n += 1;
            }
            let z = if k % 10 == 0 {
                [0.07, 0.0]
            } else {
                [0.01, -0.005]
            };
            let at = [k % 10 == 0, false];
            let p = plan(z, at, plan_lambda, plan_t.max(0.0));
            g.observe(
                t,
                [0.0; 3],
                &GroundTruth::default(),
                Some(&p),
                Some(&motion(t, lambda, next - t - dt)),
            );
        }
        let eval = Evaluation {
            steps: footsteps.len(),
            velocity: vec![],
            pushes: vec![],
            footsteps,
            flights: vec![],
        };
        (g, eval)
    }

    #[test]
    fn a_walk_on_plan_has_zero_touchdown_error_and_the_zmp_it_spent() {
        let (g, eval) = walk(0.0, 0.0);
        let seg = &g.finish(&eval, None)[0];
        // 10 s, the first second skipped.
        assert_eq!(seg.cycles, 1800);
        assert!((seg.zmp_abs_mean[0] - (0.1 * 0.07 + 0.9 * 0.01)).abs() < 1e-12);
        assert!((seg.zmp_abs_mean[1] - 0.9 * 0.005).abs() < 1e-12);
        assert_eq!(seg.zmp_at_bound, [0.1, 0.0]);
        let td = seg.touchdown_error_ms.unwrap();
        assert!(td.p50.abs() < 1e-9 && td.p95.abs() < 1e-9, "{td:?}");
        // Every fifth exchange was two cycles early.
        assert_eq!(seg.early_contacts * 5, seg.exchanges);
        let st = seg.step_time.unwrap();
        assert!((st.mean - 0.3).abs() < 1e-12 && st.std < 1e-12);
        assert!(seg.step_y_std.unwrap() < 1e-12);
    }

    #[test]
    fn late_touchdowns_and_irregular_steps_are_measured() {
        let (g, eval) = walk(0.004, 0.02);
        let seg = &g.finish(&eval, None)[0];
        let td = seg.touchdown_error_ms.unwrap();
        assert!((td.p50 - 4.0).abs() < 1e-6, "{td:?}");
        // A quarter of the steps land 24 ms late.
        assert!((td.p95 - 24.0).abs() < 1e-6, "{td:?}");
        // Every 4th step is the same foot's: that foot's times are 0.3 and
        // 0.32 in 1:1 (±0.01 about its mean), the other's all 0.3, so the
        // std about each foot's mean is 0.01 · √(1/2).
        let st = seg.step_time.unwrap();
        assert!((st.std - 0.01 * 0.5f64.sqrt()).abs() < 1e-3, "{st:?}");
    }

    #[test]
    fn a_two_step_limit_cycle_has_no_spread() {
        // Walking sideways: the left foot steps 0.22 m out, the right 0.14 m
        // in, every cycle alike.
        let x: Vec<(usize, f64)> = (0..20).map(|i| (i % 2, [0.22, 0.14][i % 2])).collect();
        let s = spread(&x).unwrap();
        assert!((s.mean - 0.18).abs() < 1e-12 && s.std < 1e-12, "{s:?}");
        let y: Vec<(usize, f64)> = (0..20)
            .map(|i| (i % 2, 0.18 + 0.001 * (i % 4) as f64))
            .collect();
        assert!((spread(&y).unwrap().std - 0.001).abs() < 1e-12);
    }

    #[test]
    fn the_cop_error_is_taken_in_the_support_soles_heading_frame_towards_the_com() {
        // The left sole at (1, 2) turned 90°: its heading is +y of W, its
        // left (+y of the sole) is −x of W. The CoM is 0.08 m to the sole's
        // right (+x of W); the CoP 0.02 m ahead and 0.01 m to the right.
        let (s, c) = (std::f64::consts::FRAC_PI_4).sin_cos();
        let mut g = GroundTruth {
            contact: [true, false],
            com: [1.08, 2.0, 0.55],
            cop: [1.01, 2.02, 0.0],
            ..GroundTruth::default()
        };
        g.foot_pos[0] = [1.0, 2.0, 0.0];
        g.foot_quat[0] = [c, 0.0, 0.0, s];
        let p = plan([0.005, -0.004], [false; 2], LAMBDA_LEFT_SUPPORT, 0.2);
        let e = cop_minus_z(&g, &p).unwrap();
        // Ahead: 0.02 − 0.005. Sideways, in the sole frame the CoP is at
        // y = −0.01 and the CoM at −0.08 (so inwards is −y): −(−0.01 + 0.004).
        assert!((e[0] - 0.015).abs() < 1e-12, "{e:?}");
        assert!((e[1] - 0.006).abs() < 1e-12, "{e:?}");
        // Not counted in double support, nor on the other foot.
        g.contact = [true, true];
        assert_eq!(cop_minus_z(&g, &p), None);
        g.contact = [false, true];
        assert_eq!(cop_minus_z(&g, &p), None);
        // Per segment: the mean and the rms of what was counted.
        g.contact = [true, false];
        let mut ev = GaitEvaluator::new(GaitConfig::default());
        for k in 0..400 {
            let t = k as f64 * 0.005;
            g.cop[0] = if k % 2 == 0 { 1.01 } else { 1.03 };
            ev.observe(t, [0.0; 3], &g, Some(&p), None);
        }
        let eval = Evaluation {
            steps: 0,
            velocity: vec![],
            pushes: vec![],
            footsteps: vec![],
            flights: vec![],
        };
        let seg = &ev.finish(&eval, None)[0];
        let ce = seg.cop_minus_z.unwrap();
        assert_eq!(ce.cycles, 200);
        // The CoP alternates 0.01 and 0.03 m to the sole's right, towards
        // the CoM: y errors 0.006 and 0.026.
        assert!((ce.mean[0] - 0.015).abs() < 1e-12, "{ce:?}");
        assert!((ce.mean[1] - 0.016).abs() < 1e-12, "{ce:?}");
        let rms_y = ((0.006f64.powi(2) + 0.026f64.powi(2)) / 2.0).sqrt();
        assert!((ce.rms[1] - rms_y).abs() < 1e-12, "{ce:?}");
    }

    #[test]
    fn push_recoveries_and_a_fall_are_left_out() {
        let (g, mut eval) = walk(0.0, 0.0);
        eval.pushes = vec![
            PushOutcome {
                at: 3.0,
                impulse: [0.0; 3],
                recovered: true,
                steps_to_recover: Some(2),
                recovered_at: Some(4.0),
                amplitude_steps_to_recover: Some(1),
            },
            PushOutcome {
                at: 6.0,
                impulse: [0.0; 3],
                recovered: false,
                steps_to_recover: None,
                recovered_at: None,
                amplitude_steps_to_recover: None,
            },
        ];
        // Counted: [1, 3), (4, 6) and nothing from the fall at 9.5 less 1 s.
        let seg = &g.finish(&eval, Some(9.5))[0];
        assert_eq!(seg.cycles, 400 + 399);
    }
}

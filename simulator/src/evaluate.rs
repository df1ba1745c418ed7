//! Run evaluation from ground truth only: footsteps, velocity tracking and
//! push recovery. Pure: fed one cycle at a time (GroundTruth, Command, Push),
//! so the simulator, tests and replay all grade a run the same way.
//!
//! - A **footstep** is a foot touching down (a normal force under its sole,
//!   after at least `min_air` cycles in the air and a rise of `min_lift`).
//!   Its vector is the landing sole's position relative to the other sole,
//!   in that sole's heading frame; its step time is the time since the
//!   previous touch-down.
//! - A **velocity segment** starts whenever the commanded V changes. Its
//!   achieved velocity is the mean CoM velocity in the trunk's heading frame
//!   and the mean heading rate, skipping the segment's first `settle` seconds.
//! - A push is **recovered** when the robot does not fall and, within
//!   `recover_window` s, two consecutive footsteps are each within 10 % of the
//!   undisturbed walk (the mean of the last steps before the push of the same
//!   foot: footstep vector within 10 % of its length, step time within 10 %).
//!   `steps_to_recover` counts the footsteps after the push before that pair.
//!   `amplitude_steps_to_recover` counts the same way with the paper's
//!   criterion (§IX, Fig. 5: "returned to its nominal oscillation amplitude
//!   after one step"): each footstep's `apex`, the CoM's closest lateral pass
//!   of the sole it stood on until then (α of eq. (15)), within 10 % of the
//!   undisturbed walk's. The ideal pendulum needs two steps by the first
//!   grade and one by this one (`balance/src/grade.rs`).
//! - A **flight** is a run of cycles with neither sole on the ground (after
//!   the first contact, before a fall): a hop, which a walking gait has none
//!   of. Its duration counts whole cycles.

use capstep_interfaces::messages::{Command, GroundTruth, Push};
use capstep_model::angle::{wrap, yaw as yaw_of};
use serde::{Deserialize, Serialize};

/// How the run is graded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalConfig {
    /// Cycles a foot must be in the air before a contact counts as a footstep.
    pub min_air: u32,
    /// Height a sole must rise above where it last touched before a contact
    /// counts as a footstep, m: a sole that bounces on landing, or rocks on
    /// an edge, does not step.
    pub min_lift: f64,
    /// Seconds skipped at the start of each velocity segment.
    pub settle: f64,
    /// Seconds after a push within which it must be recovered.
    pub recover_window: f64,
    /// Relative tolerance of footsteps and step times.
    pub tolerance: f64,
    /// Footsteps before a push that make its undisturbed reference.
    pub reference_steps: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            min_air: 3,
            min_lift: 0.01,
            settle: 2.0,
            recover_window: 5.0,
            tolerance: 0.1,
            reference_steps: 4,
        }
    }
}

/// One footstep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footstep {
    /// Touch-down time, s.
    pub t: f64,
    /// 0 left, 1 right.
    pub foot: usize,
    /// Landing position relative to the other sole, in its heading frame, m.
    pub step: [f64; 2],
    /// Time since the previous footstep, s (None for the first).
    pub step_time: Option<f64>,
    /// The stance this footstep ended: the CoM's least lateral distance from
    /// that stance's sole, in its heading frame, m (None for the first).
    #[serde(default)]
    pub apex: Option<f64>,
}

/// One velocity segment of the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocitySegment {
    pub from: f64,
    pub to: f64,
    pub commanded: [f64; 3],
    /// Mean (vx, vy) in the heading frame, m/s, and heading rate, rad/s;
    /// None when the segment is shorter than the settling time.
    pub achieved: Option<[f64; 3]>,
}

/// The grade of one push.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PushOutcome {
    pub at: f64,
    pub impulse: [f64; 3],
    pub recovered: bool,
    pub steps_to_recover: Option<usize>,
    /// Touch-down time of the second footstep of the recovered pair, s.
    pub recovered_at: Option<f64>,
    /// The paper's criterion: footsteps after the push before two
    /// consecutive ones whose `apex` is within the tolerance of the
    /// undisturbed walk's (see the module's doc); None if not within the
    /// window, or after a fall.
    pub amplitude_steps_to_recover: Option<usize>,
}

/// The grade of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub steps: usize,
    pub velocity: Vec<VelocitySegment>,
    pub pushes: Vec<PushOutcome>,
    pub footsteps: Vec<Footstep>,
    pub flights: Vec<Flight>,
}

/// Cycles with neither sole on the ground: when they began and how long
/// they lasted, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Flight {
    pub at: f64,
    pub duration: f64,
}

#[derive(Debug, Clone, Copy)]
struct Segment {
    from: f64,
    commanded: [f64; 3],
    sum: [f64; 2],
    n: u64,
    yaw_start: Option<(f64, f64)>,
    yaw_last: (f64, f64),
}

/// Grades a run cycle by cycle.
#[derive(Debug, Clone)]
pub struct Evaluator {
    cfg: EvalConfig,
    air: [u32; 2],
    /// Sole height where each foot last touched, and its highest since, m.
    touch_z: [Option<f64>; 2],
    peak_z: [f64; 2],
    steps: Vec<Footstep>,
    segments: Vec<VelocitySegment>,
    current: Option<Segment>,
    pushes: Vec<(f64, [f64; 3], usize)>,
    yaw_unwrapped: Option<f64>,
    last_t: f64,
    /// The last cycle's length, s.
    cycle: f64,
    fell_at: Option<f64>,
    /// A sole has touched the ground (flights count from then on).
    grounded: bool,
    flights: Vec<Flight>,
    /// The flight under way: its first cycle.
    airborne_since: Option<f64>,
    /// The CoM's least lateral distance from the standing sole since the
    /// last footstep, m (∞ before any).
    apex: f64,
}

impl Default for Evaluator {
    fn default() -> Self {
        Self::new(EvalConfig::default())
    }
}

impl Evaluator {
    pub fn new(cfg: EvalConfig) -> Self {
        Self {
            cfg,
            air: [0; 2],
            touch_z: [None; 2],
            peak_z: [f64::NEG_INFINITY; 2],
            steps: Vec::new(),
            segments: Vec::new(),
            current: None,
            pushes: Vec::new(),
            yaw_unwrapped: None,
            last_t: 0.0,
            cycle: 0.0,
            fell_at: None,
            grounded: false,
            flights: Vec::new(),
            airborne_since: None,
            apex: f64::INFINITY,
        }
    }

    /// One cycle's ground truth, command in force and push.
    pub fn observe(&mut self, g: &GroundTruth, cmd: &Command, push: &Push) {
        let t = g.header.t;
        self.cycle = t - self.last_t;
        self.last_t = t;
        if g.fallen && self.fell_at.is_none() {
            self.fell_at = Some(t);
        }
        self.flight(g, t);
        if push.active {
            self.pushes.push((t, push.impulse, self.steps.len()));
        }
        self.footsteps(g, t);
        self.track_apex(g);
        self.velocity(g, cmd, t);
    }

    /// Ends a flight at the first cycle with a sole on the ground (or at the
    /// fall), or starts one.
    fn flight(&mut self, g: &GroundTruth, t: f64) {
        let on_ground = g.contact.iter().any(|&c| c);
        self.grounded |= on_ground;
        let airborne = self.grounded && !on_ground && self.fell_at.is_none();
        match (airborne, self.airborne_since) {
            (true, None) => self.airborne_since = Some(t),
            (false, Some(at)) => {
                self.airborne_since = None;
                self.flights.push(Flight {
                    at,
                    duration: t - at,
                });
            }
            _ => {}
        }
    }

    fn footsteps(&mut self, g: &GroundTruth, t: f64) {
        for foot in 0..2 {
            let z = g.foot_pos[foot][2];
            if !g.contact[foot] {
                self.air[foot] += 1;
                self.peak_z[foot] = self.peak_z[foot].max(z);
                continue;
            }
            // Before the first touch, any height counts as lifted.
            let lifted =
                self.touch_z[foot].is_none_or(|z0| self.peak_z[foot] - z0 >= self.cfg.min_lift);
            self.touch_z[foot] = Some(z);
            self.peak_z[foot] = z;
            if self.air[foot] >= self.cfg.min_air && lifted {
                let other = 1 - foot;
                let yaw = yaw_of(&g.foot_quat[other]);
                let (s, c) = yaw.sin_cos();
                let dx = g.foot_pos[foot][0] - g.foot_pos[other][0];
                let dy = g.foot_pos[foot][1] - g.foot_pos[other][1];
                let step_time = self.steps.last().map(|p| t - p.t);
                let apex = self.apex.is_finite().then_some(self.apex);
                self.apex = f64::INFINITY;
                self.steps.push(Footstep {
                    t,
                    foot,
                    step: [c * dx + s * dy, -s * dx + c * dy],
                    step_time,
                    apex,
                });
            }
            self.air[foot] = 0;
        }
    }

    /// The CoM's lateral distance from the sole of the last footstep, in
    /// its heading frame, into the stance's least.
    fn track_apex(&mut self, g: &GroundTruth) {
        let Some(last) = self.steps.last() else {
            return;
        };
        let f = last.foot;
        let (s, c) = yaw_of(&g.foot_quat[f]).sin_cos();
        let (dx, dy) = (g.com[0] - g.foot_pos[f][0], g.com[1] - g.foot_pos[f][1]);
        self.apex = self.apex.min((-s * dx + c * dy).abs());
    }

    fn velocity(&mut self, g: &GroundTruth, cmd: &Command, t: f64) {
        let raw = yaw_of(&g.trunk_quat);
        let yaw = match self.yaw_unwrapped {
            Some(prev) => prev + wrap(raw - wrap(prev)),
            None => raw,
        };
        self.yaw_unwrapped = Some(yaw);
        if self.current.is_none_or(|s| s.commanded != cmd.v) {
            self.close_segment(t);
            self.current = Some(Segment {
                from: t,
                commanded: cmd.v,
                sum: [0.0; 2],
                n: 0,
                yaw_start: None,
                yaw_last: (t, yaw),
            });
        }
        let settle = self.cfg.settle;
        if let Some(seg) = self.current.as_mut() {
            if t - seg.from >= settle {
                let (s, c) = yaw.sin_cos();
                let [vx, vy, _] = g.com_vel;
                seg.sum[0] += c * vx + s * vy;
                seg.sum[1] += -s * vx + c * vy;
                seg.n += 1;
                seg.yaw_start.get_or_insert((t, yaw));
                seg.yaw_last = (t, yaw);
            }
        }
    }

    fn close_segment(&mut self, t: f64) {
        if let Some(seg) = self.current.take() {
            let achieved = match seg.yaw_start {
                Some((t0, y0)) if seg.n > 1 && seg.yaw_last.0 > t0 => {
                    let n = seg.n as f64;
                    let rate = (seg.yaw_last.1 - y0) / (seg.yaw_last.0 - t0);
                    Some([seg.sum[0] / n, seg.sum[1] / n, rate])
                }
                _ => None,
            };
            self.segments.push(VelocitySegment {
                from: seg.from,
                to: t,
                commanded: seg.commanded,
                achieved,
            });
        }
    }

    /// The footsteps seen so far (touch-downs, in time order).
    pub fn footsteps_so_far(&self) -> &[Footstep] {
        &self.steps
    }

    /// When the last of the pushes observed so far was recovered (the later
    /// footstep of its pair, graded as [`Self::finish`] does), None while
    /// one is not yet, or before any push.
    pub fn recovered_by(&self) -> Option<f64> {
        let mut by = None;
        for &(at, impulse, before) in &self.pushes {
            let t = self.grade_push(at, impulse, before).recovered_at?;
            by = Some(t.max(by.unwrap_or(t)));
        }
        by
    }

    /// The grade, from everything observed.
    pub fn finish(mut self) -> Evaluation {
        let end = self.last_t;
        self.close_segment(end);
        // A flight still under way at the end counts to its last cycle.
        if let Some(at) = self.airborne_since.take() {
            self.flights.push(Flight {
                at,
                duration: end + self.cycle - at,
            });
        }
        let pushes = self
            .pushes
            .iter()
            .map(|&(at, impulse, before)| self.grade_push(at, impulse, before))
            .collect();
        Evaluation {
            steps: self.steps.len(),
            velocity: self.segments,
            pushes,
            footsteps: self.steps,
            flights: self.flights,
        }
    }

    fn grade_push(&self, at: f64, impulse: [f64; 3], before: usize) -> PushOutcome {
        let tol = self.cfg.tolerance;
        let n_ref = self.cfg.reference_steps;
        let reference = |foot: usize| -> Option<([f64; 2], f64)> {
            let prior: Vec<&Footstep> = self.steps[..before]
                .iter()
                .rev()
                .filter(|s| s.foot == foot && s.step_time.is_some())
                .take(n_ref / 2)
                .collect();
            if prior.is_empty() {
                return None;
            }
            let n = prior.len() as f64;
            let mut step = [0.0; 2];
            let mut time = 0.0;
            for s in &prior {
                step[0] += s.step[0] / n;
                step[1] += s.step[1] / n;
                time += s.step_time.unwrap_or(0.0) / n;
            }
            Some((step, time))
        };
        let refs = [reference(0), reference(1)];
        let apex_reference = |foot: usize| -> Option<f64> {
            let prior: Vec<f64> = self.steps[..before]
                .iter()
                .rev()
                .filter(|s| s.foot == foot)
                .filter_map(|s| s.apex)
                .take(n_ref / 2)
                .collect();
            (!prior.is_empty()).then(|| prior.iter().sum::<f64>() / prior.len() as f64)
        };
        let apex_refs = [apex_reference(0), apex_reference(1)];
        let apex_good = |s: &Footstep| -> bool {
            matches!((apex_refs[s.foot], s.apex), (Some(r), Some(a)) if (a - r).abs() <= tol * r)
        };
        let good = |s: &Footstep| -> bool {
            let (Some((r, rt)), Some(st)) = (refs[s.foot], s.step_time) else {
                return false;
            };
            let err = (s.step[0] - r[0]).hypot(s.step[1] - r[1]);
            err <= tol * r[0].hypot(r[1]) && (st - rt).abs() <= tol * rt
        };
        let deadline = at + self.cfg.recover_window;
        let fell_in_time = self.fell_at.is_some_and(|f| f >= at && f <= deadline);
        let after: Vec<&Footstep> = self.steps[before..]
            .iter()
            .filter(|s| s.t > at && s.t <= deadline)
            .collect();
        let pair = after.windows(2).position(|w| good(w[0]) && good(w[1]));
        let recovered = !fell_in_time && pair.is_some();
        let pair = pair.filter(|_| recovered);
        let amplitude = after
            .windows(2)
            .position(|w| apex_good(w[0]) && apex_good(w[1]))
            .filter(|_| !fell_in_time);
        PushOutcome {
            at,
            impulse,
            recovered,
            steps_to_recover: pair,
            recovered_at: pair.map(|i| after[i + 1].t),
            amplitude_steps_to_recover: amplitude,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::messages::Header;

    /// A synthetic walk on the spot: feet 0.16 m apart, alternating every
    /// 0.5 s, each foot 0.2 s in the air before it lands.
    fn walk(
        ev: &mut Evaluator,
        seconds: f64,
        push_at: Option<f64>,
        disturbed: impl Fn(usize) -> f64,
    ) {
        walk_with_com(ev, seconds, push_at, disturbed, |_| 0.0);
    }

    /// [`walk`] with the CoM at y = `com_y(t)`.
    fn walk_with_com(
        ev: &mut Evaluator,
        seconds: f64,
        push_at: Option<f64>,
        disturbed: impl Fn(usize) -> f64,
        com_y: impl Fn(f64) -> f64,
    ) {
        let dt = 0.01;
        for k in 0..(seconds / dt) as u64 {
            let t = k as f64 * dt;
            let phase = t % 0.5;
            let swing = (t / 0.5) as usize % 2;
            let mut g = GroundTruth {
                header: Header { k, t, stamp_ns: 0 },
                trunk_quat: [1.0, 0.0, 0.0, 0.0],
                foot_quat: [[1.0, 0.0, 0.0, 0.0]; 2],
                contact: [true, true],
                ..GroundTruth::default()
            };
            g.foot_pos[0] = [0.0, 0.08, 0.0];
            g.foot_pos[1] = [0.0, -0.08, 0.0];
            if phase > 0.1 && phase < 0.3 {
                g.contact[swing] = false;
                g.foot_pos[swing][2] = 0.03;
            }
            // The swing foot of swing number n lands at x = disturbed(n).
            g.foot_pos[swing][0] = disturbed((t / 0.5) as usize);
            g.com[1] = com_y(t);
            let push = Push {
                active: push_at.is_some_and(|p| (t - p).abs() < 0.5 * dt),
                impulse: [1.0, 0.0, 0.0],
                ..Push::default()
            };
            let cmd = Command {
                v: if t < 4.0 { [0.0; 3] } else { [0.1, 0.0, 0.0] },
                ..Command::default()
            };
            ev.observe(&g, &cmd, &push);
        }
    }

    #[test]
    fn counts_footsteps_and_their_timing() {
        let mut ev = Evaluator::new(EvalConfig::default());
        walk(&mut ev, 5.0, None, |_| 0.0);
        let e = ev.finish();
        // One touch-down per 0.5 s.
        assert!((9..=10).contains(&e.steps), "steps {}", e.steps);
        for s in e.footsteps.iter().skip(1) {
            assert!((s.step_time.unwrap() - 0.5).abs() < 0.011, "{s:?}");
            assert!((s.step[1].abs() - 0.16).abs() < 1e-12, "{s:?}");
        }
        // Two segments: V = 0 until 4 s, then 0.1 m/s.
        assert_eq!(e.velocity.len(), 2);
        assert_eq!(e.velocity[1].commanded, [0.1, 0.0, 0.0]);
        assert!(e.velocity[1].achieved.is_none(), "shorter than settle");
        assert_eq!(e.velocity[0].achieved, Some([0.0, 0.0, 0.0]));
    }

    #[test]
    fn a_hop_is_a_flight_of_whole_cycles_and_a_walk_has_none() {
        let mut ev = Evaluator::new(EvalConfig::default());
        walk(&mut ev, 2.0, None, |_| 0.0);
        assert!(
            ev.clone().finish().flights.is_empty(),
            "one sole always down"
        );
        // Before the first contact (a drop) is no flight; then a hop of 4
        // cycles at 2.0 s, and one of 2 cycles still under way at the end.
        let mut ev = Evaluator::new(EvalConfig::default());
        let dt = 0.01;
        for k in 0..300u64 {
            let t = k as f64 * dt;
            let down = (3..200).contains(&k) || (204..298).contains(&k);
            let g = GroundTruth {
                header: Header { k, t, stamp_ns: 0 },
                contact: [down, down && k % 2 == 0],
                ..GroundTruth::default()
            };
            ev.observe(&g, &Command::default(), &Push::default());
        }
        let f = ev.finish().flights;
        assert_eq!(f.len(), 2, "{f:?}");
        assert!(
            (f[0].at - 2.0).abs() < 1e-9 && (f[0].duration - 0.04).abs() < 1e-9,
            "{f:?}"
        );
        assert!(
            (f[1].at - 2.98).abs() < 1e-9 && (f[1].duration - 0.02).abs() < 1e-9,
            "{f:?}"
        );
        // After a fall nothing counts.
        let mut ev = Evaluator::new(EvalConfig::default());
        for k in 0..20u64 {
            let g = GroundTruth {
                header: Header {
                    k,
                    t: k as f64 * dt,
                    stamp_ns: 0,
                },
                contact: [k < 10; 2],
                fallen: k >= 8,
                ..GroundTruth::default()
            };
            ev.observe(&g, &Command::default(), &Push::default());
        }
        assert!(ev.finish().flights.is_empty());
    }

    #[test]
    fn a_sole_that_bounces_on_landing_steps_once() {
        // Each landing bounces: 3 cycles off the ground, 2 mm up.
        let mut ev = Evaluator::new(EvalConfig::default());
        let dt = 0.01;
        for k in 0..300u64 {
            let t = k as f64 * dt;
            let phase = k % 50;
            let swing = (k / 50) as usize % 2;
            let mut g = GroundTruth {
                header: Header { k, t, stamp_ns: 0 },
                contact: [true, true],
                ..GroundTruth::default()
            };
            g.foot_pos[1][1] = -0.16;
            if (10..30).contains(&phase) {
                g.contact[swing] = false;
                g.foot_pos[swing][2] = 0.03;
            } else if (32..35).contains(&phase) {
                g.contact[swing] = false;
                g.foot_pos[swing][2] = 0.002;
            }
            ev.observe(&g, &Command::default(), &Push::default());
        }
        let e = ev.finish();
        assert_eq!(e.steps, 6, "{:?}", e.footsteps);
        for s in e.footsteps.iter().skip(1) {
            assert!((s.step_time.unwrap() - 0.5).abs() < 1e-9, "{s:?}");
        }
    }

    #[test]
    fn a_push_is_recovered_when_two_steps_are_back_within_tolerance() {
        // The push comes in swing 6; swings 7 and 8 land 5 cm off.
        let mut ev = Evaluator::new(EvalConfig::default());
        walk(&mut ev, 9.0, Some(3.05), |n| {
            if n == 7 || n == 8 {
                0.05
            } else {
                0.0
            }
        });
        let e = ev.finish();
        assert_eq!(e.pushes.len(), 1);
        assert!(e.pushes[0].recovered, "{:?}", e.pushes[0]);
        // Swings 6 (in place), 7 and 8 come before the good pair 9, 10.
        assert_eq!(e.pushes[0].steps_to_recover, Some(3));
    }

    #[test]
    fn the_amplitude_grade_counts_stances_whose_apex_is_off() {
        // Touch-downs at 0.5 n + 0.31 s, alternating feet at y = ±0.08; the
        // CoM on the centre line (apex 0.08) but for the stance 3.31–3.81 s,
        // when it is 2 cm towards the +y foot that carries it (apex 0.06).
        let mut ev = Evaluator::new(EvalConfig::default());
        let off = |t: f64| {
            if (3.305..3.795).contains(&t) {
                0.02
            } else {
                0.0
            }
        };
        walk_with_com(&mut ev, 9.0, Some(3.05), |_| 0.0, off);
        let e = ev.finish();
        let at = |t: f64| {
            e.footsteps
                .iter()
                .find(|s| (s.t - t).abs() < 0.015)
                .unwrap()
        };
        assert_eq!(e.footsteps[0].apex, None, "no stance before the first");
        assert!((at(3.3).apex.unwrap() - 0.08).abs() < 1e-12);
        assert!((at(3.8).apex.unwrap() - 0.06).abs() < 1e-12);
        assert!((at(4.3).apex.unwrap() - 0.08).abs() < 1e-12);
        // The footsteps are undisturbed; the stance that 3.8 ends is not,
        // so the first pair of nominal apexes is 4.3, 4.8: after 3.3 and 3.8.
        assert_eq!(e.pushes[0].steps_to_recover, Some(0));
        assert_eq!(e.pushes[0].amplitude_steps_to_recover, Some(2));
    }

    #[test]
    fn recovered_by_is_the_finished_grade_as_it_comes() {
        let off = |n: usize| if n == 7 || n == 8 { 0.05 } else { 0.0 };
        let mut early = Evaluator::new(EvalConfig::default());
        walk(&mut early, 4.5, Some(3.05), off);
        assert_eq!(
            early.recovered_by(),
            None,
            "swings 9 and 10 are not down yet"
        );
        let mut ev = Evaluator::new(EvalConfig::default());
        assert_eq!(ev.recovered_by(), None, "no push");
        walk(&mut ev, 9.0, Some(3.05), off);
        let by = ev.recovered_by();
        let e = ev.finish();
        assert!(
            by.is_some() && by == e.pushes[0].recovered_at,
            "{by:?} {:?}",
            e.pushes[0]
        );
        assert!(by.unwrap() > 4.5);
        let mut never = Evaluator::new(EvalConfig::default());
        walk(
            &mut never,
            9.0,
            Some(3.05),
            |n| if n > 6 { 0.05 } else { 0.0 },
        );
        assert_eq!(never.recovered_by(), None);
    }

    #[test]
    fn a_push_is_not_recovered_when_the_steps_stay_off() {
        let mut ev = Evaluator::new(EvalConfig::default());
        walk(&mut ev, 9.0, Some(3.05), |n| if n > 6 { 0.05 } else { 0.0 });
        // (The off steps are relative to an in-place support foot, so each one
        // differs from the reference by 5 cm, beyond 10 % of 0.16 m.)
        let e = ev.finish();
        assert!(!e.pushes[0].recovered);
        assert_eq!(e.pushes[0].steps_to_recover, None);
    }
}

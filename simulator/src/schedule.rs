//! What the scenario and the operator's requests ask for in each cycle: the
//! velocity command V in force and the push to apply. Pure: the process shell
//! feeds it the requests it received.
//!
//! Pushes with a `phase` (see [`capstep_interfaces::scenario`]) are armed once
//! their `at` has passed; the shell reports every ground-truth touch-down
//! ([`Schedule::touchdown`]), and at the first matching one with two measured
//! step durations the push is due at t_td + phase · T̄, T̄ the mean of the last
//! two touch-down-to-touch-down intervals. It is applied in the control cycle
//! covering that time, i.e. up to one control period early (10 ms at 100 Hz).

use capstep_interfaces::scenario::{PhaseTrigger, PushFrame, Scenario};

/// A phase-timed push whose `at` has passed.
#[derive(Debug, Clone, Copy)]
struct Armed {
    trigger: PhaseTrigger,
    impulse: [f64; 3],
    frame: PushFrame,
    /// Sim time it is due, s, once its touch-down has come.
    due: Option<f64>,
}

/// The scenario's events, consumed cycle by cycle.
#[derive(Debug, Clone)]
pub struct Schedule {
    scenario: Scenario,
    next_push: usize,
    /// The latest `capstep cmd` request and the sim time it arrived, s.
    command_override: Option<(f64, [f64; 3])>,
    /// Impulses requested by `capstep push`, applied in the next cycle, N·s in W.
    requested: Vec<[f64; 3]>,
    /// Phase-timed pushes waiting for their touch-down or their time.
    armed: Vec<Armed>,
    /// The last three touch-down times, s (oldest first).
    touchdowns: Vec<f64>,
}

impl Schedule {
    pub fn new(scenario: Scenario) -> Self {
        Self {
            scenario,
            next_push: 0,
            command_override: None,
            requested: Vec::new(),
            armed: Vec::new(),
            touchdowns: Vec::new(),
        }
    }

    /// Every scheduled push has been applied (and no request is waiting).
    pub fn pushes_done(&self) -> bool {
        self.next_push >= self.scenario.pushes.len()
            && self.armed.is_empty()
            && self.requested.is_empty()
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// A velocity request arrived at sim time `t`: it holds until a later
    /// scenario segment starts (the most recent event wins).
    pub fn request_command(&mut self, t: f64, v: [f64; 3]) {
        self.command_override = Some((t, v));
    }

    /// A push request: applied in the next cycle.
    pub fn request_push(&mut self, impulse: [f64; 3]) {
        self.requested.push(impulse);
    }

    /// V = (Vx, Vy, Vθ) in force at sim time `t`.
    pub fn command(&self, t: f64) -> [f64; 3] {
        let segment = self.scenario.velocity.iter().rev().find(|s| s.at <= t);
        match (segment, self.command_override) {
            (Some(s), Some((tr, v))) => {
                if tr >= s.at {
                    v
                } else {
                    s.v
                }
            }
            (None, Some((_, v))) => v,
            (Some(s), None) => s.v,
            (None, None) => [0.0; 3],
        }
    }

    /// A foot (0 left, 1 right) touched down at sim time `t` (ground truth).
    pub fn touchdown(&mut self, t: f64, foot: usize) {
        self.touchdowns.push(t);
        if self.touchdowns.len() > 3 {
            self.touchdowns.remove(0);
        }
        let Some(mean) = self.mean_step_duration() else {
            return;
        };
        for a in self.armed.iter_mut().filter(|a| a.due.is_none()) {
            if a.trigger.support.is_none_or(|f| f == foot) {
                a.due = Some(t + a.trigger.phase * mean);
            }
        }
    }

    /// T̄: the mean of the last two measured step durations, s.
    pub fn mean_step_duration(&self) -> Option<f64> {
        match self.touchdowns[..] {
            [a, _, c] => Some(0.5 * (c - a)),
            _ => None,
        }
    }

    /// The total impulse to apply in the cycle covering [t, t + period), in
    /// W: scenario pushes due in it (those in the heading frame turned by the
    /// trunk's `heading`, rad) plus pending requests; `None` when there is none.
    pub fn take_push(&mut self, t: f64, period: f64, heading: f64) -> Option<[f64; 3]> {
        // Half a nanosecond of tolerance so that a push at exactly k·T lands in cycle k.
        let end = t + period - 5e-10;
        let mut total: Option<[f64; 3]> = None;
        let mut add = |j: [f64; 3]| {
            let acc = total.get_or_insert([0.0; 3]);
            for a in 0..3 {
                acc[a] += j[a];
            }
        };
        while let Some(p) = self.scenario.pushes.get(self.next_push) {
            if p.at >= end {
                break;
            }
            match p.phase {
                None => add(p.frame.to_world(p.impulse, heading)),
                Some(trigger) => self.armed.push(Armed {
                    trigger,
                    impulse: p.impulse,
                    frame: p.frame,
                    due: None,
                }),
            }
            self.next_push += 1;
        }
        self.armed.retain(|a| match a.due {
            Some(due) if due < end => {
                add(a.frame.to_world(a.impulse, heading));
                false
            }
            _ => true,
        });
        for j in self.requested.drain(..) {
            add(j);
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        Scenario::parse(
            "s.toml",
            "duration = 10\n[[velocity]]\nat = 1\nv = [0.1, 0, 0]\n[[velocity]]\nat = 5\nv = [0, 0, 0.3]\n\
             [[push]]\nat = 0.5\nimpulse = [1, 0, 0]\n[[push]]\nat = 0.505\nimpulse = [0, 2, 0]\n\
             [[push]]\nat = 0.52\nimpulse = [0, 0, 3]\n",
        )
        .unwrap()
    }

    #[test]
    fn pushes_land_in_the_cycle_covering_their_time() {
        let mut s = Schedule::new(scenario());
        let t = 0.01;
        assert_eq!(s.take_push(0.49, t, 0.0), None);
        // Both pushes in [0.50, 0.51) are summed.
        assert_eq!(s.take_push(0.50, t, 0.0), Some([1.0, 2.0, 0.0]));
        assert_eq!(s.take_push(0.51, t, 0.0), None);
        assert_eq!(s.take_push(0.52, t, 0.0), Some([0.0, 0.0, 3.0]));
        s.request_push([0.0, -1.0, 0.0]);
        assert_eq!(s.take_push(0.53, t, 0.0), Some([0.0, -1.0, 0.0]));
        assert_eq!(s.take_push(0.54, t, 0.0), None);
    }

    #[test]
    fn phase_push_waits_for_the_touchdown_and_the_phase() {
        let sc = Scenario::parse(
            "s.toml",
            "duration = 10\n[[push]]\nat = 1.0\nimpulse = [0, 2, 0]\nphase = 0.5\nsupport = \"left\"\n",
        )
        .unwrap();
        let mut s = Schedule::new(sc);
        let dt = 0.01;
        // Touch-downs every 0.3 s, alternating right (1) and left (0).
        s.touchdown(0.3, 1);
        s.touchdown(0.6, 0);
        assert_eq!(s.mean_step_duration(), None, "one duration only");
        s.touchdown(0.9, 1);
        assert!((s.mean_step_duration().unwrap() - 0.3).abs() < 1e-12);
        assert!(!s.pushes_done());
        assert_eq!(
            s.take_push(1.0, dt, 0.0),
            None,
            "armed at 1.0, no touch-down yet"
        );
        assert!(!s.pushes_done(), "armed is not applied");
        s.touchdown(1.2, 0);
        // T̄ = (0.3 + 0.3) / 2: due at 1.2 + 0.5 · 0.3 = 1.35.
        assert_eq!(s.take_push(1.33, dt, 0.0), None);
        assert_eq!(
            s.take_push(1.34, dt, 0.0),
            None,
            "[1.34, 1.35) ends before 1.35"
        );
        assert_eq!(s.take_push(1.35, dt, 0.0), Some([0.0, 2.0, 0.0]));
        assert!(s.pushes_done());
        assert_eq!(s.take_push(1.36, dt, 0.0), None, "applied once");
        s.request_push([1.0, 0.0, 0.0]);
        assert!(!s.pushes_done(), "a request is waiting");
    }

    #[test]
    fn phase_push_matches_the_support_foot_and_measured_durations() {
        let sc = Scenario::parse(
            "s.toml",
            "duration = 10\n[[push]]\nat = 0\nimpulse = [1, 0, 0]\nphase = 0.3\nsupport = \"right\"\n",
        )
        .unwrap();
        let mut s = Schedule::new(sc);
        assert_eq!(s.take_push(0.0, 0.01, 0.0), None);
        // A right touch-down before two durations are known does not trigger.
        s.touchdown(0.2, 1);
        s.touchdown(0.4, 0);
        s.touchdown(0.6, 1);
        // Now known: (0.6 − 0.2) / 2 = 0.2; the right foot landed at 0.6.
        s.touchdown(0.8, 0);
        // The left touch-down at 0.8 must not re-time it: due 0.6 + 0.06.
        assert_eq!(s.take_push(0.65, 0.01, 0.0), None);
        assert_eq!(s.take_push(0.66, 0.01, 0.0), Some([1.0, 0.0, 0.0]));
    }

    #[test]
    fn latest_event_sets_the_command() {
        let mut s = Schedule::new(scenario());
        assert_eq!(s.command(0.5), [0.0; 3]);
        assert_eq!(s.command(2.0), [0.1, 0.0, 0.0]);
        s.request_command(3.0, [0.0, 0.2, 0.0]);
        assert_eq!(s.command(3.0), [0.0, 0.2, 0.0]);
        assert_eq!(s.command(4.9), [0.0, 0.2, 0.0]);
        // A later scenario segment takes over again.
        assert_eq!(s.command(5.0), [0.0, 0.0, 0.3]);
    }

    #[test]
    fn a_heading_frame_push_is_turned_into_w() {
        let sc = Scenario::parse(
            "h.toml",
            "duration = 10\n[[push]]\nat = 0.5\nimpulse = [2, 0, 0]\nframe = \"heading\"\n",
        )
        .unwrap();
        let mut s = Schedule::new(sc);
        let j = s
            .take_push(0.5, 0.01, -std::f64::consts::FRAC_PI_2)
            .unwrap();
        // Facing −y: from behind is along −y in W.
        assert!(j[0].abs() < 1e-12 && (j[1] + 2.0).abs() < 1e-12, "{j:?}");
    }
}

//! What the scenario and the operator's requests ask for in each cycle: the
//! velocity command V in force and the push to apply. Pure: the process shell
//! feeds it the requests it received.

use capstep_interfaces::scenario::Scenario;

/// The scenario's events, consumed cycle by cycle.
#[derive(Debug, Clone)]
pub struct Schedule {
    scenario: Scenario,
    next_push: usize,
    /// The latest `capstep cmd` request and the sim time it arrived, s.
    command_override: Option<(f64, [f64; 3])>,
    /// Impulses requested by `capstep push`, applied in the next cycle, N·s in W.
    requested: Vec<[f64; 3]>,
}

impl Schedule {
    pub fn new(scenario: Scenario) -> Self {
        Self {
            scenario,
            next_push: 0,
            command_override: None,
            requested: Vec::new(),
        }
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

    /// The total impulse to apply in the cycle covering [t, t + period):
    /// scenario pushes due in it plus pending requests; `None` when there is none.
    pub fn take_push(&mut self, t: f64, period: f64) -> Option<[f64; 3]> {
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
            add(p.impulse);
            self.next_push += 1;
        }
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
        assert_eq!(s.take_push(0.49, t), None);
        // Both pushes in [0.50, 0.51) are summed.
        assert_eq!(s.take_push(0.50, t), Some([1.0, 2.0, 0.0]));
        assert_eq!(s.take_push(0.51, t), None);
        assert_eq!(s.take_push(0.52, t), Some([0.0, 0.0, 3.0]));
        s.request_push([0.0, -1.0, 0.0]);
        assert_eq!(s.take_push(0.53, t), Some([0.0, -1.0, 0.0]));
        assert_eq!(s.take_push(0.54, t), None);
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
}

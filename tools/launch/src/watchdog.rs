//! The supervisor's watchdog: a layer whose upstream has published a cycle
//! it has not answered for `watchdog_cycles` control periods is stalled (a
//! deadlock, a page-fault storm, SIGSTOP). The supervisor then kills it, and
//! its restart policy takes over.
//!
//! Each layer is compared with its upstream, not with the clock: in
//! lockstep a stalled balance layer stops the whole chain (motion waits for
//! its plan, the simulator for the targets), and only balance owes a cycle.
//! In realtime the clock goes on and the same rule holds. Lockstep has no
//! deadline, and a loaded machine can hold a layer back for a while: there
//! the limit is at least [`LOCKSTEP_FLOOR`].
//!
//! Pure: the supervisor feeds it the last cycle it saw of each process and
//! the time.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Each watched layer and the process whose output starts its cycle.
pub const CHAIN: [(&str, &str); 3] = [
    ("estimator", "simulator"),
    ("balance", "estimator"),
    ("motion", "simulator"),
];

/// Least stall time in lockstep: well beyond any preemption measured on a
/// loaded 2-core machine, and below motion's plan wait (2 s) and the
/// simulator's target timeout, so a stall is handled before either gives up.
pub const LOCKSTEP_FLOOR: Duration = Duration::from_secs(1);

/// A layer found stalled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stall {
    pub process: &'static str,
    /// The first cycle it did not answer.
    pub cycle: u64,
    /// How long that cycle had been owed.
    pub owed_for: Duration,
}

/// What one look at the bus found.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Seen {
    /// At most one stall per look, the first in the chain: what it holds
    /// back is not stalled itself.
    pub stall: Option<Stall>,
    /// Processes that published their first cycle since [`Watchdog::disarm`].
    pub back: Vec<&'static str>,
}

#[derive(Debug, Clone, Copy)]
struct Owed {
    cycle: u64,
    since: Instant,
}

/// The watchdog's state.
#[derive(Debug)]
pub struct Watchdog {
    limit: Duration,
    owed: BTreeMap<&'static str, Owed>,
    /// Not watched until they publish a cycle after this one (None: any).
    disarmed: BTreeMap<&'static str, Option<u64>>,
}

impl Watchdog {
    /// `cycles` periods of `period` (none for 0); in lockstep at least
    /// [`LOCKSTEP_FLOOR`].
    pub fn new(cycles: u64, period: Duration, lockstep: bool) -> Option<Self> {
        if cycles == 0 {
            return None;
        }
        let limit = period * cycles as u32;
        Some(Self {
            limit: if lockstep {
                limit.max(LOCKSTEP_FLOOR)
            } else {
                limit
            },
            owed: BTreeMap::new(),
            disarmed: BTreeMap::new(),
        })
    }

    pub fn limit(&self) -> Duration {
        self.limit
    }

    /// `process` died or was replaced, its last cycle `last`: it is not
    /// watched until its successor publishes a later one.
    pub fn disarm(&mut self, process: &str, last: Option<u64>) {
        if let Some((name, _)) = CHAIN.iter().find(|(p, _)| *p == process) {
            self.disarmed.insert(name, last);
            self.owed.remove(name);
        }
    }

    /// Looks at the last cycle of each process (`last`) at `now`.
    pub fn observe(&mut self, now: Instant, last: &BTreeMap<&'static str, u64>) -> Seen {
        let mut seen = Seen::default();
        for (p, up) in CHAIN {
            let lp = last.get(p).copied();
            if let Some(&before) = self.disarmed.get(p) {
                if lp.is_some() && lp > before {
                    self.disarmed.remove(p);
                    seen.back.push(p);
                } else {
                    continue;
                }
            }
            let (Some(lp), Some(lu)) = (lp, last.get(up).copied()) else {
                continue;
            };
            if lu <= lp {
                self.owed.remove(p);
                continue;
            }
            let owed = self.owed.entry(p).or_insert(Owed {
                cycle: lp + 1,
                since: now,
            });
            if owed.cycle <= lp {
                *owed = Owed {
                    cycle: lp + 1,
                    since: now,
                };
            }
        }
        // The first layer in the chain past the limit, unless a layer before
        // it owes the same cycle or an earlier one: then it is held back (in
        // lockstep motion waits for balance's plan, and it may have started
        // to owe a look earlier than balance did).
        for (i, (p, _)) in CHAIN.iter().enumerate() {
            let Some(owed) = self.owed.get(p) else {
                continue;
            };
            let held = CHAIN[..i]
                .iter()
                .any(|(q, _)| self.owed.get(q).is_some_and(|o| o.cycle <= owed.cycle));
            let owed_for = now.saturating_duration_since(owed.since);
            if !held && owed_for >= self.limit {
                seen.stall = Some(Stall {
                    process: p,
                    cycle: owed.cycle,
                    owed_for,
                });
                break;
            }
        }
        if let Some(s) = seen.stall {
            // What it held back owes from now on, not from the stall.
            self.owed.clear();
            self.disarm(s.process, last.get(s.process).copied());
        }
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Duration = Duration::from_millis(5);

    fn cycles(sim: u64, est: u64, bal: u64, mot: u64) -> BTreeMap<&'static str, u64> {
        [
            ("simulator", sim),
            ("estimator", est),
            ("balance", bal),
            ("motion", mot),
        ]
        .into_iter()
        .collect()
    }

    #[test]
    fn realtime_limit_is_the_cycles_and_lockstep_has_a_floor() {
        assert!(Watchdog::new(0, T, false).is_none());
        assert_eq!(Watchdog::new(2, T, false).unwrap().limit(), 2 * T);
        assert_eq!(Watchdog::new(2, T, true).unwrap().limit(), LOCKSTEP_FLOOR);
    }

    #[test]
    fn a_layer_that_answers_every_cycle_is_never_stalled() {
        let mut w = Watchdog::new(2, T, false).unwrap();
        let t0 = Instant::now();
        for k in 0..1000u64 {
            // Sensors[k] out, the chain not yet through it: everyone owes k.
            let now = t0 + T * k as u32;
            assert_eq!(
                w.observe(now, &cycles(k, k - k.min(1), k - k.min(1), k - k.min(1)))
                    .stall,
                None
            );
            let now = now + Duration::from_micros(300);
            assert_eq!(w.observe(now, &cycles(k, k, k, k)).stall, None);
        }
    }

    #[test]
    fn a_stopped_balance_layer_is_stalled_after_the_limit_and_only_it() {
        let mut w = Watchdog::new(2, T, false).unwrap();
        let t0 = Instant::now();
        w.observe(t0, &cycles(10, 10, 10, 10));
        // Balance stops after cycle 10; motion runs its inner loop.
        let mut found = None;
        for i in 1..=40u32 {
            let now = t0 + Duration::from_millis(u64::from(i));
            let k = 10 + u64::from(i) / 5;
            let s = w.observe(now, &cycles(k, k, 10, k)).stall;
            if let Some(s) = s {
                found = Some((i, s));
                break;
            }
        }
        let (i, s) = found.expect("stalled");
        assert_eq!((s.process, s.cycle), ("balance", 11));
        // Owed from the first look that saw cycle 11 (5 ms) for 2 periods.
        assert_eq!(i, 15);
        assert_eq!(s.owed_for, 2 * T);
        // Disarmed until its successor publishes.
        let later = t0 + Duration::from_millis(200);
        assert_eq!(w.observe(later, &cycles(50, 50, 10, 50)), Seen::default());
        let back = w.observe(later, &cycles(51, 51, 51, 51));
        assert_eq!(back.back, vec!["balance"]);
        assert_eq!(back.stall, None);
    }

    #[test]
    fn in_lockstep_what_the_stall_holds_back_is_not_stalled() {
        let mut w = Watchdog::new(2, T, true).unwrap();
        let t0 = Instant::now();
        // Balance stopped at 10; motion waits for its plan; the simulator
        // waits for motion: everything stands at cycle 11 of Sensors.
        w.observe(t0, &cycles(11, 11, 10, 10));
        let s = w
            .observe(t0 + LOCKSTEP_FLOOR, &cycles(11, 11, 10, 10))
            .stall
            .expect("stalled");
        assert_eq!(s.process, "balance");
        // Balance is killed; motion goes on without a plan at once.
        let soon = t0 + LOCKSTEP_FLOOR + Duration::from_millis(20);
        assert_eq!(w.observe(soon, &cycles(11, 11, 10, 10)).stall, None);
        assert_eq!(w.observe(soon, &cycles(12, 12, 10, 11)).stall, None);
    }

    #[test]
    fn a_layer_held_back_by_a_stall_upstream_is_not_stalled_though_it_owes_longer() {
        let mut w = Watchdog::new(2, T, true).unwrap();
        let t0 = Instant::now();
        // Sensors[11] seen one look before State[11]: motion owes 11 from
        // t0, balance (stopped at 10) only from the next look.
        w.observe(t0, &cycles(11, 10, 10, 10));
        let t1 = t0 + Duration::from_millis(2);
        w.observe(t1, &cycles(11, 11, 10, 10));
        let between = t0 + LOCKSTEP_FLOOR + Duration::from_millis(1);
        assert_eq!(w.observe(between, &cycles(11, 11, 10, 10)).stall, None);
        let s = w
            .observe(t1 + LOCKSTEP_FLOOR, &cycles(11, 11, 10, 10))
            .stall
            .expect("stalled");
        assert_eq!((s.process, s.cycle), ("balance", 11));
    }

    #[test]
    fn a_process_is_not_watched_before_its_first_output() {
        let mut w = Watchdog::new(2, T, false).unwrap();
        let t0 = Instant::now();
        let mut last = cycles(30, 30, 30, 30);
        last.remove("estimator");
        for i in 0..10 {
            let now = t0 + T * i;
            assert_eq!(w.observe(now, &last).stall, None);
        }
        // A restarted estimator: disarmed at its predecessor's last cycle.
        w.disarm("estimator", Some(30));
        let last = cycles(60, 30, 30, 60);
        assert_eq!(w.observe(t0 + T * 40, &last).stall, None);
        assert_eq!(w.observe(t0 + T * 80, &last).stall, None);
    }
}

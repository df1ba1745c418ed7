//! A quiet standby ([`Motion::quiet`]): its next Sensors polled on the
//! clock, and its listeners once it takes over.

use std::time::{Duration, Instant};

use capstep_interfaces::bus::{monotonic_ns, poll_until, BusError, Wake};
use capstep_interfaces::messages::Sensors;

use super::Motion;

/// The longest sleep between looks at the stop flag.
const NAP: Duration = Duration::from_millis(10);

impl Motion<'_> {
    /// Quiet: the next cycle's Sensors, looked for every [`Motion::quiet`]
    /// (paced: from when they are due, one period after the last stamp).
    pub(super) fn next_sensors_quiet(&self) -> Result<Option<Sensors>, BusError> {
        let every = self.quiet.unwrap_or(self.period);
        let due_ns = self
            .last_stamp_ns
            .filter(|_| self.paced)
            .map(|s| s + self.period.as_nanos() as u64);
        if let Some(due) = due_ns {
            let until = Instant::now() + Duration::from_nanos(due.saturating_sub(monotonic_ns()));
            if poll_until(until, NAP, || Ok(false))? == Wake::Stop {
                return Ok(None);
            }
        }
        let mut got = None;
        loop {
            let ready = || {
                got = self.ports.sensors.try_recv()?;
                Ok(got.is_some())
            };
            match poll_until(Instant::now() + NAP, every, ready)? {
                Wake::Ready => return Ok(got),
                Wake::Stop => return Ok(None),
                Wake::Timeout => {}
            }
        }
    }

    /// Quiet no more: a standby that took over waits on Sensors and StepPlan
    /// from the next cycle on.
    pub(super) fn wake_up(&mut self) -> Result<(), BusError> {
        if self.quiet.take().is_some() {
            let p = self.ports;
            p.sensors.make_wakeable()?;
            p.plan.make_wakeable()?;
            self.waiter = Some(self.wait_sets.0.waiter(&[&p.sensors, &p.plan])?);
            self.plan_waiter = Some(self.wait_sets.1.waiter(&[&p.plan])?);
        }
        Ok(())
    }
}

/// When `s` was published, from its stamp (`header.stamp_ns`); now if
/// unstamped.
pub(super) fn sent_at(s: &Sensors) -> Instant {
    let now = Instant::now();
    match s.header.stamp_ns {
        0 => now,
        stamp => now
            .checked_sub(Duration::from_nanos(monotonic_ns().saturating_sub(stamp)))
            .unwrap_or(now),
    }
}

//! The other motion process a successor or a standby shadows: its outputs
//! of cycle k, waited for.

use std::time::{Duration, Instant};

use anyhow::Context;
use capstep_interfaces::bus::{poll_until, Bus, BusError, Subscriber, Waiter, Wake};
use capstep_interfaces::messages::{JointTargets, MotionState};

use crate::handover::Shadow;
use crate::standby;

/// The running process's outputs, which a successor compares itself with.
pub(super) struct Running {
    pub(super) state: Subscriber<MotionState>,
    targets: Subscriber<JointTargets>,
}

impl Running {
    /// Takes what has come of its MotionState[k] and JointTargets[k] into
    /// `ms` and `jt`; true once both have.
    fn take(&self, k: u64, ms: &mut Option<MotionState>, jt: &mut Option<JointTargets>) -> bool {
        if ms.is_none() {
            *ms = self.state.take_cycle(k).unwrap_or(None);
        }
        if jt.is_none() {
            *jt = self.targets.take_cycle(k).unwrap_or(None);
        }
        ms.is_some() && jt.is_some()
    }

    /// Subscribes to the running process's outputs and reads its last
    /// MotionState (published within 2 s). `quiet`: its MotionState polled
    /// (a quiet standby, [`super::Motion::quiet`]).
    pub(super) fn join(bus: &Bus, quiet: bool) -> anyhow::Result<(Self, MotionState)> {
        let state = bus.polled_subscriber::<MotionState>()?;
        let targets = bus.polled_subscriber::<JointTargets>()?;
        let within = Duration::from_secs(2);
        let mut first = None;
        if quiet {
            let every = Duration::from_millis(1);
            poll_until(Instant::now() + within, every, || {
                first = state.try_recv()?;
                Ok(first.is_some())
            })?;
        } else {
            state.make_wakeable()?;
            let ws = bus.waitset()?;
            first = ws.waiter(&[&state])?.recv(&state, within)?;
        }
        let s = first.context("--takeover: no MotionState published within 2 s")?;
        let s = state.latest()?.unwrap_or(s);
        Ok((Self { state, targets }, s))
    }
}

/// What a standby saw of the running process's cycle: its MotionState and
/// JointTargets as far as they came, and when (after its Sensors) the
/// standby fenced it, if it did.
pub(super) type Outputs = (Option<MotionState>, Option<JointTargets>, Option<Duration>);

/// A standby's shadowing of the process it watches.
pub(super) struct StandingBy<'a> {
    pub(super) shadow: Shadow,
    pub(super) running: &'a Running,
    pub(super) watch: standby::Watch,
    /// How long after Sensors[k] the running process's outputs may come,
    /// and the latest it may still stand in for them ([`standby::wait`]).
    pub(super) wait: (Duration, Duration),
    /// The running process's generation, from its last MotionState.
    pub(super) generation: u64,
    /// Realtime: fence a process whose outputs are late ([`standby`]).
    pub(super) fence: bool,
    /// How often to look: the standby is quiet, it polls ([`standby::poll`]).
    pub(super) poll: Duration,
}

impl StandingBy<'_> {
    /// The running process's MotionState[k] and JointTargets[k], waited for
    /// until `sent` (Sensors[k]'s) + the wait, or until the watched process
    /// is found dead (looked for until the latest time to stand in); and, if
    /// this call fenced it, how long after `sent`.
    pub(super) fn running_outputs(&self, k: u64, sent: Instant) -> Result<Outputs, BusError> {
        let (expected, latest) = (sent + self.wait.0, sent + self.wait.1);
        let (mut ms, mut jt) = (None, None);
        let mut fenced = None;
        loop {
            // Dead before the cycle (its exit may have delayed the cycle
            // itself): no wait.
            if self.watch.dead() {
                self.running.take(k, &mut ms, &mut jt);
                return Ok((ms, jt, fenced));
            }
            // What has come, before judging it late.
            if self.running.take(k, &mut ms, &mut jt) {
                return Ok((ms, jt, fenced));
            }
            let now = Instant::now();
            if self.fence
                && self.watch.may_fence()
                && fenced.is_none()
                && now >= expected
                && jt.is_none()
                && !self.watch.runnable()
            {
                match self.watch.fence() {
                    Ok(()) => {
                        fenced = Some(now - sent);
                        tracing::warn!(
                            k,
                            pid = self.watch.pid,
                            "standby: JointTargets[k] late: fenced the running process (SIGKILL)"
                        );
                    }
                    Err(e) => tracing::warn!(k, "standby: cannot fence the running process: {e}"),
                }
            }
            // Until the outputs are due, then back to the fence every 0.2 ms
            // up to the latest time to stand in; a death is looked for as
            // often as the outputs.
            let slice = if now < expected {
                expected
            } else {
                latest.min(now + Duration::from_micros(200))
            };
            let w = poll_until(slice, self.poll, || {
                Ok(self.running.take(k, &mut ms, &mut jt) || self.watch.dead())
            })?;
            if w != Wake::Timeout || Instant::now() >= latest {
                return Ok((ms, jt, fenced));
            }
        }
    }
}

/// A successor's shadowing: its tally and the running process's outputs.
pub(super) struct Shadowing<'a> {
    pub(super) shadow: Shadow,
    pub(super) running: &'a Running,
    /// Woken by the running process's MotionState.
    pub(super) waiter: Waiter<'a>,
}

impl Shadowing<'_> {
    /// The running process's MotionState[k] and JointTargets[k], waited for
    /// at most `wait` (at least 20 ms).
    pub(super) fn running_outputs(
        &self,
        k: u64,
        wait: Duration,
    ) -> Result<(Option<MotionState>, Option<JointTargets>), BusError> {
        let mut ms = None;
        let mut jt = None;
        self.waiter
            .wait_until(Instant::now() + wait.max(Duration::from_millis(20)), || {
                Ok(self.running.take(k, &mut ms, &mut jt))
            })?;
        Ok((ms, jt))
    }
}

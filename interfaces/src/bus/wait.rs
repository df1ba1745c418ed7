//! Sleeping until a subscriber's topic is notified: an iceoryx2 WaitSet with
//! the listeners of one or more [`Subscriber`]s attached, and helpers that wait
//! for the message of a given cycle with a deadline.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSet as IoxWaitSet, WaitSetRunResult};

use super::timer::Deadline;
use super::{stop, BusError, HasHeader, Subscriber, Wakeable};
use crate::messages::{LogAck, Message};

/// Why [`Waiter::wait`] or [`Waiter::wait_until`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// An attached topic was notified ([`Waiter::wait`]; may be spurious, so
    /// receive and check), or the condition holds ([`Waiter::wait_until`]).
    Ready,
    /// The timeout or deadline passed first.
    Timeout,
    /// SIGINT or SIGTERM was received: the process should stop.
    Stop,
}

/// [`Waiter::wait_until`] for a process that sleeps on the clock instead of
/// a topic (its subscribers polled, so the publishers need not wake it):
/// calls `ready` now and then every `every` until it returns true,
/// `deadline` passes or a stop is requested.
pub fn poll_until<F>(deadline: Instant, every: Duration, mut ready: F) -> Result<Wake, BusError>
where
    F: FnMut() -> Result<bool, BusError>,
{
    loop {
        if ready()? {
            return Ok(Wake::Ready);
        }
        if stop::requested() {
            return Ok(Wake::Stop);
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(Wake::Timeout);
        }
        std::thread::sleep(every.min(deadline - now));
    }
}

/// Owns the iceoryx2 WaitSet that [`Waiter`]s attach to; make one with
/// [`super::Bus::waitset`]. It outlives its waiters:
/// `let ws = bus.waitset()?; let waiter = ws.waiter(&[&sensors])?;`.
pub struct WaitSet {
    inner: IoxWaitSet<ipc::Service>,
    /// Attached to each waiter: timeouts to the nanosecond.
    deadline: Deadline,
    instance: String,
}

impl WaitSet {
    pub(super) fn new(instance: &str) -> Result<Self, BusError> {
        let inner = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| wait_error(instance, e))?;
        Ok(Self {
            inner,
            deadline: Deadline::new().map_err(|e| wait_error(instance, e))?,
            instance: instance.to_owned(),
        })
    }

    /// Attaches the listeners of `subscribers` (of any message types). Use one
    /// waiter per wait set at a time: a second one's events would wake the
    /// first without being drained.
    pub fn waiter<'a>(&'a self, subscribers: &[&'a dyn Wakeable]) -> Result<Waiter<'a>, BusError> {
        let mut attached = Vec::with_capacity(subscribers.len());
        for s in subscribers {
            let listener = s.listener().ok_or_else(|| BusError::NotWakeable {
                topic: s.topic(),
                instance: self.instance.clone(),
            })?;
            let guard = self.inner.attach_notification(listener).map_err(|e| {
                wait_error(&self.instance, format!("attach {:?}: {e:?}", s.topic()))
            })?;
            attached.push(Attached {
                guard,
                listener,
                id: listener.id().value(),
            });
        }
        let timer = self
            .inner
            .attach_notification(&self.deadline)
            .map_err(|e| wait_error(&self.instance, format!("attach the timer: {e:?}")))?;
        Ok(Waiter {
            waitset: &self.inner,
            attached,
            timer: (timer, &self.deadline),
            instance: &self.instance,
        })
    }
}

struct Attached<'a> {
    guard: WaitSetGuard<'a, 'a, ipc::Service>,
    listener: &'a Listener<ipc::Service>,
    id: u128,
}

/// Sleeps until one of its subscribers' topics is notified, a timeout passes,
/// or a stop is requested. Never polls: the thread blocks in the WaitSet.
pub struct Waiter<'a> {
    waitset: &'a IoxWaitSet<ipc::Service>,
    attached: Vec<Attached<'a>>,
    /// The wait set's timer ([`Deadline`]).
    timer: (WaitSetGuard<'a, 'a, ipc::Service>, &'a Deadline),
    instance: &'a str,
}

impl Waiter<'_> {
    /// Blocks for at most `timeout` until an attached topic is notified. Every
    /// pending notification is consumed (otherwise the WaitSet would wake again
    /// at once); the messages stay in the subscribers.
    ///
    /// A timeout under 100 ms ends to the microsecond (the wait set's timer,
    /// [`Deadline`]); a longer one is rounded up to whole milliseconds
    /// (epoll). A notification wakes the waiter within microseconds
    /// regardless. Timeouts beyond `i32::MAX` ms (24.8 days) mean "no
    /// timeout".
    pub fn wait(&self, timeout: Duration) -> Result<Wake, BusError> {
        if stop::requested() {
            return Ok(Wake::Stop);
        }
        // iceoryx2 hands epoll the timeout as an i32 of ms, and only
        // Duration::MAX as "block".
        let timeout = if timeout >= Duration::from_millis(i32::MAX as u64) {
            Duration::MAX
        } else {
            timeout
        };
        // The timer's own wake-up is a timeout: it notifies no topic.
        let timeout = self
            .timer
            .1
            .prepare(timeout)
            .map_err(|e| wait_error(self.instance, e))?;
        let mut notified = false;
        let mut drain_error = None;
        let on_event = |id: WaitSetAttachmentId<ipc::Service>| {
            for a in self.attached.iter().filter(|a| id.has_event_from(&a.guard)) {
                notified = true;
                if let Err(e) = a.listener.try_wait(|_| {}) {
                    drain_error.get_or_insert(e);
                }
            }
            CallbackProgression::Continue
        };
        let result = self
            .waitset
            .wait_and_process_once_with_timeout(on_event, timeout)
            .map_err(|e| wait_error(self.instance, e))?;
        if let Some(e) = drain_error {
            return Err(wait_error(self.instance, format!("drain listener: {e:?}")));
        }
        Ok(match result {
            WaitSetRunResult::TerminationRequest => {
                stop::request();
                Wake::Stop
            }
            // A signal interrupted the wait: SIGINT/SIGTERM, or another one
            // (then a spurious wake-up).
            WaitSetRunResult::Interrupt if stop::requested() => Wake::Stop,
            WaitSetRunResult::Interrupt => Wake::Ready,
            _ if notified => Wake::Ready,
            _ => Wake::Timeout,
        })
    }

    /// Waits until `ready()` returns true, `deadline` passes or a stop is
    /// requested. `ready` is called first and after every wake-up; it is where
    /// the caller receives (e.g. with [`Subscriber::take_cycle`]).
    pub fn wait_until<F>(&self, deadline: Instant, mut ready: F) -> Result<Wake, BusError>
    where
        F: FnMut() -> Result<bool, BusError>,
    {
        loop {
            if ready()? {
                return Ok(Wake::Ready);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(Wake::Timeout);
            }
            if self.wait(deadline - now)? == Wake::Stop {
                return Ok(Wake::Stop);
            }
        }
    }

    /// Waits until a connected logger has acknowledged cycle `k` on
    /// `log_ack` ([`LogAck`]), `deadline` passes or a stop is requested,
    /// checking every 5 ms whether `log_ack` is attached or not. A logger that
    /// goes away (no publisher) does not hold the caller. `acked` keeps the
    /// highest cycle acknowledged, across calls.
    pub fn wait_for_log_ack(
        &self,
        log_ack: &Subscriber<LogAck>,
        k: u64,
        deadline: Instant,
        acked: &mut u64,
    ) -> Result<Wake, BusError> {
        loop {
            let slice = deadline.min(Instant::now() + Duration::from_millis(5));
            let wake = self.wait_until(slice, || {
                if let Some(a) = log_ack.latest()? {
                    *acked = (*acked).max(a.k);
                }
                Ok(*acked >= k || log_ack.publisher_count() == 0)
            })?;
            if wake != Wake::Timeout || Instant::now() >= deadline {
                return Ok(wake);
            }
        }
    }

    /// Waits at most `timeout` for the message of cycle `k` on `sub` (which
    /// must be attached), discarding older cycles. `None` on timeout or stop
    /// (see [`super::Bus::should_stop`]); [`BusError::CycleAhead`] if a later
    /// cycle arrives instead.
    pub fn recv_cycle<T>(
        &self,
        sub: &Subscriber<T>,
        k: u64,
        timeout: Duration,
    ) -> Result<Option<T>, BusError>
    where
        T: Message + HasHeader,
    {
        self.check_attached(sub)?;
        let mut got = None;
        self.wait_until(deadline_after(timeout), || {
            got = sub.take_cycle(k)?;
            Ok(got.is_some())
        })?;
        Ok(got)
    }

    /// Waits at most `timeout` for the next message on `sub` (which must be
    /// attached). `None` on timeout or stop.
    pub fn recv<T: Message>(
        &self,
        sub: &Subscriber<T>,
        timeout: Duration,
    ) -> Result<Option<T>, BusError> {
        self.check_attached(sub)?;
        let mut got = None;
        self.wait_until(deadline_after(timeout), || {
            got = sub.try_recv()?;
            Ok(got.is_some())
        })?;
        Ok(got)
    }

    fn check_attached(&self, sub: &dyn Wakeable) -> Result<(), BusError> {
        let id = sub.listener().map(|l| l.id().value());
        if self.attached.iter().any(|a| Some(a.id) == id) {
            Ok(())
        } else {
            Err(BusError::NotAttached {
                topic: sub.topic(),
                instance: self.instance.to_owned(),
            })
        }
    }
}

/// `now + timeout`, saturated so that `Duration::MAX` means "no deadline".
fn deadline_after(timeout: Duration) -> Instant {
    let now = Instant::now();
    now.checked_add(timeout)
        .or_else(|| now.checked_add(Duration::from_secs(100 * 365 * 86_400)))
        .unwrap_or(now)
}

fn wait_error(instance: &str, e: impl core::fmt::Debug) -> BusError {
    BusError::Wait {
        instance: instance.to_owned(),
        reason: format!("{e:?}"),
    }
}

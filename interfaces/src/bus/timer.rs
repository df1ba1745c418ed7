//! A precise timeout for a [`super::Waiter`]: iceoryx2's WaitSet waits in
//! `epoll_wait`, whose timeout it rounds up to the next whole millisecond, so
//! a 0.5 ms deadline (motion's StepPlan wait at 1 kHz) would fire after 1 ms.
//! A `timerfd` attached to the WaitSet beside the listeners wakes it to the
//! nanosecond (BENCHMARKS.md, "Real-time latency").

use core::cell::Cell;
use std::os::fd::{AsFd, AsRawFd};
use std::time::Duration;

use iceoryx2_bb_posix::file_descriptor::{FileDescriptor, FileDescriptorBased};
use iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing;
use nix::sys::time::TimeSpec;
use nix::sys::timerfd::{ClockId, Expiration, TimerFd, TimerFlags, TimerSetTimeFlags};

/// Timeouts at least this long keep epoll's whole milliseconds: rounding up
/// by less than 1 ms does not matter to them, and arming costs a syscall.
const PRECISE_BELOW: Duration = Duration::from_millis(100);

/// A one-shot monotonic timer that a WaitSet can wait on.
#[derive(Debug)]
pub(super) struct Deadline {
    timer: TimerFd,
    /// The timer's descriptor, not owned (the `TimerFd` closes it).
    fd: FileDescriptor,
    armed: Cell<bool>,
}

impl Deadline {
    pub(super) fn new() -> Result<Self, String> {
        let timer = TimerFd::new(
            ClockId::CLOCK_MONOTONIC,
            TimerFlags::TFD_NONBLOCK | TimerFlags::TFD_CLOEXEC,
        )
        .map_err(|e| format!("timerfd_create: {e}"))?;
        let fd = FileDescriptor::non_owning_new(timer.as_fd().as_raw_fd())
            .ok_or("timerfd: not a valid descriptor")?;
        Ok(Self {
            timer,
            fd,
            armed: Cell::new(false),
        })
    }

    /// Before a wait of `timeout`: arms the timer when epoll's milliseconds
    /// would be late by a part of it that matters, else disarms it. Returns
    /// the timeout to hand epoll (a backstop 1 ms after the timer's). Arming
    /// or disarming also clears an expiry of the last wait.
    pub(super) fn prepare(&self, timeout: Duration) -> Result<Duration, String> {
        if timeout < PRECISE_BELOW && !timeout.subsec_nanos().is_multiple_of(1_000_000) {
            self.timer
                .set(
                    Expiration::OneShot(TimeSpec::from_duration(
                        timeout.max(Duration::from_nanos(1)),
                    )),
                    TimerSetTimeFlags::empty(),
                )
                .map_err(|e| format!("timerfd_settime: {e}"))?;
            self.armed.set(true);
            return Ok(timeout + Duration::from_millis(1));
        }
        if self.armed.replace(false) {
            self.timer
                .unset()
                .map_err(|e| format!("timerfd_settime: {e}"))?;
        }
        Ok(timeout)
    }
}

impl FileDescriptorBased for Deadline {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for Deadline {}

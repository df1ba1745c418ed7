//! Stop requests: SIGINT and SIGTERM.
//!
//! iceoryx2 installs a handler that records SIGINT and SIGTERM (and other
//! non-fatal signals) instead of letting them end the process, and reports a
//! recorded signal once. The bus latches it here, process-wide, so every
//! check after the signal sees it. Consequence: a process that uses the bus
//! must check [`requested`] (or [`super::Bus::should_stop`], or a
//! [`super::Wake::Stop`]) in its loop, or SIGINT will not end it.

use core::sync::atomic::{AtomicBool, Ordering};

use iceoryx2_bb_posix::signal::SignalHandler;

static STOP: AtomicBool = AtomicBool::new(false);

/// True once SIGINT or SIGTERM was received (or [`request`] was called).
/// Cheap: an atomic load, plus one of iceoryx2's while no stop is latched.
pub fn requested() -> bool {
    if STOP.load(Ordering::Relaxed) {
        return true;
    }
    if SignalHandler::termination_requested() {
        request();
        return true;
    }
    false
}

/// Latches a stop request, as if SIGTERM had been received: every waiter of
/// this process returns [`super::Wake::Stop`] from now on.
pub fn request() {
    STOP.store(true, Ordering::Relaxed);
}

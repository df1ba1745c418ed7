//! The cycle loop of a layer process, in the shape of copper-rs's task
//! lifecycle (new, start, process, stop): the caller builds the [`Task`]
//! (new); [`run`] opens its ports (start), waits for the input of each cycle
//! k, hands it to [`Task::process`] and publishes the output, and calls
//! [`Task::stop`] once a stop is requested (SIGINT/SIGTERM).
//!
//! A scenario's `delay` fault ([`DelayFaults`]) is applied here: the output
//! of a cycle in its window is published `delay_ms` after the cycle's
//! Sensors were ([`hold`]).
//!
//! ```no_run
//! use capstep_interfaces::bus::node::{self, Task};
//! use capstep_interfaces::bus::{Bus, BusError, InstanceName};
//! use capstep_interfaces::{Sensors, State};
//!
//! struct Echo;
//! impl Task for Echo {
//!     type Input = Sensors;
//!     type Output = State;
//!     type Ports = ();
//!     fn start(&mut self, _: &Bus) -> Result<(), BusError> {
//!         Ok(())
//!     }
//!     fn ready(&self, _: &Bus) {}
//!     fn process(&mut self, _: &(), s: &Sensors) -> State {
//!         State { header: s.header, ..State::default() }
//!     }
//! }
//!
//! # fn main() -> Result<(), BusError> {
//! let bus = Bus::open(&InstanceName::default(), "estimator")?;
//! node::run(&bus, &mut Echo, &Default::default())
//! # }
//! ```

use std::time::Duration;

use super::{stop, Bus, BusError, HasHeader, Subscriber, Waiter};
use crate::messages::{Header, Message};
use crate::scenario::DelayFaults;

/// How often a wait for the next input re-checks for a stop request.
pub const RECHECK: Duration = Duration::from_secs(1);

/// One layer in a process: the input of cycle k in, its output out.
pub trait Task {
    /// The message that starts cycle k: [`run`] waits for it.
    type Input: Message;
    /// The message of cycle k that [`run`] publishes.
    type Output: Message;
    /// The task's other ports (e.g. polled subscribers), from [`Task::start`].
    type Ports;

    /// Opens the other ports: after the input's subscriber, before the
    /// output's publisher.
    fn start(&mut self, bus: &Bus) -> Result<Self::Ports, BusError>;
    /// Every port is open: logs the `ready` line the launcher waits for.
    fn ready(&self, bus: &Bus);
    /// Cycle k: the output for the input.
    fn process(&mut self, ports: &Self::Ports, input: &Self::Input) -> Self::Output;
    /// The loop has ended on a stop request.
    fn stop(&mut self, _ports: &Self::Ports) {}
}

/// Runs `task` on `bus` until a stop is requested: every input received is
/// processed and its output published, in order (late by `delay`'s faults).
pub fn run<T: Task>(bus: &Bus, task: &mut T, delay: &DelayFaults) -> Result<(), BusError>
where
    T::Input: HasHeader,
{
    let input = bus.subscriber::<T::Input>()?;
    let ports = task.start(bus)?;
    let output = bus.publisher::<T::Output>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&input])?;
    task.ready(bus);
    while let Some(msg) = next_input(&waiter, &input)? {
        let out = task.process(&ports, &msg);
        hold(delay, msg.header());
        output.publish(&out)?;
    }
    task.stop(&ports);
    Ok(())
}

/// Waits for the next message on `input` (attached to `waiter`), checking
/// for a stop request at least every [`RECHECK`]; `None` once one is.
pub fn next_input<T: Message>(
    waiter: &Waiter<'_>,
    input: &Subscriber<T>,
) -> Result<Option<T>, BusError> {
    while !stop::requested() {
        if let Some(m) = waiter.recv(input, RECHECK)? {
            return Ok(Some(m));
        }
    }
    Ok(None)
}

/// A `delay` fault: sleeps until `delay_ms` after the cycle's Sensors were
/// published (`header.stamp_ns`), if the cycle is in a fault's window. Late
/// by the delay, not by the sum of the delays of the cycles before it.
pub fn hold(delay: &DelayFaults, header: &Header) {
    let Some(d) = delay.delay_at(header.t) else {
        return;
    };
    let due = header.stamp_ns.saturating_add(d.as_nanos() as u64);
    let now = super::monotonic_ns();
    if due > now {
        std::thread::sleep(Duration::from_nanos(due - now));
    }
}

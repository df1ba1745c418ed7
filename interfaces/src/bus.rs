//! The bus: how capstep's processes talk, a small layer over iceoryx2 0.10.
//!
//! - Every topic of an instance is the pair of iceoryx2 services (a
//!   publish-subscribe one for the data, an event one for wake-ups) named
//!   `capstep/<instance>/<T::TOPIC>`; see [`InstanceName`].
//! - [`Publisher::publish`] sends a sample and notifies the topic's event
//!   service; a [`Waiter`] sleeps in an iceoryx2 WaitSet on the listeners of
//!   its subscribers until one is notified, a timeout passes, or SIGINT/SIGTERM
//!   arrives. No sleeps, no polling.
//! - Service limits come from [`TopicOptions::of`] for every opener, so the
//!   service is the same whoever creates it.
//! - [`Bus::open`] removes the resources of dead processes (e.g. SIGKILLed
//!   ones) first, so a relaunch of the same instance starts clean.
//!
//! One cycle of a layer (here the estimator):
//!
//! ```no_run
//! use std::time::Duration;
//! use capstep_interfaces::bus::{Bus, InstanceName};
//! use capstep_interfaces::{Sensors, State};
//!
//! # fn main() -> Result<(), capstep_interfaces::bus::BusError> {
//! let bus = Bus::open(&InstanceName::default(), "estimator")?;
//! let sensors = bus.subscriber::<Sensors>()?;
//! let state = bus.publisher::<State>()?;
//! let ws = bus.waitset()?;
//! let waiter = ws.waiter(&[&sensors])?;
//! while !bus.should_stop() {
//!     let Some(s) = waiter.recv(&sensors, Duration::from_secs(1))? else {
//!         continue; // timeout or stop
//!     };
//!     state.publish(&State { header: s.header, ..State::default() })?;
//! }
//! # Ok(())
//! # }
//! ```
//!
//! [`node::run`] is this loop for a [`node::Task`].

mod error;
mod name;
pub mod node;
mod port;
pub mod probe;
mod stop;
mod timer;
mod topic;
mod wait;

pub use error::BusError;
pub use name::{InstanceName, DEFAULT_INSTANCE, MAX_INSTANCE_LEN, ROOT};
pub use port::{Publisher, PublisherId, Subscriber, Wakeable};
pub use stop::{request as request_stop, requested as stop_requested};
pub use topic::{visit_topic, HasHeader, TopicOptions, TopicVisitor};
pub use wait::{poll_until, WaitSet, Waiter, Wake};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::messages::Message;

/// This process's connection to the bus of one instance: an iceoryx2 node
/// named `capstep/<instance>/<role>`. Ports made from it are independent
/// values; the bus need not outlive them.
pub struct Bus {
    node: Node<ipc::Service>,
    instance: InstanceName,
}

impl Bus {
    /// Joins `instance` as a process with `role` (e.g. "simulator"; same naming
    /// rules as instances). Removes the stale resources of dead nodes of every
    /// instance first, and installs the SIGINT/SIGTERM handling of
    /// [`Bus::should_stop`].
    pub fn open(instance: &InstanceName, role: &str) -> Result<Self, BusError> {
        let node_name = instance.node_name(role)?;
        quiet_default_config();
        let node_error = |e: &dyn core::fmt::Debug| BusError::Node {
            node: node_name.clone(),
            reason: format!("{e:?}"),
        };
        let name = NodeName::new(&node_name).map_err(|e| node_error(&e))?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| node_error(&e))?;
        // iceoryx2's default config also cleans up on node creation; this call
        // keeps the guarantee when a config file turns that off.
        let cleanup = node.try_cleanup_dead_nodes();
        if cleanup.cleanups > 0 {
            tracing::info!(node = %node_name, removed = cleanup.cleanups, "removed resources of dead bus nodes");
        }
        if cleanup.failed_cleanups > 0 {
            tracing::warn!(node = %node_name, failed = cleanup.failed_cleanups, "could not remove resources of some dead bus nodes");
        }
        // Installs iceoryx2's signal capture now rather than at the first wait,
        // so a SIGINT during start-up is a stop request too.
        let _ = stop::requested();
        Ok(Self {
            node,
            instance: instance.clone(),
        })
    }

    pub fn instance(&self) -> &InstanceName {
        &self.instance
    }

    /// System-wide identity of this process's node.
    pub fn node_id(&self) -> u128 {
        self.node.id().value()
    }

    /// A publisher of `T` on `capstep/<instance>/<T::TOPIC>`.
    pub fn publisher<T: Message>(&self) -> Result<Publisher<T>, BusError> {
        Publisher::new(&self.node, &self.instance)
    }

    /// A subscriber of `T` on `capstep/<instance>/<T::TOPIC>`. It receives
    /// what is published from now on, plus the last sample of each live
    /// publisher (history).
    pub fn subscriber<T: Message>(&self) -> Result<Subscriber<T>, BusError> {
        Subscriber::new(&self.node, &self.instance, true)
    }

    /// A subscriber without a listener, for a topic the process only polls
    /// (it waits on another one): the topic's publishers do not notify it,
    /// which saves them a wake-up syscall per message. It cannot be attached
    /// to a waiter ([`BusError::NotWakeable`]).
    pub fn polled_subscriber<T: Message>(&self) -> Result<Subscriber<T>, BusError> {
        Subscriber::new(&self.node, &self.instance, false)
    }

    /// A wait set to attach subscribers to; see [`WaitSet::waiter`].
    pub fn waitset(&self) -> Result<WaitSet, BusError> {
        WaitSet::new(self.instance.as_str())
    }

    /// True once SIGINT or SIGTERM was received: leave the loop and exit.
    pub fn should_stop(&self) -> bool {
        stop::requested()
    }
}

/// Loads iceoryx2's global config (a file if there is one, else defaults)
/// without its warning that no file was found, and sets iceoryx2's log level
/// to `IOX2_LOG_LEVEL`, or to warnings and worse.
fn quiet_default_config() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        set_log_level(LogLevel::Error);
        let _ = Config::global_config();
        set_log_level_from_env_or(LogLevel::Warn);
    });
}

/// A process on the bus, as listed by [`nodes`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// `capstep/<instance>/<role>`.
    pub name: String,
    pub pid: i32,
    /// False for a process that ended without cleaning up (e.g. SIGKILL) and
    /// whose resources nobody has removed yet.
    pub alive: bool,
}

/// The nodes of `instance` known to iceoryx2 on this machine.
pub fn nodes(instance: &InstanceName) -> Result<Vec<NodeInfo>, BusError> {
    quiet_default_config();
    let mut out = Vec::new();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        let (details, alive) = match &state {
            NodeState::Alive(v) => (v.details(), true),
            NodeState::Dead(v) => (v.details(), false),
            _ => return CallbackProgression::Continue,
        };
        if let Some(d) = details {
            let name = d.name().as_str().to_owned();
            if instance.owns_node(&name) {
                out.push(NodeInfo {
                    name,
                    pid: d.process_id().value(),
                    alive,
                });
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::Node {
        node: instance.service_name("*"),
        reason: format!("{e:?}"),
    })?;
    Ok(out)
}

#[cfg(test)]
mod tests;

/// CLOCK_MONOTONIC now, ns (the clock of [`crate::Header::stamp_ns`]); 0 if
/// the clock cannot be read.
pub fn monotonic_ns() -> u64 {
    use iceoryx2_bb_posix::clock::{ClockType, Time};
    Time::now_with_clock(ClockType::Monotonic)
        .map(|t| t.seconds() * 1_000_000_000 + u64::from(t.nanoseconds()))
        .unwrap_or(0)
}

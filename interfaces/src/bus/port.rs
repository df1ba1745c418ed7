//! Publishers and subscribers of one topic. Each pairs an iceoryx2 data port
//! with a port of the topic's event service: a publisher notifies after every
//! send, a subscriber's listener is what a [`super::Waiter`] sleeps on.

use core::cell::{Cell, OnceCell};
use core::fmt;
use std::time::Instant;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use super::{BusError, HasHeader, InstanceName, TopicOptions};
use crate::messages::Message;

/// System-wide identity of a publisher port: [`Subscriber::try_recv_from`]
/// tells which publisher sent a sample (e.g. the old or the new motion process
/// during a hot-swap).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PublisherId(pub u128);

impl fmt::Display for PublisherId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:032x}", self.0)
    }
}

/// Opens (or creates) the publish-subscribe service of `T` with the options of
/// [`TopicOptions::of`], the same for every opener.
fn pubsub<T: Message>(
    node: &Node<ipc::Service>,
    instance: &InstanceName,
) -> Result<PubSubFactory<ipc::Service, T, ()>, BusError> {
    let o = TopicOptions::of(T::TOPIC);
    node.service_builder(&service_name::<T>(instance, "publish-subscribe")?)
        .publish_subscribe::<T>()
        .max_publishers(o.max_publishers)
        .max_subscribers(o.max_subscribers)
        .max_nodes(o.max_nodes)
        .subscriber_max_buffer_size(o.subscriber_buffer)
        .history_size(o.history)
        .subscriber_max_borrowed_samples(o.borrowed_samples)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| service_error::<T>(instance, "publish-subscribe", e))
}

/// Opens (or creates) the event service of `T`, with room for one notifier per
/// publisher and one listener per subscriber.
fn event<T: Message>(
    node: &Node<ipc::Service>,
    instance: &InstanceName,
) -> Result<EventFactory<ipc::Service>, BusError> {
    let o = TopicOptions::of(T::TOPIC);
    node.service_builder(&service_name::<T>(instance, "event")?)
        .event()
        .max_notifiers(o.max_publishers)
        .max_listeners(o.max_subscribers)
        .max_nodes(o.max_nodes)
        .open_or_create()
        .map_err(|e| service_error::<T>(instance, "event", e))
}

fn service_name<T: Message>(
    instance: &InstanceName,
    pattern: &'static str,
) -> Result<ServiceName, BusError> {
    let name = instance.service_name(T::TOPIC);
    ServiceName::new(&name).map_err(|e| service_error::<T>(instance, pattern, e))
}

fn service_error<T: Message>(
    instance: &InstanceName,
    pattern: &'static str,
    e: impl fmt::Debug,
) -> BusError {
    BusError::Service {
        topic: T::TOPIC,
        instance: instance.to_string(),
        pattern,
        reason: format!("{e:?}"),
    }
}

fn port_error<T: Message>(instance: &str, port: &'static str, e: impl fmt::Debug) -> BusError {
    BusError::Port {
        topic: T::TOPIC,
        instance: instance.to_owned(),
        port,
        reason: format!("{e:?}"),
    }
}

fn transfer_error<T: Message>(instance: &str, op: &'static str, e: impl fmt::Debug) -> BusError {
    BusError::Transfer {
        topic: T::TOPIC,
        instance: instance.to_owned(),
        op,
        reason: format!("{e:?}"),
    }
}

/// Publishes `T` on `capstep/<instance>/<T::TOPIC>` and wakes its subscribers.
///
/// A sample lives in its publisher's shared memory: if the publishing process
/// exits before a subscriber has taken it, the subscriber never sees it. A
/// tool that sends one request keeps the publisher until it has been
/// received (see [`Publisher::connect_late_subscribers`]).
pub struct Publisher<T: Message> {
    port: IoxPublisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    service: PubSubFactory<ipc::Service, T, ()>,
    events: EventFactory<ipc::Service>,
    instance: String,
}

impl<T: Message> Publisher<T> {
    pub(super) fn new(
        node: &Node<ipc::Service>,
        instance: &InstanceName,
    ) -> Result<Self, BusError> {
        let service = pubsub::<T>(node, instance)?;
        let events = event::<T>(node, instance)?;
        let i = instance.as_str();
        Ok(Self {
            port: service
                .publisher_builder()
                .create()
                .map_err(|e| port_error::<T>(i, "publisher", e))?,
            notifier: events
                .notifier_builder()
                .create()
                .map_err(|e| port_error::<T>(i, "notifier", e))?,
            service,
            events,
            instance: i.to_owned(),
        })
    }

    /// Sends a copy of `msg` to every subscriber, then notifies the topic's
    /// event service so that their waiters wake. Returns the number of
    /// subscribers the sample was delivered to.
    pub fn publish(&self, msg: &T) -> Result<usize, BusError> {
        let i = &self.instance;
        let sample = self
            .port
            .loan_uninit()
            .map_err(|e| transfer_error::<T>(i, "loan", e))?;
        let delivered = sample
            .write_payload(*msg)
            .send()
            .map_err(|e| transfer_error::<T>(i, "send", e))?;
        self.notifier
            .notify()
            .map_err(|e| transfer_error::<T>(i, "notify", e))?;
        Ok(delivered)
    }

    /// Connects subscribers that appeared since the last publish, hands them
    /// the history (the last sample) and wakes them. A publisher connects new
    /// subscribers on every publish anyway; one that publishes rarely (a
    /// request, a latched value) calls this while it waits, so that a late
    /// subscriber gets the last sample. Wakes every subscriber of the topic.
    pub fn connect_late_subscribers(&self) -> Result<(), BusError> {
        let i = &self.instance;
        self.port
            .update_connections()
            .map_err(|e| transfer_error::<T>(i, "connect", e))?;
        self.notifier
            .notify()
            .map_err(|e| transfer_error::<T>(i, "notify", e))?;
        Ok(())
    }

    /// This publisher's identity, as [`Subscriber::try_recv_from`] reports it.
    pub fn id(&self) -> PublisherId {
        PublisherId(self.port.id().value())
    }

    /// Subscribers currently connected to the topic (in any process).
    pub fn subscriber_count(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Listeners each publish notifies (the wakeable subscribers, in any
    /// process).
    pub fn listener_count(&self) -> usize {
        self.events.dynamic_config().number_of_listeners()
    }
}

/// Receives `T` from `capstep/<instance>/<T::TOPIC>`. Every received sample is
/// copied out, so nothing stays borrowed from the publisher.
pub struct Subscriber<T: Message> {
    port: IoxSubscriber<ipc::Service, T, ()>,
    /// Empty for a polled subscriber ([`super::Bus::polled_subscriber`])
    /// until [`Subscriber::make_wakeable`].
    listener: OnceCell<Listener<ipc::Service>>,
    service: PubSubFactory<ipc::Service, T, ()>,
    events: EventFactory<ipc::Service>,
    /// A message taken from the port but not yet handed out (see
    /// [`BusError::CycleAhead`]).
    pending: Cell<Option<(T, PublisherId)>>,
    instance: String,
}

impl<T: Message> Subscriber<T> {
    /// A subscriber with a listener when `wakeable`; without one, the topic's
    /// publishers do not notify it and it cannot be waited on.
    pub(super) fn new(
        node: &Node<ipc::Service>,
        instance: &InstanceName,
        wakeable: bool,
    ) -> Result<Self, BusError> {
        let o = TopicOptions::of(T::TOPIC);
        let service = pubsub::<T>(node, instance)?;
        let events = event::<T>(node, instance)?;
        let i = instance.as_str();
        let s = Self {
            port: service
                .subscriber_builder()
                .buffer_size(o.subscriber_buffer)
                .create()
                .map_err(|e| port_error::<T>(i, "subscriber", e))?,
            listener: OnceCell::new(),
            service,
            events,
            pending: Cell::new(None),
            instance: i.to_owned(),
        };
        if wakeable {
            s.make_wakeable()?;
        }
        Ok(s)
    }

    /// Gives a polled subscriber its listener: from now on the topic's
    /// publishers notify it and it can be attached to a waiter. Messages
    /// already received stay; a notification sent before is not replayed,
    /// so look with [`Subscriber::try_recv`] before the first wait. A no-op
    /// on a wakeable subscriber.
    pub fn make_wakeable(&self) -> Result<(), BusError> {
        if self.listener.get().is_none() {
            let l = self
                .events
                .listener_builder()
                .create()
                .map_err(|e| port_error::<T>(&self.instance, "listener", e))?;
            let _ = self.listener.set(l);
        }
        Ok(())
    }

    /// The oldest message not yet received and the publisher that sent it, or
    /// `None` when there is none. Never blocks.
    pub fn try_recv_from(&self) -> Result<Option<(T, PublisherId)>, BusError> {
        if let Some(p) = self.pending.take() {
            return Ok(Some(p));
        }
        let sample = self
            .port
            .receive()
            .map_err(|e| transfer_error::<T>(&self.instance, "receive", e))?;
        Ok(sample.map(|s| (*s.payload(), PublisherId(s.origin().value()))))
    }

    /// The oldest message not yet received, or `None`. Never blocks.
    pub fn try_recv(&self) -> Result<Option<T>, BusError> {
        Ok(self.try_recv_from()?.map(|(m, _)| m))
    }

    /// Receives everything pending and returns the newest message, or `None`
    /// when nothing was pending (e.g. to latch the latest request).
    pub fn latest(&self) -> Result<Option<T>, BusError> {
        let mut last = None;
        while let Some(m) = self.try_recv()? {
            last = Some(m);
        }
        Ok(last)
    }

    /// The message of cycle `k` if it has arrived, discarding messages of
    /// earlier cycles; `None` when it has not arrived yet. Never blocks.
    ///
    /// A message of a later cycle is kept for the next call and reported as
    /// [`BusError::CycleAhead`].
    pub fn take_cycle(&self, k: u64) -> Result<Option<T>, BusError>
    where
        T: HasHeader,
    {
        while let Some((m, origin)) = self.try_recv_from()? {
            let got = m.header().k;
            if got == k {
                return Ok(Some(m));
            }
            if got > k {
                self.pending.set(Some((m, origin)));
                return Err(BusError::CycleAhead {
                    topic: T::TOPIC,
                    instance: self.instance.clone(),
                    want: k,
                    got,
                });
            }
        }
        Ok(None)
    }

    /// The message of cycle `k` when it is known to have been sent, because a
    /// message made from it has arrived (StepPlan[k] from State[k]). iceoryx2
    /// delivers a sample to its subscribers one after another, so a
    /// preempted publisher can leave this subscriber without it while
    /// another has already answered. Polls until it lands, `deadline` passes
    /// or the topic has no publisher.
    pub fn take_cycle_sent(&self, k: u64, deadline: Instant) -> Result<Option<T>, BusError>
    where
        T: HasHeader,
    {
        loop {
            if let Some(m) = self.take_cycle(k)? {
                return Ok(Some(m));
            }
            if Instant::now() >= deadline || self.publisher_count() == 0 {
                return Ok(None);
            }
            std::thread::yield_now();
        }
    }

    /// Consumes the pending notifications of the topic without blocking; its
    /// messages stay. For a subscriber not always slept on: a later wait is
    /// not woken by old notifications, and they do not pile up meanwhile.
    pub fn clear_notifications(&self) -> Result<(), BusError> {
        if let Some(l) = self.listener.get() {
            l.try_wait(|_| {})
                .map_err(|e| transfer_error::<T>(&self.instance, "clear notifications", e))?;
        }
        Ok(())
    }

    /// Publishers currently connected to the topic (in any process).
    pub fn publisher_count(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// Listeners each publish of the topic notifies (its wakeable
    /// subscribers, in any process).
    pub fn listener_count(&self) -> usize {
        self.events.dynamic_config().number_of_listeners()
    }
}

/// What a [`super::Waiter`] needs of a subscriber of any message type.
pub trait Wakeable {
    /// The topic, for error messages.
    fn topic(&self) -> &'static str;
    /// The listener of the topic's event service; `None` for a polled
    /// subscriber.
    #[doc(hidden)]
    fn listener(&self) -> Option<&Listener<ipc::Service>>;
}

impl<T: Message> Wakeable for Subscriber<T> {
    fn topic(&self) -> &'static str {
        T::TOPIC
    }
    fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.get()
    }
}

//! Per-topic facts the bus needs: the service limits (one place for all
//! openers), reading a cycle message's [`Header`], and dispatch from a topic
//! name to its message type.

use super::BusError;
use crate::messages::*;

/// The limits of a topic's services. iceoryx2 fixes them when the first process
/// creates a service and later openers must ask for no more, so every process
/// takes them from [`TopicOptions::of`] and nowhere else: whoever opens first,
/// the service is the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicOptions {
    /// Publishers at once: the regular one, a hot-swapped replacement beside it,
    /// and tools.
    pub max_publishers: usize,
    /// Subscribers at once: consumers, logger, `capstep echo`, tests.
    pub max_subscribers: usize,
    /// Processes that may hold a port of the service at once.
    pub max_nodes: usize,
    /// Samples each subscriber can hold before the oldest is dropped (safe
    /// overflow: a stuck subscriber never blocks a publisher).
    pub subscriber_buffer: usize,
    /// Samples a late subscriber receives on connection, from each live
    /// publisher (the last Command, the last request).
    pub history: usize,
    /// Samples a subscriber may borrow at once; the bus copies each sample out
    /// on receipt, so one is enough.
    pub borrowed_samples: usize,
}

impl TopicOptions {
    /// Cycle topics: 512 buffered samples are 0.5 s of lag at 1 kHz, so a
    /// logger that falls behind in lockstep catches up without a drop.
    pub const CYCLE: Self = Self {
        max_publishers: 4,
        max_subscribers: 16,
        max_nodes: 32,
        subscriber_buffer: 512,
        history: 1,
        borrowed_samples: 2,
    };

    /// Requests from tools (`capstep cmd`, `capstep push`), the hot-swap
    /// handshake and the launcher's process events: rare, small.
    pub const REQUEST: Self = Self {
        subscriber_buffer: 16,
        ..Self::CYCLE
    };

    /// The options of `topic`.
    pub fn of(topic: &str) -> Self {
        match topic {
            t if t == CommandRequest::TOPIC
                || t == PushRequest::TOPIC
                || t == Handover::TOPIC
                || t == ProcessEvent::TOPIC =>
            {
                Self::REQUEST
            }
            _ => Self::CYCLE,
        }
    }
}

/// A cycle message: one that carries the [`Header`] of the cycle it belongs to.
/// [`CommandRequest`] and [`PushRequest`] are not cycle messages.
pub trait HasHeader {
    fn header(&self) -> &Header;
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! has_header {
    ($($ty:ty),* $(,)?) => {$(
        impl HasHeader for $ty {
            fn header(&self) -> &Header { &self.header }
            fn header_mut(&mut self) -> &mut Header { &mut self.header }
        }
    )*};
}

has_header!(
    Sensors,
    Command,
    Push,
    State,
    StepPlan,
    JointTargets,
    MotionState,
    GroundTruth
);

/// Code generic over the message type, chosen at run time by topic name (see
/// [`visit_topic`]); e.g. `capstep echo` and the logger.
pub trait TopicVisitor {
    type Output;
    fn visit<T: Message>(self) -> Self::Output;
}

/// Calls `visitor.visit::<T>()` with the message type `T` of `topic`.
pub fn visit_topic<V: TopicVisitor>(topic: &str, visitor: V) -> Result<V::Output, BusError> {
    macro_rules! dispatch {
        ($($ty:ty),*) => {
            $(if topic == <$ty>::TOPIC { return Ok(visitor.visit::<$ty>()); })*
        };
    }
    dispatch!(
        Sensors,
        Command,
        Push,
        State,
        StepPlan,
        JointTargets,
        MotionState,
        GroundTruth,
        CommandRequest,
        PushRequest
    );
    Err(BusError::UnknownTopic {
        name: topic.to_owned(),
        known: TOPICS.join(", "),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    struct TopicOf;
    impl TopicVisitor for TopicOf {
        type Output = (&'static str, usize);
        fn visit<T: Message>(self) -> Self::Output {
            (T::TOPIC, core::mem::size_of::<T>())
        }
    }

    #[test]
    fn every_topic_dispatches_to_its_own_type() {
        for name in TOPICS {
            let (topic, size) = visit_topic(name, TopicOf).unwrap();
            assert_eq!(topic, *name);
            assert!(size >= 32, "{name}: {size} bytes");
        }
        assert_eq!(
            visit_topic("sensors", TopicOf).unwrap().1,
            core::mem::size_of::<Sensors>()
        );
        let err = visit_topic("nope", TopicOf).unwrap_err().to_string();
        assert!(
            err.contains("\"nope\"") && err.contains("joint_targets"),
            "{err}"
        );
    }

    #[test]
    fn options_meet_capsteps_needs() {
        for name in TOPICS {
            let o = TopicOptions::of(name);
            assert!(o.max_publishers >= 4 && o.max_subscribers >= 16, "{name}");
            assert!(
                o.max_nodes >= o.max_publishers + o.max_subscribers,
                "{name}"
            );
            assert!(o.history >= 1, "{name}");
        }
        assert_eq!(TopicOptions::of(Sensors::TOPIC).subscriber_buffer, 512);
        assert_eq!(
            TopicOptions::of(CommandRequest::TOPIC),
            TopicOptions::REQUEST
        );
    }

    #[test]
    fn header_is_read_and_written_generically() {
        fn bump<T: HasHeader>(m: &mut T) -> u64 {
            m.header_mut().k += 1;
            m.header().k
        }
        let mut s = State::default();
        s.header.k = 41;
        assert_eq!(bump(&mut s), 42);
        assert_eq!(s.header.k, 42);
    }
}

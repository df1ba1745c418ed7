//! The one error type of the bus, with the topic and instance it concerns.

/// A failure on the bus. iceoryx2's own error is kept as text in `reason`, so
/// callers need not depend on iceoryx2's types.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BusError {
    /// An instance or role name breaks the naming rules.
    #[error("invalid {kind} name {name:?}: {reason}")]
    InvalidName {
        kind: &'static str,
        name: String,
        reason: &'static str,
    },
    /// A topic name that is not in [`crate::TOPICS`].
    #[error("unknown topic {name:?} (known topics: {known})")]
    UnknownTopic { name: String, known: String },
    /// The iceoryx2 node of this process could not be created or listed.
    #[error("bus node {node:?}: {reason}")]
    Node { node: String, reason: String },
    /// A service (the topic's publish-subscribe or event service) could not be
    /// opened or created, e.g. because another version of capstep created it
    /// with a different message layout.
    #[error(
        "topic {topic:?} of instance {instance:?}: cannot open the {pattern} service: {reason}"
    )]
    Service {
        topic: &'static str,
        instance: String,
        pattern: &'static str,
        reason: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created,
    /// e.g. because the service's limit of such ports is reached.
    #[error("topic {topic:?} of instance {instance:?}: cannot create a {port}: {reason}")]
    Port {
        topic: &'static str,
        instance: String,
        port: &'static str,
        reason: String,
    },
    /// Sending, notifying or receiving failed.
    #[error("topic {topic:?} of instance {instance:?}: {op} failed: {reason}")]
    Transfer {
        topic: &'static str,
        instance: String,
        op: &'static str,
        reason: String,
    },
    /// The wait set could not be created, attached to, or waited on.
    #[error("instance {instance:?}: wait set: {reason}")]
    Wait { instance: String, reason: String },
    /// A subscriber was waited on with a [`super::Waiter`] it is not attached to.
    #[error(
        "topic {topic:?} of instance {instance:?}: the subscriber is not attached to this waiter"
    )]
    NotAttached {
        topic: &'static str,
        instance: String,
    },
    /// A polled subscriber (no listener) was given to a waiter.
    #[error("topic {topic:?} of instance {instance:?}: a polled subscriber cannot be waited on")]
    NotWakeable {
        topic: &'static str,
        instance: String,
    },
    /// Waiting for cycle `want`, a message of the later cycle `got` arrived: the
    /// cycle `want` was skipped by its publisher. The message of `got` is kept
    /// and is the next one the subscriber returns.
    #[error(
        "topic {topic:?} of instance {instance:?}: waiting for cycle {want}, cycle {got} arrived"
    )]
    CycleAhead {
        topic: &'static str,
        instance: String,
        want: u64,
        got: u64,
    },
}

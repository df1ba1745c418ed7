//! The contract between capstep's processes: message structs, topic names,
//! scenario and config types, and (feature `bus`, on by default) the bus, a
//! thin wrapper over iceoryx2. A layer's pure core needs only the data:
//! `default-features = false`.

#[cfg(feature = "bus")]
pub mod bus;
pub mod config;
pub mod exit;
pub mod messages;
pub mod scenario;

pub use messages::*;

//! The contract between capstep's processes: message structs, topic names and
//! the bus (a thin wrapper over iceoryx2).

pub mod bus;
pub mod config;
pub mod exit;
pub mod messages;
pub mod scenario;

pub use messages::*;

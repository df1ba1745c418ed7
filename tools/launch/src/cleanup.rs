//! Leaving nothing behind on the bus: before and after a run, the resources
//! of dead nodes (e.g. a SIGKILLed child) are removed by joining the bus
//! once (`Bus::open` cleans up dead nodes), then the nodes of the instance
//! still listed are returned.

use capstep_interfaces::bus::{self, Bus, InstanceName, NodeInfo};

/// Removes stale bus resources and lists the nodes of `instance` that
/// remain (alive, or dead and not removable).
pub fn clean_instance(instance: &str) -> Result<Vec<NodeInfo>, String> {
    let i = InstanceName::new(instance).map_err(|e| e.to_string())?;
    drop(Bus::open(&i, "launcher-cleanup").map_err(|e| format!("bus cleanup: {e}"))?);
    bus::nodes(&i).map_err(|e| format!("bus cleanup: {e}"))
}

/// `capstep/x/balance (pid 12, alive)`, for messages.
pub fn describe_node(n: &NodeInfo) -> String {
    format!(
        "{} (pid {}, {})",
        n.name,
        n.pid,
        if n.alive {
            "alive"
        } else {
            "dead, not removable"
        }
    )
}

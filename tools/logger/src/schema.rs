//! Names shared by the log's writer and its readers: the MCAP topic of a bus
//! topic, and the schema name JSON logs used (logs written before the switch
//! to ROS 2 CDR, see [`super::ros2`]; `capstep replay`, `--verify` and `plot`
//! still read them).

use capstep_interfaces::Message;

/// MCAP topic of a capstep bus topic: `/<topic>`, e.g. `/sensors`.
pub fn mcap_topic(bus_topic: &str) -> String {
    format!("/{bus_topic}")
}

/// Schema name of message `T` in a JSON log: `capstep.<Type>`, e.g.
/// `capstep.Sensors` (jsonschema + json, floats in [`super::exact`]'s form).
pub fn json_schema_name<T: Message>() -> String {
    let full = std::any::type_name::<T>();
    let short = full.rsplit("::").next().unwrap_or(full);
    format!("capstep.{short}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::Sensors;

    #[test]
    fn names() {
        assert_eq!(json_schema_name::<Sensors>(), "capstep.Sensors");
        assert_eq!(mcap_topic(Sensors::TOPIC), "/sensors");
    }
}

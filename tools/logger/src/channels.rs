//! Every channel the logger writes and serves, built from the message types:
//!
//! - each capstep bus topic `/<topic>`: schema `capstep/msg/<Type>`
//!   (ros2msg and cdr), generated from the struct ([`super::ros2`]), so a
//!   field added to a message is in the log and the live view with no edit
//!   here;
//! - `/tf` (`foxglove.FrameTransforms`) and `/markers`
//!   (`foxglove.SceneUpdate`), protobuf, the Foxglove SDK's own schemas, at
//!   the display rate;
//! - `/log` (`foxglove.Log`, protobuf): the processes' console output;
//! - `/robot_description` (`std_msgs/msg/String`, ros2msg + cdr): the URDF,
//!   once, for the 3D panel's URDF layer.

use std::collections::BTreeMap;

use capstep_interfaces::bus::{visit_topic, TopicVisitor};
use capstep_interfaces::{Message, ProcessEvent, TOPICS};
use foxglove::Encode;
use serde::Serialize;

use super::foxglove::{MARKERS_TOPIC, TF_TOPIC};
use super::ros2;
use super::schema::mcap_topic;
use super::writer::ChannelSpec;

/// Topic of the processes' console output.
pub const LOG_TOPIC: &str = "/log";
/// Topic of the URDF.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";
/// Schema of [`ROBOT_DESCRIPTION_TOPIC`], as ROS 2 has it.
pub const STRING_SCHEMA: &str = "std_msgs/msg/String";

/// The channel of capstep message `T`.
pub fn capstep<T: Message>() -> anyhow::Result<ChannelSpec> {
    let text = ros2::ros2msg::<T>()
        .map_err(|e| anyhow::anyhow!("no ros2msg schema for {}: {e}", ros2::schema_name::<T>()))?;
    Ok(ChannelSpec {
        topic: mcap_topic(T::TOPIC),
        schema_name: ros2::schema_name::<T>(),
        schema_encoding: ros2::SCHEMA_ENCODING.into(),
        schema_data: text.into_bytes(),
        message_encoding: ros2::MESSAGE_ENCODING.into(),
        metadata: BTreeMap::from([("bus_topic".to_owned(), T::TOPIC.to_owned())]),
    })
}

struct Spec;
impl TopicVisitor for Spec {
    type Output = anyhow::Result<ChannelSpec>;
    fn visit<T: Message>(self) -> Self::Output {
        capstep::<T>()
    }
}

/// The channel of a Foxglove SDK message type `M` on `topic`.
pub fn sdk<M: Encode>(topic: &str) -> anyhow::Result<ChannelSpec> {
    let s =
        M::get_schema().ok_or_else(|| anyhow::anyhow!("{topic}: the SDK type has no schema"))?;
    Ok(ChannelSpec {
        topic: topic.to_owned(),
        schema_name: s.name,
        schema_encoding: s.encoding,
        schema_data: s.data.into_owned(),
        message_encoding: M::get_message_encoding(),
        metadata: BTreeMap::new(),
    })
}

/// `std_msgs/msg/String`.
#[derive(Serialize)]
struct RosString<'a> {
    data: &'a str,
}

/// The builtin robot's URDF as one `std_msgs/msg/String` message (CDR).
pub fn robot_description() -> Vec<u8> {
    robot_description_of(capstep_model::robot::DEFAULT_URDF)
}

/// A URDF as one `std_msgs/msg/String` message (CDR).
pub fn robot_description_of(urdf: &str) -> Vec<u8> {
    let mut buf = Vec::new();
    // A string always encodes.
    let _ = ros2::encode(&RosString { data: urdf }, &mut buf);
    buf
}

/// Every channel, in a fixed order: the capstep topics, the launcher's
/// process events, then the Foxglove topics.
pub fn all() -> anyhow::Result<Vec<ChannelSpec>> {
    let mut out = Vec::new();
    for topic in TOPICS {
        out.push(visit_topic(topic, Spec)??);
    }
    // The launcher's process events (a restart's gap, swaps): not a cycle
    // topic, so not in TOPICS.
    out.push(capstep::<ProcessEvent>()?);
    out.push(sdk::<foxglove::messages::FrameTransforms>(TF_TOPIC)?);
    out.push(sdk::<foxglove::messages::SceneUpdate>(MARKERS_TOPIC)?);
    out.push(sdk::<foxglove::messages::Log>(LOG_TOPIC)?);
    out.push(ChannelSpec {
        topic: ROBOT_DESCRIPTION_TOPIC.into(),
        schema_name: STRING_SCHEMA.into(),
        schema_encoding: ros2::SCHEMA_ENCODING.into(),
        schema_data: b"string data\n".to_vec(),
        message_encoding: ros2::MESSAGE_ENCODING.into(),
        metadata: BTreeMap::new(),
    });
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Foxglove layout shipped in the repository names only topics and
    /// fields that exist: a renamed field fails here, not in someone's app.
    #[test]
    fn the_foxglove_layout_names_real_topics_and_fields() {
        let text = include_str!("../../../foxglove/capstep-layout.json");
        let layout: serde_json::Value = serde_json::from_str(text).unwrap();
        let all = all().unwrap();
        let spec = |t: &str| all.iter().find(|c| c.topic == t);
        let cfg = layout["configById"].as_object().unwrap();
        let mut paths = 0;
        for (id, panel) in cfg {
            for p in panel["paths"].as_array().into_iter().flatten() {
                let path = p["value"].as_str().unwrap();
                let (topic, field) = path.split_once('.').unwrap();
                let c = spec(topic).unwrap_or_else(|| panic!("{id}: no topic {topic}"));
                let (name, index) = field.split_once('[').unwrap_or((field, ""));
                let text = String::from_utf8_lossy(&c.schema_data).into_owned();
                let main = text.split("====").next().unwrap();
                let line = main
                    .lines()
                    .find(|l| l.split_whitespace().nth(1) == Some(name))
                    .unwrap_or_else(|| panic!("{id}: {topic} has no field {name}"));
                if let Some(i) = index.strip_suffix(']') {
                    // `float64[4] c`: the array's length.
                    let ty = line.split_whitespace().next().unwrap();
                    let n: usize = ty
                        .split_once('[')
                        .and_then(|(_, r)| r.strip_suffix(']'))
                        .and_then(|n| n.parse().ok())
                        .unwrap_or_else(|| panic!("{id}: {path}: {line} is not an array"));
                    assert!(
                        i.parse::<usize>().unwrap() < n,
                        "{id}: {path} beyond {line}"
                    );
                }
                paths += 1;
            }
        }
        assert!(paths >= 6);
        let urdf = &cfg["3D!robot"]["layers"]["robot"];
        assert_eq!(urdf["topic"], ROBOT_DESCRIPTION_TOPIC);
        for t in cfg["3D!robot"]["topics"].as_object().unwrap().keys() {
            assert!(spec(t).is_some(), "{t}");
        }
        assert!(spec(cfg["RosOut!log"]["topicToRender"].as_str().unwrap()).is_some());
    }

    #[test]
    fn every_topic_has_its_channel() {
        let all = all().unwrap();
        let topics: Vec<&str> = all.iter().map(|c| c.topic.as_str()).collect();
        for t in TOPICS {
            assert!(topics.contains(&mcap_topic(t).as_str()), "{t}");
        }
        for t in [
            "/events",
            TF_TOPIC,
            MARKERS_TOPIC,
            LOG_TOPIC,
            ROBOT_DESCRIPTION_TOPIC,
        ] {
            assert!(topics.contains(&t), "{t}");
        }
        let tf = all.iter().find(|c| c.topic == TF_TOPIC).unwrap();
        assert_eq!(tf.schema_name, "foxglove.FrameTransforms");
        assert_eq!(tf.schema_encoding, "protobuf");
        assert_eq!(tf.message_encoding, "protobuf");
        let log = all.iter().find(|c| c.topic == LOG_TOPIC).unwrap();
        assert_eq!(log.schema_name, "foxglove.Log");
        let s = all.iter().find(|c| c.topic == "/state").unwrap();
        assert_eq!(s.schema_name, "capstep/msg/State");
        assert_eq!(
            (s.schema_encoding.as_str(), s.message_encoding.as_str()),
            ("ros2msg", "cdr")
        );
        // The URDF: length (with its NUL) after the encapsulation header.
        let urdf = robot_description();
        let n = u32::from_le_bytes(urdf[4..8].try_into().unwrap()) as usize;
        assert_eq!(n, capstep_model::robot::DEFAULT_URDF.len() + 1);
        assert_eq!(urdf.len(), 8 + n);
    }
}

//! Schemas of the log's channels: every capstep message as `jsonschema`
//! (inferred from the message's own serde form, so it cannot drift from the
//! struct), and the Foxglove schemas the viewer topics use.
//!
//! # Encoding: `jsonschema` + `json`
//! Foxglove, the Python `mcap` reader and `jq` decode it with no custom code,
//! the messages are the very serde form that `capstep echo` prints, and every
//! finite `f64` round-trips bit-exactly: serde_json writes the shortest decimal
//! that parses back to the same bits (ryu, `-0.0` included) and parses with its
//! `float_roundtrip` feature on. JSON has no NaN or ±∞: serde_json writes them
//! as `null`. The pipeline never publishes them (layers hold their last valid
//! output and the simulator rejects non-finite targets), and the logger counts
//! every message that had one (`nonfinite` in the summary), which replay then
//! rejects with a clear error. A few µs per message is far below a cycle's
//! budget; protobuf would be exact for NaN too, but needs a descriptor set per
//! type and an encoder beside serde.

use capstep_interfaces::Message;
use serde_json::{json, Map, Value};

/// MCAP topic of a capstep bus topic: `/<topic>`, e.g. `/sensors`.
pub fn mcap_topic(bus_topic: &str) -> String {
    format!("/{bus_topic}")
}

/// Schema name of message `T`: `capstep.<Type>`, e.g. `capstep.Sensors`.
pub fn schema_name<T: Message>() -> String {
    let full = std::any::type_name::<T>();
    let short = full.rsplit("::").next().unwrap_or(full);
    format!("capstep.{short}")
}

/// The JSON schema of `T`, inferred from `T::default()`'s serde form:
/// integers stay `integer` (serde_json keeps `0` apart from `0.0`), fixed
/// arrays get exact `minItems`/`maxItems`.
pub fn json_schema<T: Message>() -> Value {
    let value = serde_json::to_value(T::default()).unwrap_or(Value::Null);
    let mut schema = infer(&value);
    if let Value::Object(m) = &mut schema {
        m.insert("title".into(), Value::String(schema_name::<T>()));
        m.insert(
            "$schema".into(),
            Value::String("https://json-schema.org/draft/2020-12/schema".into()),
        );
    }
    schema
}

fn infer(v: &Value) -> Value {
    match v {
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::Number(n) if n.is_f64() => json!({"type": "number"}),
        Value::Number(_) => json!({"type": "integer"}),
        Value::String(_) => json!({"type": "string"}),
        Value::Null => json!({}),
        Value::Array(a) => {
            let items = a.first().map(infer).unwrap_or_else(|| json!({}));
            json!({"type": "array", "items": items, "minItems": a.len(), "maxItems": a.len()})
        }
        Value::Object(o) => {
            let props: Map<String, Value> = o.iter().map(|(k, v)| (k.clone(), infer(v))).collect();
            let required: Vec<&String> = o.keys().collect();
            json!({"type": "object", "properties": props, "required": required})
        }
    }
}

/// Schema name of the robot's link transforms (Foxglove 3D panel).
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Schema name of the markers (footsteps, CoM, ZMP, capture point).
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

fn time() -> Value {
    json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}})
}

fn xyz() -> Value {
    json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
}

fn quat() -> Value {
    json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"},
        "z": {"type": "number"}, "w": {"type": "number"}}})
}

fn pose() -> Value {
    json!({"type": "object", "properties": {"position": xyz(), "orientation": quat()}})
}

fn color() -> Value {
    json!({"type": "object", "properties": {
        "r": {"type": "number"}, "g": {"type": "number"},
        "b": {"type": "number"}, "a": {"type": "number"}}})
}

/// JSON schema of `foxglove.FrameTransforms` (fields as in Foxglove's schema
/// reference: timestamp, parent_frame_id, child_frame_id, translation, rotation).
pub fn frame_transforms() -> Value {
    json!({
        "title": FRAME_TRANSFORMS,
        "description": "An array of FrameTransform messages",
        "type": "object",
        "properties": {"transforms": {"type": "array", "items": {
            "type": "object",
            "properties": {
                "timestamp": time(),
                "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"},
                "translation": xyz(),
                "rotation": quat()
            }
        }}}
    })
}

/// JSON schema of `foxglove.SceneUpdate`, with the primitives capstep uses
/// (spheres, cubes, lines); the others are listed as arrays so that a viewer
/// finds every field it expects.
pub fn scene_update() -> Value {
    let shape = json!({"type": "object", "properties": {
        "pose": pose(), "size": xyz(), "color": color()}});
    let line = json!({"type": "object", "properties": {
        "type": {"type": "integer"}, "pose": pose(), "thickness": {"type": "number"},
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": xyz()}, "color": color(),
        "colors": {"type": "array", "items": color()},
        "indices": {"type": "array", "items": {"type": "integer"}}}});
    let any = json!({"type": "array", "items": {"type": "object"}});
    json!({
        "title": SCENE_UPDATE,
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": any,
            "entities": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time(),
                "frame_id": {"type": "string"},
                "id": {"type": "string"},
                "lifetime": time(),
                "frame_locked": {"type": "boolean"},
                "metadata": any,
                "arrows": any, "cubes": {"type": "array", "items": shape},
                "spheres": {"type": "array", "items": shape},
                "cylinders": any, "lines": {"type": "array", "items": line},
                "triangles": any, "texts": any, "models": any
            }}}
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::{GroundTruth, Sensors, State};

    #[test]
    fn schema_follows_the_struct() {
        assert_eq!(schema_name::<Sensors>(), "capstep.Sensors");
        let s = json_schema::<State>();
        let p = &s["properties"];
        assert_eq!(p["c"]["type"], "array");
        assert_eq!(p["c"]["minItems"], 4);
        assert_eq!(p["c"]["items"]["type"], "number");
        assert_eq!(p["lambda"]["type"], "integer");
        assert_eq!(p["valid"]["type"], "boolean");
        assert_eq!(p["header"]["properties"]["k"]["type"], "integer");
        assert_eq!(p["header"]["properties"]["t"]["type"], "number");
        let g = json_schema::<GroundTruth>();
        let fp = &g["properties"]["foot_pos"];
        assert_eq!(fp["maxItems"], 2);
        assert_eq!(fp["items"]["maxItems"], 3);
    }

    #[test]
    fn floats_round_trip_bit_exactly() {
        let mut s = Sensors::default();
        let vals = [
            0.1 + 0.2,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -1.0 / 3.0,
            std::f64::consts::PI,
            1e300 * 1.7,
        ];
        s.imu_orientation = [vals[0], vals[1], vals[2], vals[3]];
        s.gyro = [vals[4], vals[5], vals[6]];
        s.accel = [vals[7], 2.0f64.powi(-1074), 123_456_789.123_456_78];
        let text = serde_json::to_string(&s).unwrap();
        let back: Sensors = serde_json::from_str(&text).unwrap();
        for (a, b) in s.imu_orientation.iter().zip(back.imu_orientation.iter()) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        for (a, b) in s
            .gyro
            .iter()
            .chain(&s.accel)
            .zip(back.gyro.iter().chain(&back.accel))
        {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }
}

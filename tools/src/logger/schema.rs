//! Schemas of the log's channels: every capstep message as `jsonschema`
//! (inferred from the message's own serde form, so it cannot drift from the
//! struct), and the Foxglove schemas the viewer topics use.
//!
//! # Encoding: `jsonschema` + `json`
//! Foxglove, the Python `mcap` reader and `jq` decode it with no custom code,
//! the messages are the very serde form that `capstep echo` prints, and every
//! `f64` round-trips bit-exactly ([`super::exact`]): a finite one is the
//! shortest decimal that parses back to the same bits (ryu, `-0.0` and
//! subnormals included; serde_json parses with `float_roundtrip`); a
//! property holding a NaN or ±∞ moves to the key `<name>!` in a string form
//! with the tokens `NaN`, `Infinity`, `-Infinity` and `NaN:0x<bits>`. A few µs
//! per message is far below a cycle's budget; protobuf would be exact too,
//! but needs a descriptor set per type and an encoder and decoder beside
//! serde.
//!
//! # What Foxglove's parser accepts
//! Foxglove builds its datatypes from `properties` with one `type` string per
//! field, arrays of scalars or of objects, and rejects the whole channel on
//! anything else (a list of types, an array of arrays, an object without
//! `properties`). So: a float field `x` has `x` (`number`) and `x!` (string
//! form) as properties, neither required, and an `allOf` entry saying that
//! exactly one is present; an array of arrays (`GroundTruth::foot_pos`) is
//! described under `patternProperties`, which validators check and Foxglove
//! does not read (the raw message still shows it).

use capstep_interfaces::Message;
use serde_json::{json, Map, Value};

use super::exact;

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
            let mut props = Map::new();
            let mut patterns = Map::new();
            let mut required = Vec::new();
            let mut one_of = Vec::new();
            for (k, x) in o {
                if !holds_float(x) {
                    props.insert(k.clone(), infer(x));
                    required.push(Value::String(k.clone()));
                    continue;
                }
                let exact = format!("{k}{}", exact::SUFFIX);
                if x.get(0).is_some_and(Value::is_array) {
                    patterns.insert(format!("^{k}$"), infer(x));
                    patterns.insert(format!("^{exact}$"), string_form(x));
                } else {
                    props.insert(k.clone(), infer(x));
                    props.insert(exact.clone(), string_form(x));
                }
                one_of.push(json!({"oneOf": [{"required": [k]}, {"required": [exact]}]}));
            }
            let mut m = Map::new();
            m.insert("type".into(), "object".into());
            m.insert("properties".into(), Value::Object(props));
            m.insert("required".into(), Value::Array(required));
            if !patterns.is_empty() {
                m.insert("patternProperties".into(), Value::Object(patterns));
            }
            if !one_of.is_empty() {
                m.insert("allOf".into(), Value::Array(one_of));
            }
            Value::Object(m)
        }
    }
}

/// An `f64` or an array (of arrays) of them.
fn holds_float(v: &Value) -> bool {
    match v {
        Value::Number(n) => n.is_f64(),
        Value::Array(a) => a.first().is_some_and(holds_float),
        _ => false,
    }
}

/// Schema of the exact string form of a float or an array of floats.
fn string_form(v: &Value) -> Value {
    match v {
        Value::Array(a) => {
            let items = a.first().map(string_form).unwrap_or_else(|| json!({}));
            json!({"type": "array", "items": items, "minItems": a.len(), "maxItems": a.len()})
        }
        _ => json!({"type": "string", "pattern": exact::PATTERN}),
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
    // Foxglove's parser needs `properties` in every object schema.
    let any = json!({"type": "array", "items": {"type": "object", "properties": {}}});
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
        assert_eq!(p["c!"]["items"]["type"], "string");
        assert_eq!(p["c!"]["maxItems"], 4);
        assert_eq!(p["lambda"]["type"], "integer");
        assert_eq!(p["valid"]["type"], "boolean");
        assert_eq!(p["header"]["properties"]["k"]["type"], "integer");
        assert_eq!(p["header"]["properties"]["t"]["type"], "number");
        assert_eq!(p["header"]["properties"]["t!"]["type"], "string");
        // Integers and booleans are required; a float is one of its two forms.
        let req = s["required"].as_array().unwrap();
        assert!(req.contains(&json!("lambda")) && !req.contains(&json!("c")));
        assert!(s["allOf"]
            .as_array()
            .unwrap()
            .contains(&json!({"oneOf": [{"required": ["c"]}, {"required": ["c!"]}]})));
        let g = json_schema::<GroundTruth>();
        let fp = &g["patternProperties"]["^foot_pos$"];
        assert_eq!(fp["maxItems"], 2);
        assert_eq!(fp["items"]["maxItems"], 3);
        assert_eq!(
            g["patternProperties"]["^foot_pos!$"]["items"]["items"]["type"],
            "string"
        );
        assert!(g["properties"].get("foot_pos").is_none());
    }

    /// The rules of Foxglove's JSON-schema parser (`parseJsonSchema` in
    /// `@foxglove/mcap-support`): an object has `properties`; each property
    /// has one `type` string of boolean, string, number, integer, object or
    /// array; an array's items are a scalar type or an object; a `oneOf` on a
    /// property must list numeric constants.
    fn foxglove_accepts(schema: &Value, path: &str) -> Result<(), String> {
        if schema["type"] != "object" {
            return Err(format!("{path}: type {} is not object", schema["type"]));
        }
        let props = schema["properties"]
            .as_object()
            .ok_or(format!("{path}: no properties"))?;
        for (k, f) in props {
            let p = format!("{path}.{k}");
            if let Some(alts) = f.get("oneOf") {
                let all_const = alts
                    .as_array()
                    .is_some_and(|a| a.iter().all(|x| x["const"].is_number()));
                if !all_const {
                    return Err(format!("{p}: oneOf without numeric constants"));
                }
                continue;
            }
            match f["type"].as_str() {
                Some("boolean" | "number" | "integer") => {}
                Some("string") if f.get("contentEncoding").is_none() => {}
                Some("object") => foxglove_accepts(f, &p)?,
                Some("array") => match f["items"]["type"].as_str() {
                    Some("boolean" | "string" | "number" | "integer") => {}
                    Some("object") => foxglove_accepts(&f["items"], &p)?,
                    t => return Err(format!("{p}: array items of type {t:?}")),
                },
                _ => return Err(format!("{p}: unsupported type {}", f["type"])),
            }
        }
        Ok(())
    }

    struct Check;
    impl capstep_interfaces::bus::TopicVisitor for Check {
        type Output = Result<(), String>;
        fn visit<T: Message>(self) -> Self::Output {
            foxglove_accepts(&json_schema::<T>(), &schema_name::<T>())
        }
    }

    #[test]
    fn foxglove_parses_every_schema() {
        for topic in capstep_interfaces::TOPICS {
            let r = capstep_interfaces::bus::visit_topic(topic, Check).unwrap();
            assert_eq!(r, Ok(()), "{topic}");
        }
        assert_eq!(foxglove_accepts(&frame_transforms(), "tf"), Ok(()));
        assert_eq!(foxglove_accepts(&scene_update(), "markers"), Ok(()));
        // What it rejects, for the record.
        let list = json!({"type": "object", "properties": {"x": {"type": ["number", "string"]}}});
        assert!(foxglove_accepts(&list, "m").is_err());
        let nested = json!({"type": "object", "properties": {"x": {"type": "array", "items": {"type": "array"}}}});
        assert!(foxglove_accepts(&nested, "m").is_err());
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

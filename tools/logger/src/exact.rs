//! Bit-exact JSON for every `f64`, NaN and ±∞ included, in a form that
//! Foxglove's JSON-schema parser still accepts.
//!
//! # The encoding
//! - A finite value is a JSON number, the shortest decimal that parses back to
//!   the same bits (serde_json's ryu; `-0.0` and subnormals included).
//! - A property whose value holds a NaN or ±∞ (a number, or an array of
//!   numbers) is written under the key `<name>!` instead of `<name>`, as a
//!   string (scalar) or an array of strings: each element the same shortest
//!   decimal as a string, or one of the tokens [`NAN`], [`INFINITY`],
//!   [`NEG_INFINITY`], or `NaN:0x<16 hex digits>` for a NaN whose bits are not
//!   [`CANONICAL_NAN`] (payload and sign kept).
//!
//! Why not `"type": ["number", "string"]` in place: Foxglove's JSON-schema
//! parser (`parseJsonSchema` of `@foxglove/mcap-support`) accepts only one
//! `type` string per field and rejects the whole channel otherwise. With the
//! `<name>!` property both forms are plain types it accepts (`number`, and
//! `string` or an array of strings), and the schema says that exactly one of
//! the two is present ([`super::schema`]).

use serde::de::{self, DeserializeOwned, IntoDeserializer, Visitor};
use serde::Serialize;
use serde_json::ser::{CompactFormatter, Formatter};
use serde_json::Value;

use crate::leaves::{leaves, Leaf};

/// Suffix of the key of a property written in the exact string form.
pub const SUFFIX: char = '!';
/// Token of the canonical quiet NaN ([`CANONICAL_NAN`]).
pub const NAN: &str = "NaN";
/// Token of +∞.
pub const INFINITY: &str = "Infinity";
/// Token of −∞.
pub const NEG_INFINITY: &str = "-Infinity";
/// Bits of the NaN written as plain [`NAN`] (`f64::NAN` on x86-64 and ARM).
pub const CANONICAL_NAN: u64 = 0x7ff8_0000_0000_0000;
/// Prefix of a NaN with other bits: `NaN:0x7ff8000000000001`.
pub const NAN_BITS_PREFIX: &str = "NaN:0x";

/// The token of a non-finite value; `None` for a finite one.
pub fn token(v: f64) -> Option<String> {
    if v.is_finite() {
        return None;
    }
    let bits = v.to_bits();
    Some(if v == f64::INFINITY {
        INFINITY.to_owned()
    } else if v == f64::NEG_INFINITY {
        NEG_INFINITY.to_owned()
    } else if bits == CANONICAL_NAN {
        NAN.to_owned()
    } else {
        format!("{NAN_BITS_PREFIX}{bits:016x}")
    })
}

/// One element of the string form back to its value: a token or a decimal.
pub fn parse(s: &str) -> Option<f64> {
    match s {
        NAN => Some(f64::from_bits(CANONICAL_NAN)),
        INFINITY => Some(f64::INFINITY),
        NEG_INFINITY => Some(f64::NEG_INFINITY),
        _ => {
            if let Some(hex) = s.strip_prefix(NAN_BITS_PREFIX) {
                let bits = u64::from_str_radix(hex, 16)
                    .ok()
                    .filter(|_| hex.len() == 16)?;
                let v = f64::from_bits(bits);
                return v.is_nan().then_some(v);
            }
            // A decimal: a JSON number only (no "inf", "+1", "1.").
            let ok = !s.is_empty()
                && s.bytes()
                    .all(|b| b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E'))
                && s.bytes()
                    .next()
                    .is_some_and(|b| b == b'-' || b.is_ascii_digit());
            if !ok {
                return None;
            }
            s.parse::<f64>().ok().filter(|v| v.is_finite())
        }
    }
}

/// Writes `msg` as JSON into `buf` (cleared first). Returns whether it held a
/// NaN or ±∞ (written in the exact string form).
pub fn to_json<T: Serialize>(msg: &T, buf: &mut Vec<u8>) -> anyhow::Result<bool> {
    buf.clear();
    serde_json::to_writer(&mut *buf, msg)?;
    // serde_json writes NaN and ±∞ as null; capstep messages have no other.
    if !buf.windows(4).any(|w| w == b"null") {
        return Ok(false);
    }
    let mut floats = Vec::new();
    leaves(msg, &mut floats)?;
    floats.retain(|l| matches!(l, Leaf::F(_)));
    let mut text = Vec::with_capacity(buf.len() + 64);
    let fmt = Tokens {
        floats: &floats,
        i: 0,
    };
    msg.serialize(&mut serde_json::Serializer::with_formatter(&mut text, fmt))?;
    let mut v: Value = serde_json::from_slice(&text)?;
    exact_form(&mut v);
    buf.clear();
    serde_json::to_writer(&mut *buf, &v)?;
    Ok(true)
}

/// A formatter that writes, where serde_json would write `null` for a
/// non-finite float, its token as a JSON string; the floats of the message
/// in serialization order tell which one it is.
struct Tokens<'a> {
    floats: &'a [Leaf],
    i: usize,
}

impl Formatter for Tokens<'_> {
    fn write_f64<W: ?Sized + std::io::Write>(&mut self, w: &mut W, v: f64) -> std::io::Result<()> {
        self.i += 1;
        CompactFormatter.write_f64(w, v)
    }

    fn write_f32<W: ?Sized + std::io::Write>(&mut self, w: &mut W, v: f32) -> std::io::Result<()> {
        self.i += 1;
        CompactFormatter.write_f32(w, v)
    }

    fn write_null<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        let leaf = self.floats.get(self.i).copied();
        self.i += 1;
        let tok = match leaf {
            Some(Leaf::F(bits)) => token(f64::from_bits(bits)),
            _ => None,
        };
        let tok = tok.ok_or_else(|| {
            std::io::Error::other("a null that is not a non-finite float (not a capstep message)")
        })?;
        write!(w, "\"{tok}\"")
    }
}

/// Moves every property holding a token (a string) to `<name>!`, with all
/// its numbers as strings.
fn exact_form(v: &mut Value) {
    match v {
        Value::Object(o) => {
            let keys: Vec<String> = o.keys().cloned().collect();
            for k in keys {
                let Some(x) = o.get_mut(&k) else { continue };
                if !x.is_object() && holds_string(x) {
                    if let Some(mut x) = o.remove(&k) {
                        stringify(&mut x);
                        o.insert(format!("{k}{SUFFIX}"), x);
                    }
                } else {
                    exact_form(x);
                }
            }
        }
        Value::Array(a) => a.iter_mut().for_each(exact_form),
        _ => {}
    }
}

fn holds_string(v: &Value) -> bool {
    match v {
        Value::String(_) => true,
        Value::Array(a) => a.iter().any(holds_string),
        _ => false,
    }
}

fn stringify(v: &mut Value) {
    match v {
        Value::Number(n) => *v = Value::String(n.to_string()),
        Value::Array(a) => a.iter_mut().for_each(stringify),
        _ => {}
    }
}

/// Decodes a message written by [`to_json`], bit-exactly. A field the log
/// does not have (a message that gained a field after the log was written)
/// takes its value from `T::default()`; a field `T` no longer has is ignored.
pub fn from_json<T: DeserializeOwned + Serialize + Default>(data: &[u8]) -> Result<T, String> {
    match serde_json::from_slice::<T>(data) {
        Ok(m) => Ok(m),
        Err(plain) => {
            let mut v: Value = serde_json::from_slice(data).map_err(|e| e.to_string())?;
            if let Ok(d) = serde_json::to_value(T::default()) {
                v = over_defaults(v, d);
            }
            T::deserialize(Exact(&v)).map_err(|e| {
                let hint = if data.windows(4).any(|w| w == b"null") {
                    " (a null: a NaN or ±∞ that an older capstep logged without its value)"
                } else {
                    ""
                };
                format!("{e}{hint} [as plain JSON: {plain}]")
            })
        }
    }
}

/// `logged` with every field it lacks taken from `default` (both the JSON
/// of one message type); a logged `<name>!` replaces the default `<name>`.
fn over_defaults(logged: Value, default: Value) -> Value {
    match (logged, default) {
        (Value::Object(l), Value::Object(mut d)) => {
            for (k, x) in l {
                let base = k.strip_suffix(SUFFIX).unwrap_or(&k).to_owned();
                match d.remove(&base) {
                    Some(dx) if base == k => {
                        d.insert(k, over_defaults(x, dx));
                    }
                    _ => {
                        d.insert(k, x);
                    }
                }
            }
            Value::Object(d)
        }
        (l, _) => l,
    }
}

/// A JSON value read as a capstep message: `<name>!` keys as `<name>`,
/// strings as floats.
#[derive(Clone, Copy)]
struct Exact<'a>(&'a Value);

type DeError = de::value::Error;

impl<'de> IntoDeserializer<'de, DeError> for Exact<'_> {
    type Deserializer = Self;
    fn into_deserializer(self) -> Self {
        self
    }
}

impl<'de> de::Deserializer<'de> for Exact<'_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match self.0 {
            Value::Null => visitor.visit_unit(),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Number(n) => {
                if let Some(u) = n.as_u64() {
                    visitor.visit_u64(u)
                } else if let Some(i) = n.as_i64() {
                    visitor.visit_i64(i)
                } else {
                    match n.as_f64() {
                        Some(f) => visitor.visit_f64(f),
                        None => Err(de::Error::custom(format!("unreadable number {n}"))),
                    }
                }
            }
            Value::String(s) => match parse(s) {
                Some(f) => visitor.visit_f64(f),
                None => Err(de::Error::custom(format!(
                    "{s:?} is neither a number nor one of NaN, Infinity, -Infinity, NaN:0x<hex>"
                ))),
            },
            Value::Array(a) => {
                let mut seq = de::value::SeqDeserializer::new(a.iter().map(Exact));
                let out = visitor.visit_seq(&mut seq)?;
                seq.end()?;
                Ok(out)
            }
            Value::Object(o) => {
                let entries = o
                    .iter()
                    .map(|(k, x)| (k.strip_suffix(SUFFIX).unwrap_or(k), Exact(x)));
                let mut map = de::value::MapDeserializer::new(entries);
                let out = visitor.visit_map(&mut map)?;
                map.end()?;
                Ok(out)
            }
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match self.0 {
            Value::Null => visitor.visit_none(),
            _ => visitor.visit_some(self),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct newtype_struct seq tuple
        tuple_struct map struct enum identifier ignored_any
    }
}

#[cfg(test)]
#[allow(clippy::field_reassign_with_default)]
mod tests {
    use super::*;
    use capstep_interfaces::{GroundTruth, JointTargets, Sensors, State};

    fn bits_of<T: Serialize>(m: &T) -> Vec<Leaf> {
        let mut v = Vec::new();
        leaves(m, &mut v).unwrap();
        v
    }

    /// Every special value there is, including a negative NaN (what x86
    /// computes for 0/0) and NaNs with payloads.
    const SPECIAL: [u64; 10] = [
        CANONICAL_NAN,
        0xfff8_0000_0000_0000,
        0x7ff8_0000_0000_0001,
        0x7ff0_0000_0000_0001, // signalling
        0x7ff0_0000_0000_0000, // +∞
        0xfff0_0000_0000_0000, // −∞
        0x8000_0000_0000_0000, // −0.0
        0x0000_0000_0000_0001, // smallest subnormal
        0x000f_ffff_ffff_ffff, // largest subnormal
        0x7fef_ffff_ffff_ffff, // f64::MAX
    ];

    #[test]
    fn tokens_round_trip_every_special_value() {
        for b in SPECIAL {
            let v = f64::from_bits(b);
            let s = token(v).unwrap_or_else(|| serde_json::to_string(&v).unwrap());
            assert_eq!(parse(&s).map(f64::to_bits), Some(b), "{s}");
        }
        assert_eq!(token(f64::NAN).as_deref(), Some("NaN"));
        assert_eq!(
            token(f64::from_bits(0x7ff8_0000_0000_0001)).as_deref(),
            Some("NaN:0x7ff8000000000001")
        );
        for bad in [
            "nan",
            "inf",
            "+1",
            "",
            "NaN:0x7ff0000000000000",
            "NaN:0x1",
            "1e999",
        ] {
            assert_eq!(parse(bad).map(f64::to_bits), None, "{bad}");
        }
    }

    #[test]
    fn messages_with_nan_and_infinities_round_trip_bit_exactly() {
        let mut s = Sensors::default();
        s.header.k = 42;
        s.header.t = f64::from_bits(SPECIAL[2]);
        s.gyro = [f64::from_bits(SPECIAL[1]), -0.0, f64::from_bits(SPECIAL[7])];
        s.accel = [f64::INFINITY, 0.1 + 0.2, f64::NEG_INFINITY];
        s.q.left.knee = f64::from_bits(SPECIAL[3]);
        let mut buf = Vec::new();
        assert!(to_json(&s, &mut buf).unwrap());
        let text = String::from_utf8(buf.clone()).unwrap();
        assert!(!text.contains("null"), "{text}");
        assert!(
            text.contains("\"gyro!\":[\"NaN:0xfff8000000000000\",\"-0.0\",\"5e-324\"]"),
            "{text}"
        );
        assert!(text.contains("\"t!\":\"NaN:0x7ff8000000000001\""), "{text}");
        assert!(
            text.contains("\"knee!\":\"NaN:0x7ff0000000000001\""),
            "{text}"
        );
        let back: Sensors = from_json(&buf).unwrap();
        assert_eq!(bits_of(&back), bits_of(&s));
        // Finite messages take the plain path and stay plain.
        let st = State {
            c: [-0.0, 5e-324, f64::MAX, 1.0 / 3.0],
            ..State::default()
        };
        assert!(!to_json(&st, &mut buf).unwrap());
        assert!(!buf.contains(&b'!'));
        let back: State = from_json(&buf).unwrap();
        assert_eq!(bits_of(&back), bits_of(&st));
        // Nested arrays.
        let mut g = GroundTruth::default();
        g.foot_pos[1][2] = f64::NAN;
        assert!(to_json(&g, &mut buf).unwrap());
        let back: GroundTruth = from_json(&buf).unwrap();
        assert_eq!(bits_of(&back), bits_of(&g));
        let mut jt = JointTargets::default();
        jt.q.right.hip_yaw = f64::NEG_INFINITY;
        to_json(&jt, &mut buf).unwrap();
        let back: JointTargets = from_json(&buf).unwrap();
        assert_eq!(back.q.right.hip_yaw, f64::NEG_INFINITY);
    }

    #[test]
    fn bad_strings_are_errors_not_panics() {
        let err = from_json::<State>(br#"{"c!": ["x", 0, 0, 0]}"#).unwrap_err();
        assert!(err.contains("\"x\""), "{err}");
        let err = from_json::<State>(b"{\"c\": [null, 0, 0, 0]}").unwrap_err();
        assert!(err.contains("older capstep"), "{err}");
    }
}

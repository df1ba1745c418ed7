//! The registry of layer parameter structs: `[process.<name>.params]` of the
//! launch file is validated against the serde params struct of the layer
//! named `<name>` (unknown keys, wrong types and each struct's own checks are
//! errors naming file, line and key) and handed to the node as JSON
//! (`--params-json '<json>'`) as written: the node fills in its defaults.
//!
//! A layer crate plugs in by exposing a `Deserialize + Serialize` params
//! struct (with `#[serde(deny_unknown_fields)]`) and one line in
//! [`REGISTRY`]. Processes without an entry get their table converted to JSON
//! unchecked.

use std::ops::Range;

use capstep_interfaces::config::ConfigError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use toml::de::{DeValue, ValueDeserializer};
use toml::Spanned;

use capstep_interfaces::config::TomlDoc;

/// A layer's params struct: serde (with `deny_unknown_fields`) plus the
/// layer's own range checks. A check's message that starts with
/// `key '<k>': ` is located at key `<k>` of the params table.
pub trait LayerParams: DeserializeOwned + Serialize {
    fn check(&self) -> Result<(), String>;
}

impl LayerParams for capstep_simulator::SimConfig {
    fn check(&self) -> Result<(), String> {
        self.validate().map_err(|e| e.to_string())
    }
}

impl LayerParams for capstep_balance::Params {
    fn check(&self) -> Result<(), String> {
        self.validate()
            .map_err(|e| format!("key '{}': {}", e.key, e.reason))
    }
}

impl LayerParams for capstep_estimator::Params {
    fn check(&self) -> Result<(), String> {
        self.validate()
    }
}

impl LayerParams for capstep_logger::LoggerParams {
    fn check(&self) -> Result<(), String> {
        self.validate()
    }
}

impl LayerParams for capstep_motion::MotionParams {
    fn check(&self) -> Result<(), String> {
        self.validate()
    }
}

/// Why params were rejected.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// Byte span in the launch file (deserialization errors carry one).
    pub span: Option<Range<usize>>,
    pub message: String,
}

/// Deserializes a layer's params from a spanned TOML value (checking them)
/// and returns them as JSON, defaults filled in.
pub type Validator = fn(ValueDeserializer<'_>) -> Result<serde_json::Value, ParamError>;

/// The [`Validator`] of params struct `P`.
pub fn validate_as<P: LayerParams>(
    d: ValueDeserializer<'_>,
) -> Result<serde_json::Value, ParamError> {
    let p = P::deserialize(d).map_err(|e| ParamError {
        span: e.span().filter(|s| s.end > 0),
        message: e.message().trim().to_owned(),
    })?;
    p.check().map_err(|message| ParamError {
        span: None,
        message,
    })?;
    serde_json::to_value(&p).map_err(|e| ParamError {
        span: None,
        message: e.to_string(),
    })
}

/// Keys that are global settings (passed to every node as flags) and so
/// are not allowed in a params table.
pub const GLOBAL_KEYS: &[&str] = &[
    "control_hz",
    "physics_hz",
    "mode",
    "instance",
    "duration",
    "scenario",
];

/// Process name → validator of its params struct. A layer crate that
/// exposes a params struct gets a line here (and a [`LayerParams`] impl).
pub const REGISTRY: &[(&str, Validator)] = &[
    ("simulator", validate_as::<capstep_simulator::SimConfig>),
    ("estimator", validate_as::<capstep_estimator::Params>),
    ("balance", validate_as::<capstep_balance::Params>),
    ("motion", validate_as::<capstep_motion::MotionParams>),
    ("logger", validate_as::<capstep_logger::LoggerParams>),
];

/// The validator registered for a process name, if any.
pub fn validator(name: &str) -> Option<Validator> {
    REGISTRY.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
}

/// Validates the `params` value of process `name` (its key at `key_span`)
/// and returns it as JSON.
pub fn validate_params(
    doc: &TomlDoc<'_>,
    name: &str,
    value: &Spanned<DeValue<'_>>,
    key_span: &Range<usize>,
) -> Result<serde_json::Value, ConfigError> {
    if !matches!(value.get_ref(), DeValue::Table(_)) {
        return Err(doc.error(key_span, "params", "expected a table of parameters"));
    }
    validate_with(doc, name, validator(name), value, key_span)
}

/// [`validate_params`] with an explicit validator (`None`: unchecked JSON).
fn validate_with(
    doc: &TomlDoc<'_>,
    name: &str,
    validator: Option<Validator>,
    value: &Spanned<DeValue<'_>>,
    key_span: &Range<usize>,
) -> Result<serde_json::Value, ConfigError> {
    if let DeValue::Table(t) = value.get_ref() {
        for (k, _) in t.iter() {
            let k_str: &str = k.get_ref().as_ref();
            if GLOBAL_KEYS.contains(&k_str) {
                return Err(doc.error(
                    &k.span(),
                    k_str,
                    format!("[process.{name}.params]: {k_str} is a global setting of the launch file; set it there"),
                ));
            }
        }
    }
    let Some(v) = validator else {
        return to_json(doc, value);
    };
    // Checked against the layer's struct, but handed on as written: the node
    // fills its own defaults, and the global rates are not overwritten by
    // the struct's defaults.
    v(ValueDeserializer::from(value.clone()))
        .map_err(|e| {
            let msg = format!("[process.{name}.params]: {}", e.message);
            if let Some(span) = e.span {
                return doc.error(&span, &key_at(doc, &span), msg);
            }
            // A range check naming its key (`key 'k': ...` or `k must ...`):
            // point at that key's line.
            let quoted = e
                .message
                .strip_prefix("key '")
                .and_then(|r| r.split_once('\''))
                .map(|(k, _)| k);
            let leading = e.message.split_whitespace().next();
            if let DeValue::Table(t) = value.get_ref() {
                for k in [quoted, leading].into_iter().flatten() {
                    if let Some((ks, _)) = t.iter().find(|(ks, _)| ks.get_ref().as_ref() == k) {
                        return doc.error(&ks.span(), k, msg);
                    }
                }
                // Else the first key of the table named as a word of the message.
                let words: Vec<&str> = e
                    .message
                    .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .collect();
                let mut keys: Vec<_> = t.iter().map(|(ks, _)| ks).collect();
                keys.sort_by_key(|ks| ks.span().start);
                if let Some(ks) = keys
                    .into_iter()
                    .find(|ks| words.contains(&ks.get_ref().as_ref()))
                {
                    return doc.error(&ks.span(), ks.get_ref(), msg);
                }
            }
            doc.error(key_span, "params", msg)
        })
        .and_then(|_| to_json(doc, value))
}

/// The key an error span points at: the span's own text when it is a bare
/// key, else the key assigned on the span's line.
fn key_at(doc: &TomlDoc<'_>, span: &Range<usize>) -> String {
    let text = doc.text();
    let own = text.get(span.clone()).unwrap_or("").trim();
    if !own.is_empty()
        && own
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        && text[span.end..].trim_start().starts_with('=')
    {
        return own.to_owned();
    }
    let line = doc.line(span.start);
    text.lines()
        .nth(line.saturating_sub(1))
        .and_then(|l| l.split_once('='))
        .map(|(k, _)| {
            k.trim()
                .rsplit('.')
                .next()
                .unwrap_or("")
                .trim_matches('"')
                .to_owned()
        })
        .unwrap_or_default()
}

/// A TOML value as JSON (no struct to check against). Non-finite floats
/// have no JSON form and are rejected.
fn to_json(doc: &TomlDoc<'_>, v: &Spanned<DeValue<'_>>) -> Result<serde_json::Value, ConfigError> {
    fn go(
        doc: &TomlDoc<'_>,
        key: &str,
        v: &Spanned<DeValue<'_>>,
    ) -> Result<serde_json::Value, ConfigError> {
        use serde_json::Value as J;
        Ok(match v.get_ref() {
            DeValue::String(s) => J::String(s.to_string()),
            DeValue::Integer(i) => {
                let s = i.as_str().replace('_', "");
                match i64::from_str_radix(&s, i.radix()) {
                    Ok(x) => J::from(x),
                    Err(_) => return Err(doc.error(&v.span(), key, "integer out of range")),
                }
            }
            DeValue::Float(f) => match f
                .as_str()
                .parse::<f64>()
                .ok()
                .and_then(serde_json::Number::from_f64)
            {
                Some(n) => J::Number(n),
                None => return Err(doc.error(&v.span(), key, "expected a finite number")),
            },
            DeValue::Boolean(b) => J::Bool(*b),
            DeValue::Datetime(d) => J::String(d.to_string()),
            DeValue::Array(items) => J::Array(
                items
                    .iter()
                    .map(|i| go(doc, key, i))
                    .collect::<Result<_, _>>()?,
            ),
            DeValue::Table(t) => {
                let mut m = serde_json::Map::new();
                for (k, item) in t.iter() {
                    m.insert(k.get_ref().to_string(), go(doc, k.get_ref(), item)?);
                }
                J::Object(m)
            }
        })
    }
    go(doc, "params", v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    /// A stand-in for a layer's params struct.
    #[derive(Debug, Deserialize, Serialize)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        /// Maximum forward velocity, m/s.
        vx_max: f64,
        #[serde(default)]
        gain: f64,
    }

    impl LayerParams for Demo {
        fn check(&self) -> Result<(), String> {
            if self.vx_max > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "key 'vx_max': must be > 0 m/s, got {}",
                    self.vx_max
                ))
            }
        }
    }

    fn check(text: &str) -> Result<serde_json::Value, ConfigError> {
        let doc = TomlDoc::parse("l.toml", text)?;
        let mut root = doc.root();
        let (v, span) = root.raw("params").expect("params present");
        validate_with(&doc, "demo", Some(validate_as::<Demo>), v, &span)
    }

    #[test]
    fn good_params_are_passed_on_as_written() {
        let j = check("[params]\nvx_max = 0.3\n").unwrap();
        assert_eq!(j, serde_json::json!({"vx_max": 0.3}));
    }

    #[test]
    fn unknown_param_names_its_line_and_key() {
        let e = check("[params]\nvx_max = 0.3\n\nvy_maxx = 2\n").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (4, "vy_maxx"), "{e}");
        assert!(e.message.contains("unknown field"), "{e}");
    }

    #[test]
    fn wrong_param_type_names_its_line_and_key() {
        let e = check("[params]\ngain = 1\nvx_max = \"fast\"\n").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "vx_max"), "{e}");
    }

    #[test]
    fn range_check_names_its_key() {
        let e = check("[params]\ngain = 1\n\nvx_max = -0.5\n").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (4, "vx_max"), "{e}");
        assert!(e.message.contains("must be > 0"), "{e}");
    }

    #[test]
    fn registered_layers_check_their_params() {
        let doc = TomlDoc::parse("l.toml", "[params]\nkd = 1.0\nkp = -3.0\n").unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let e = validate_params(&doc, "simulator", v, &span).unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "kp"), "{e}");
        let doc = TomlDoc::parse("l.toml", "[params]\n\nvelocity_window = 1\n").unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let e = validate_params(&doc, "estimator", v, &span).unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "velocity_window"), "{e}");
        let doc = TomlDoc::parse("l.toml", "[params]\nalpha = 0.05\ndelta = 0.01\n").unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let e = validate_params(&doc, "balance", v, &span).unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "delta"), "{e}");
        let doc = TomlDoc::parse("l.toml", "[params]\nxi = 0.5\nstep_hieght = 0.1\n").unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let e = validate_params(&doc, "motion", v, &span).unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "step_hieght"), "{e}");
        let doc = TomlDoc::parse("l.toml", "[params]\nxi = 0.5\n").unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let j = validate_params(&doc, "motion", v, &span).unwrap();
        assert_eq!(j, serde_json::json!({"xi": 0.5}));
        let doc = TomlDoc::parse("l.toml", "[params]\nkp = 300\n\nphysics_hz = 500\n").unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let e = validate_params(&doc, "simulator", v, &span).unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (4, "physics_hz"), "{e}");
    }

    #[test]
    fn unregistered_params_pass_through_as_json() {
        let doc = TomlDoc::parse(
            "l.toml",
            "[params]\na = 1\nb = [1.5, true]\nc = { d = 'x' }\n",
        )
        .unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let j = validate_params(&doc, "nobody", v, &span).unwrap();
        assert_eq!(
            j,
            serde_json::json!({"a": 1, "b": [1.5, true], "c": {"d": "x"}})
        );
        let doc = TomlDoc::parse("l.toml", "[params]\na = 1\nb = nan\n").unwrap();
        let mut root = doc.root();
        let (v, span) = root.raw("params").unwrap();
        let e = validate_params(&doc, "nobody", v, &span).unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "b"), "{e}");
    }
}

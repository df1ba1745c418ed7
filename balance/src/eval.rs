//! The line protocol of `capstep balance-eval`: one cycle of the control law
//! per JSON line.
//!
//! Input: `{"params": {...}, "v": [vx, vy, vθ], "lambda": ±1, "com": [cx, ċx, cy, ċy]}`
//! (`params` and `v` optional: defaults and V = 0), c relative to the support
//! foot in S. Output: `{"s": [sx, ṡx, sy, ṡy], "zmp": [zx, zy], "T": t|null,
//! "F": [Fx, Fy]}`. The minimum-step-time bound is not applied (no elapsed
//! time is known): T is eq. (17) itself.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::controller::{cycle, BalanceInput};
use crate::params::Params;

/// Why a line could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("invalid JSON: {0}")]
    Json(String),
    #[error("key `{key}`: {reason}")]
    Key { key: String, reason: String },
    #[error("the control law overflowed for this input")]
    Overflow,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    #[serde(default)]
    params: Option<Map<String, Value>>,
    #[serde(default)]
    v: Option<[f64; 3]>,
    lambda: f64,
    com: [f64; 4],
}

#[derive(Serialize)]
struct Reply {
    s: [f64; 4],
    zmp: [f64; 2],
    #[serde(rename = "T")]
    t: Option<f64>,
    #[serde(rename = "F")]
    f: [f64; 2],
}

fn key_err(key: &str, reason: impl ToString) -> EvalError {
    EvalError::Key {
        key: key.to_string(),
        reason: reason.to_string(),
    }
}

/// Deserializes the parameters, naming the offending key on error.
fn parse_params(map: Map<String, Value>) -> Result<Params, EvalError> {
    match serde_json::from_value::<Params>(Value::Object(map.clone())) {
        Ok(p) => {
            p.validate()
                .map_err(|e| key_err(&format!("params.{}", e.key), e.reason))?;
            Ok(p)
        }
        Err(e) => {
            for (k, v) in map {
                let one = Value::Object(Map::from_iter([(k.clone(), v)]));
                if let Err(e1) = serde_json::from_value::<Params>(one) {
                    return Err(key_err(&format!("params.{k}"), e1));
                }
            }
            Err(key_err("params", e))
        }
    }
}

/// A key and whether its value has the right type.
type Check = (&'static str, fn(&Value) -> bool);

/// Finds the top-level key that fails, for a clear message.
fn top_level_error(value: &Value, e: serde_json::Error) -> EvalError {
    let Some(obj) = value.as_object() else {
        return EvalError::Json("expected a JSON object".into());
    };
    for k in obj.keys() {
        if !["params", "v", "lambda", "com"].contains(&k.as_str()) {
            return key_err(k, "unknown key (expected params, v, lambda, com)");
        }
    }
    for k in ["lambda", "com"] {
        if !obj.contains_key(k) {
            return key_err(k, "missing");
        }
    }
    let checks: [Check; 3] = [
        ("lambda", |v| {
            serde_json::from_value::<f64>(v.clone()).is_ok()
        }),
        ("com", |v| {
            serde_json::from_value::<[f64; 4]>(v.clone()).is_ok()
        }),
        ("v", |v| {
            serde_json::from_value::<Option<[f64; 3]>>(v.clone()).is_ok()
        }),
    ];
    for (k, ok) in checks {
        if let Some(v) = obj.get(k) {
            if !ok(v) {
                return key_err(k, e);
            }
        }
    }
    EvalError::Json(e.to_string())
}

/// Evaluates one input line; returns the output line (without newline).
pub fn eval_line(line: &str) -> Result<String, EvalError> {
    let value: Value = serde_json::from_str(line).map_err(|e| EvalError::Json(e.to_string()))?;
    let parsed: Line =
        serde_json::from_value(value.clone()).map_err(|e| top_level_error(&value, e))?;
    let params = parse_params(parsed.params.unwrap_or_default())?;
    let lambda = if parsed.lambda == 1.0 {
        1i8
    } else if parsed.lambda == -1.0 {
        -1i8
    } else {
        return Err(key_err("lambda", "must be 1 or -1"));
    };
    let input = BalanceInput {
        c: parsed.com,
        lambda,
        v: parsed.v.unwrap_or([0.0; 3]),
        elapsed: None,
    };
    let out = cycle(&params, &input).ok_or(EvalError::Overflow)?;
    let reply = Reply {
        s: out.s,
        zmp: out.z,
        t: out.t,
        f: out.f,
    };
    serde_json::to_string(&reply).map_err(|e| EvalError::Json(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nominal::nominal;
    use crate::pendulum_world::nominal_start;

    #[test]
    fn nominal_state_evaluates_to_the_limit_cycle() {
        let p = Params::default();
        let v = [0.2, 0.0, 0.0];
        let c = nominal_start(&p, 1, v);
        let line = format!(r#"{{"v": [0.2, 0, 0], "lambda": 1, "com": {c:?}}}"#);
        let out: Value = serde_json::from_str(&eval_line(&line).unwrap()).unwrap();
        let n = nominal(&p, 1.0, v);
        let t = out["T"].as_f64().unwrap();
        assert!((t - n.t_step).abs() < 1e-9, "T {t}");
        let f: [f64; 2] = serde_json::from_value(out["F"].clone()).unwrap();
        assert!((f[0] - n.s[0]).abs() < 1e-9 && (f[1] - n.s[2]).abs() < 1e-9);
        let s: [f64; 4] = serde_json::from_value(out["s"].clone()).unwrap();
        assert_eq!(s, n.s);
        let z: [f64; 2] = serde_json::from_value(out["zmp"].clone()).unwrap();
        assert!(z[0].abs() < 1e-9 && z[1].abs() < 1e-9);
    }

    #[test]
    fn never_reaching_gives_null_t() {
        // moving fast towards and past the support foot, paper law
        let line = r#"{"params": {"law": "paper"}, "lambda": -1, "com": [0, 0, -0.05, 1.0]}"#;
        let out: Value = serde_json::from_str(&eval_line(line).unwrap()).unwrap();
        assert!(out["T"].is_null());
        assert_eq!(out["zmp"][1].as_f64(), Some(-0.035)); // (16) clamped, inner edge
    }

    #[test]
    fn errors_name_the_key() {
        let e = eval_line(r#"{"params": {"alpah": 1}, "lambda": 1, "com": [0,0,0,0]}"#);
        assert!(
            matches!(e, Err(EvalError::Key { ref key, .. }) if key == "params.alpah"),
            "{e:?}"
        );
        let e = eval_line(r#"{"params": {"alpha": "x"}, "lambda": 1, "com": [0,0,0,0]}"#);
        assert!(
            matches!(e, Err(EvalError::Key { ref key, .. }) if key == "params.alpha"),
            "{e:?}"
        );
        let e = eval_line(r#"{"params": {"delta": 0.01}, "lambda": 1, "com": [0,0,0,0]}"#);
        assert!(
            matches!(e, Err(EvalError::Key { ref key, .. }) if key == "params.delta"),
            "{e:?}"
        );
        assert!(eval_line(r#"{"lambda": -1.0, "com": [0,0,-0.05,0]}"#).is_ok());
        let e = eval_line(r#"{"lambda": 0, "com": [0,0,0,0]}"#);
        assert!(
            matches!(e, Err(EvalError::Key { ref key, .. }) if key == "lambda"),
            "{e:?}"
        );
        let e = eval_line(r#"{"lambda": 1, "com": [0,0,0]}"#);
        assert!(
            matches!(e, Err(EvalError::Key { ref key, .. }) if key == "com"),
            "{e:?}"
        );
        let e = eval_line(r#"{"lambda": 1, "com": [0,0,0,0], "x": 1}"#);
        assert!(
            matches!(e, Err(EvalError::Key { ref key, .. }) if key == "x"),
            "{e:?}"
        );
        assert!(matches!(eval_line("{"), Err(EvalError::Json(_))));
    }
}

//! Configuration errors that name file, line and key, and a small reader over
//! a TOML document that keeps every value's position so that each semantic
//! check can point at the offending line.
//!
//! One reader ([`TomlDoc`], in `toml.rs`) serves the scenario files
//! ([`crate::scenario`]) and the launcher's `launch.toml`:
//!
//! ```
//! use capstep_interfaces::config::TomlDoc;
//! let doc = TomlDoc::parse("x.toml", "rate = 100\n").unwrap();
//! let mut root = doc.root();
//! let rate = root.f64("rate").unwrap();
//! root.finish().unwrap();
//! assert_eq!(rate.map(|r| r.value), Some(100.0));
//! ```

use std::fmt;

mod toml;

pub use self::toml::{describe, At, Entry, Table, TomlDoc};

/// A bad configuration value. Display: `file:line: key 'k': message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError {
    /// The file as the user named it.
    pub file: String,
    /// 1-based line of the offending key or value; 0 when the file could not
    /// be read at all.
    pub line: usize,
    /// The offending key (its last component), empty when the error concerns
    /// the whole file.
    pub key: String,
    /// What is wrong, and what was expected.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.key.is_empty()) {
            (0, true) => write!(f, "{}: {}", self.file, self.message),
            (0, false) => write!(f, "{}: key '{}': {}", self.file, self.key, self.message),
            (_, true) => write!(f, "{}:{}: {}", self.file, self.line, self.message),
            (_, false) => write!(
                f,
                "{}:{}: key '{}': {}",
                self.file, self.line, self.key, self.message
            ),
        }
    }
}

impl std::error::Error for ConfigError {}

/// The text of the config file at `path` and its name as given, for
/// [`TomlDoc::parse`]; `what` names the kind of file in the error.
pub fn read_file(path: &std::path::Path, what: &str) -> Result<(String, String), ConfigError> {
    let file = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((file, text)),
        Err(e) => Err(ConfigError {
            file,
            line: 0,
            key: String::new(),
            message: format!("cannot read {what}: {e}"),
        }),
    }
}

/// A layer's parameters from its node's `--params-json` (the launch file's
/// table, which the launcher validated with file, line and key), or the
/// layer's defaults without one.
pub fn params_from_json<T: serde::de::DeserializeOwned + Default>(
    json: Option<&str>,
) -> Result<T, serde_json::Error> {
    json.map_or_else(|| Ok(T::default()), serde_json::from_str)
}

/// A layer's parameters from the JSON object a log recorded, with the keys
/// since retired (`retired`) dropped, so that logs written before their
/// removal still rebuild a core; any other unknown key stays an error.
pub fn from_recorded_json<T: serde::de::DeserializeOwned>(
    json: &str,
    retired: &[&str],
) -> serde_json::Result<T> {
    let mut v: serde_json::Value = serde_json::from_str(json)?;
    if let Some(m) = v.as_object_mut() {
        m.retain(|k, _| !retired.contains(&k.as_str()));
    }
    serde_json::from_value(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_file_line_key() {
        let e = ConfigError {
            file: "scenarios/x.toml".into(),
            line: 7,
            key: "impulse".into(),
            message: "expected 3 finite numbers".into(),
        };
        assert_eq!(
            e.to_string(),
            "scenarios/x.toml:7: key 'impulse': expected 3 finite numbers"
        );
    }

    #[test]
    fn syntax_error_has_line_and_key() {
        let e = TomlDoc::parse("a.toml", "x = 1\ny = [1, \nz = 3\n")
            .err()
            .unwrap();
        assert_eq!(e.file, "a.toml");
        assert!(e.line >= 2, "{e}");
        let e = TomlDoc::parse("a.toml", "x = 1\n\nrate = = 3\n")
            .err()
            .unwrap();
        assert_eq!((e.line, e.key.as_str()), (3, "rate"), "{e}");
    }

    #[test]
    fn unknown_key_is_rejected_at_its_line() {
        let doc = TomlDoc::parse("a.toml", "rate = 1\n\nrat = 2\n").unwrap();
        let mut root = doc.root();
        assert_eq!(root.f64("rate").unwrap().unwrap().value, 1.0);
        let e = root.finish().unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "rat"));
    }

    #[test]
    fn wrong_type_and_non_finite() {
        let doc = TomlDoc::parse("a.toml", "a = \"x\"\nb = inf\nc = -1\nd = [1, 2]\n").unwrap();
        let mut root = doc.root();
        let e = root.f64("a").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (1, "a"));
        let e = root.f64("b").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (2, "b"));
        let e = root.non_negative_f64("c").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (3, "c"));
        let e = root.f64_array::<3>("d").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (4, "d"));
        assert_eq!(e.message, "expected 3 finite numbers");
    }

    #[test]
    fn integers_are_numbers() {
        let doc = TomlDoc::parse("a.toml", "a = 1_000\nb = 0x10\nc = [1, 2.5, -3]\n").unwrap();
        let mut root = doc.root();
        assert_eq!(root.f64("a").unwrap().unwrap().value, 1000.0);
        assert_eq!(root.f64("b").unwrap().unwrap().value, 16.0);
        assert_eq!(
            root.f64_array::<3>("c").unwrap().unwrap().value,
            [1.0, 2.5, -3.0]
        );
        root.finish().unwrap();
    }

    #[test]
    fn key_on_line_handles_headers_and_assignments() {
        let key = |text: &str| TomlDoc::parse("a.toml", text).err().unwrap().key;
        assert_eq!(
            key("[process.balance]
[process.balance]
"),
            "balance"
        );
        assert_eq!(
            key("rate = 3
rate = 4
"),
            "rate"
        );
        assert_eq!(
            key("a.b = 3
a.b = 4
"),
            "b"
        );
    }

    #[test]
    fn positive_numbers_reject_non_finite_and_strings() {
        let doc = TomlDoc::parse("a.toml", "a = nan\nb = -inf\nc = '3'\nd = 1e3\ne = 0\n").unwrap();
        let mut t = doc.root();
        for (k, line) in [("a", 1), ("b", 2), ("c", 3)] {
            let e = t.positive_f64(k).unwrap_err();
            assert_eq!((e.line, e.key.as_str()), (line, k), "{e}");
        }
        assert_eq!(t.positive_f64("d").unwrap().unwrap().value, 1000.0);
        let e = t.positive_f64("e").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (5, "e"));
        t.finish().unwrap();
    }

    #[test]
    fn entries_are_in_file_order() {
        let doc = TomlDoc::parse("a.toml", "[p.zeta]\nx = 1\n[p.alpha]\ny = 2\n").unwrap();
        let mut root = doc.root();
        let mut p = root.table("p").unwrap().unwrap();
        let names: Vec<_> = p.entries().iter().map(|e| e.key.to_owned()).collect();
        assert_eq!(names, ["zeta", "alpha"]);
        p.finish().unwrap();
        root.finish().unwrap();
    }
}

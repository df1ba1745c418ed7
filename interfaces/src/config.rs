//! Configuration errors that name file, line and key, and a small reader over
//! a TOML document that keeps every value's position so that each semantic
//! check can point at the offending line.
//!
//! Used by the scenario files ([`crate::scenario`]) and meant to be reused by
//! the launcher for `launch.toml`:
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
use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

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

/// A value read from the document together with its 1-based line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct At<T> {
    pub value: T,
    pub line: usize,
}

/// A parsed TOML document that remembers its file name and text.
pub struct TomlDoc<'i> {
    file: String,
    text: &'i str,
    root: Spanned<DeTable<'i>>,
}

impl<'i> TomlDoc<'i> {
    /// Parses `text`; a syntax error names the line and, when the line has the
    /// form `key = ...`, the key.
    pub fn parse(file: &str, text: &'i str) -> Result<Self, ConfigError> {
        match DeTable::parse(text) {
            Ok(root) => Ok(Self {
                file: file.to_owned(),
                text,
                root,
            }),
            Err(e) => {
                let start = e.span().map(|s| s.start).unwrap_or(0);
                let line = line_of(text, start);
                let key = text
                    .lines()
                    .nth(line - 1)
                    .and_then(|l| l.split_once('='))
                    .map(|(k, _)| k.trim().trim_matches('"').to_owned())
                    .unwrap_or_default();
                Err(ConfigError {
                    file: file.to_owned(),
                    line,
                    key,
                    message: format!("invalid TOML: {}", e.message().trim()),
                })
            }
        }
    }

    /// The file name given to [`TomlDoc::parse`].
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The top-level table.
    pub fn root(&self) -> Table<'_, 'i> {
        Table {
            doc: self,
            table: self.root.get_ref(),
            span: self.root.span(),
            used: Vec::new(),
        }
    }

    /// 1-based line of a byte offset.
    pub fn line(&self, offset: usize) -> usize {
        line_of(self.text, offset)
    }

    /// An error at a byte span.
    pub fn error(&self, span: &Range<usize>, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.file.clone(),
            line: self.line(span.start),
            key: key.to_owned(),
            message: message.into(),
        }
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// One table of the document. Read its keys with the typed getters, then call
/// [`Table::finish`], which rejects every key that was not read.
pub struct Table<'a, 'i> {
    doc: &'a TomlDoc<'i>,
    table: &'a DeTable<'i>,
    span: Range<usize>,
    used: Vec<String>,
}

impl<'a, 'i> Table<'a, 'i> {
    fn get(&mut self, key: &str) -> Option<(&'a Spanned<DeValue<'i>>, Range<usize>)> {
        self.used.push(key.to_owned());
        let table: &'a DeTable<'i> = self.table;
        table
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == key)
            .map(|(k, v)| (v, k.span()))
    }

    /// An error on the line of this table's start.
    pub fn error(&self, key: &str, message: impl Into<String>) -> ConfigError {
        self.doc.error(&self.span, key, message)
    }

    /// 1-based line where this table starts.
    pub fn line(&self) -> usize {
        self.doc.line(self.span.start)
    }

    /// A number (TOML integer or float) that must be finite.
    pub fn f64(&mut self, key: &str) -> Result<Option<At<f64>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(None);
        };
        let line = self.doc.line(kspan.start);
        match number(v.get_ref()) {
            Some(x) if x.is_finite() => Ok(Some(At { value: x, line })),
            Some(_) => Err(self.doc.error(&kspan, key, "expected a finite number")),
            None => Err(self.doc.error(
                &kspan,
                key,
                format!("expected a number, found {}", kind(v.get_ref())),
            )),
        }
    }

    /// A required finite number.
    pub fn require_f64(&mut self, key: &str) -> Result<At<f64>, ConfigError> {
        self.f64(key)?
            .ok_or_else(|| self.error(key, "missing required key (a number)"))
    }

    /// A finite number that must be ≥ 0.
    pub fn non_negative_f64(&mut self, key: &str) -> Result<Option<At<f64>>, ConfigError> {
        match self.f64(key)? {
            Some(x) if x.value < 0.0 => Err(ConfigError {
                file: self.doc.file.clone(),
                line: x.line,
                key: key.to_owned(),
                message: format!("expected a number >= 0, found {}", x.value),
            }),
            other => Ok(other),
        }
    }

    /// An array of exactly `N` finite numbers.
    pub fn f64_array<const N: usize>(
        &mut self,
        key: &str,
    ) -> Result<Option<At<[f64; N]>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(None);
        };
        let bad = || {
            self.doc
                .error(&kspan, key, format!("expected {N} finite numbers"))
        };
        let DeValue::Array(items) = v.get_ref() else {
            return Err(bad());
        };
        if items.len() != N {
            return Err(bad());
        }
        let mut out = [0.0; N];
        for (o, item) in out.iter_mut().zip(items.iter()) {
            *o = number(item.get_ref())
                .filter(|x| x.is_finite())
                .ok_or_else(bad)?;
        }
        Ok(Some(At {
            value: out,
            line: self.doc.line(kspan.start),
        }))
    }

    /// Any float, NaN and ±∞ included (TOML `nan`, `-nan`, `inf`, `-inf`),
    /// or a string `"NaN:0x<16 hex digits>"` naming a NaN by its bits.
    pub fn any_f64(&mut self, key: &str) -> Result<Option<At<f64>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(None);
        };
        let line = self.doc.line(kspan.start);
        let value = match v.get_ref() {
            DeValue::Float(f) if f.as_str() == "-nan" => Some(-f64::NAN),
            DeValue::String(s) => s
                .strip_prefix("NaN:0x")
                .filter(|h| h.len() == 16)
                .and_then(|h| u64::from_str_radix(h, 16).ok())
                .map(f64::from_bits)
                .filter(|x| x.is_nan()),
            other => number(other),
        };
        value.map(|value| At { value, line }).map(Some).ok_or_else(|| {
            self.doc.error(
                &kspan,
                key,
                format!(
                    "expected a float (nan, inf, -inf, a number) or \"NaN:0x<16 hex digits>\" naming a NaN, found {}",
                    match v.get_ref() {
                        DeValue::String(s) => format!("\"{}\"", s.as_ref()),
                        other => kind(other).to_owned(),
                    }
                ),
            )
        })
    }

    /// An array of strings.
    pub fn str_array(&mut self, key: &str) -> Result<Option<At<Vec<&'a str>>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(None);
        };
        let bad = |found: &str| {
            self.doc.error(
                &kspan,
                key,
                format!("expected an array of strings, found {found}"),
            )
        };
        let DeValue::Array(items) = v.get_ref() else {
            return Err(bad(kind(v.get_ref())));
        };
        let mut out = Vec::with_capacity(items.len());
        for item in items.iter() {
            match item.get_ref() {
                DeValue::String(s) => out.push(s.as_ref()),
                other => return Err(bad(&format!("an array holding {}", kind(other)))),
            }
        }
        Ok(Some(At {
            value: out,
            line: self.doc.line(kspan.start),
        }))
    }

    /// A string.
    pub fn str(&mut self, key: &str) -> Result<Option<At<&'a str>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(None);
        };
        match v.get_ref() {
            DeValue::String(s) => Ok(Some(At {
                value: s.as_ref(),
                line: self.doc.line(kspan.start),
            })),
            other => Err(self.doc.error(
                &kspan,
                key,
                format!("expected a string, found {}", kind(other)),
            )),
        }
    }

    /// A boolean.
    pub fn bool(&mut self, key: &str) -> Result<Option<At<bool>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(None);
        };
        match v.get_ref() {
            DeValue::Boolean(b) => Ok(Some(At {
                value: *b,
                line: self.doc.line(kspan.start),
            })),
            other => Err(self.doc.error(
                &kspan,
                key,
                format!("expected true or false, found {}", kind(other)),
            )),
        }
    }

    /// A sub-table (`[key]` or `key = { ... }`).
    pub fn table(&mut self, key: &str) -> Result<Option<Table<'a, 'i>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(None);
        };
        match v.get_ref() {
            DeValue::Table(t) => Ok(Some(Table {
                doc: self.doc,
                table: t,
                span: kspan,
                used: Vec::new(),
            })),
            other => Err(self.doc.error(
                &kspan,
                key,
                format!("expected a table, found {}", kind(other)),
            )),
        }
    }

    /// An array of tables (`[[key]]`); empty when the key is absent.
    pub fn tables(&mut self, key: &str) -> Result<Vec<Table<'a, 'i>>, ConfigError> {
        let Some((v, kspan)) = self.get(key) else {
            return Ok(Vec::new());
        };
        let DeValue::Array(items) = v.get_ref() else {
            return Err(self.doc.error(
                &kspan,
                key,
                format!(
                    "expected an array of tables [[{key}]], found {}",
                    kind(v.get_ref())
                ),
            ));
        };
        items
            .iter()
            .map(|item| match item.get_ref() {
                DeValue::Table(t) => Ok(Table {
                    doc: self.doc,
                    table: t,
                    // Items of `[[key]]` may carry an empty span: fall back to the header key.
                    span: if item.span().is_empty() {
                        kspan.clone()
                    } else {
                        item.span()
                    },
                    used: Vec::new(),
                }),
                other => Err(self.doc.error(
                    &item.span(),
                    key,
                    format!("expected a table, found {}", kind(other)),
                )),
            })
            .collect()
    }

    /// Rejects every key of this table that no getter asked for.
    pub fn finish(self) -> Result<(), ConfigError> {
        for (k, _) in self.table.iter() {
            let name: &str = k.get_ref().as_ref();
            if !self.used.iter().any(|u| u == name) {
                let mut known = self.used.clone();
                known.sort();
                known.dedup();
                return Err(self.doc.error(
                    &k.span(),
                    name,
                    format!("unknown key (known keys: {})", known.join(", ")),
                ));
            }
        }
        Ok(())
    }
}

fn number(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Float(f) => {
            let s = f.as_str().replace('_', "");
            match s.as_str() {
                "inf" | "+inf" => Some(f64::INFINITY),
                "-inf" => Some(f64::NEG_INFINITY),
                "nan" | "+nan" | "-nan" => Some(f64::NAN),
                _ => s.parse().ok(),
            }
        }
        DeValue::Integer(i) => {
            let s = i.as_str().replace('_', "");
            i64::from_str_radix(&s, i.radix()).ok().map(|x| x as f64)
        }
        _ => None,
    }
}

fn kind(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a datetime",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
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
}

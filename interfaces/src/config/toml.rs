//! The one reader over a TOML document (scenario files, launch files): it
//! keeps every key's position, so each check can name file, line and key in
//! a [`ConfigError`]. Typed getters mark keys read and [`Table::finish`]
//! rejects the rest; tables with free-form keys (`[process.<name>]`, `env`)
//! are iterated with [`Table::entries`], and raw spanned values
//! ([`Table::raw`]) go to a layer's own params struct for validation.

use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use super::ConfigError;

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
    /// Parses `text`. A syntax error (duplicate tables and keys included)
    /// names its line and the key on that line: `k` of `k = ...`, or the last
    /// component of a table header `[a.b.k]`.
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
                    .nth(line.saturating_sub(1))
                    .map(key_on_line)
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

    /// The document's text.
    pub fn text(&self) -> &'i str {
        self.text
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

/// The key a line defines: `k` of `k = v`, `k` of `[a.k]` or `[[a.k]]`.
fn key_on_line(line: &str) -> String {
    let l = line.trim();
    let unquote = |s: &str| s.trim().trim_matches('"').trim_matches('\'').to_owned();
    if let Some(h) = l.strip_prefix('[') {
        let h = h.trim_start_matches('[');
        let h = h.split(']').next().unwrap_or("");
        return h.rsplit('.').next().map(unquote).unwrap_or_default();
    }
    l.split_once('=')
        .map(|(k, _)| k.rsplit('.').next().map(unquote).unwrap_or_default())
        .unwrap_or_default()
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
    /// The raw spanned value of `key` and the span of the key; marks it read.
    pub fn raw(&mut self, key: &str) -> Option<(&'a Spanned<DeValue<'i>>, Range<usize>)> {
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
        let Some((v, kspan)) = self.raw(key) else {
            return Ok(None);
        };
        let line = self.doc.line(kspan.start);
        match number(v.get_ref()) {
            Some(x) if x.is_finite() => Ok(Some(At { value: x, line })),
            Some(_) => Err(self.doc.error(&kspan, key, "expected a finite number")),
            None => Err(self.doc.error(
                &kspan,
                key,
                format!("expected a number, found {}", describe(v.get_ref())),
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
        let Some((v, kspan)) = self.raw(key) else {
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
        let Some((v, kspan)) = self.raw(key) else {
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
                        other => describe(other).to_owned(),
                    }
                ),
            )
        })
    }

    /// An array of strings.
    pub fn str_array(&mut self, key: &str) -> Result<Option<At<Vec<&'a str>>>, ConfigError> {
        let Some((v, kspan)) = self.raw(key) else {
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
            return Err(bad(&describe(v.get_ref())));
        };
        let mut out = Vec::with_capacity(items.len());
        for item in items.iter() {
            match item.get_ref() {
                DeValue::String(s) => out.push(s.as_ref()),
                other => return Err(bad(&format!("an array holding {}", describe(other)))),
            }
        }
        Ok(Some(At {
            value: out,
            line: self.doc.line(kspan.start),
        }))
    }

    /// A string.
    pub fn str(&mut self, key: &str) -> Result<Option<At<&'a str>>, ConfigError> {
        self.typed(key, "a string", |v| match v {
            DeValue::String(s) => Some(s.as_ref()),
            _ => None,
        })
    }

    /// A boolean.
    pub fn bool(&mut self, key: &str) -> Result<Option<At<bool>>, ConfigError> {
        self.typed(key, "true or false", |v| match v {
            DeValue::Boolean(b) => Some(*b),
            _ => None,
        })
    }

    /// A sub-table (`[key]` or `key = { ... }`).
    pub fn table(&mut self, key: &str) -> Result<Option<Table<'a, 'i>>, ConfigError> {
        let Some((v, kspan)) = self.raw(key) else {
            return Ok(None);
        };
        self.sub_table(v, kspan, key).map(Some)
    }

    /// `v` as a table whose errors point at `span` (its key).
    fn sub_table(
        &self,
        v: &'a Spanned<DeValue<'i>>,
        span: Range<usize>,
        key: &str,
    ) -> Result<Table<'a, 'i>, ConfigError> {
        match v.get_ref() {
            DeValue::Table(t) => Ok(Table {
                doc: self.doc,
                table: t,
                span,
                used: Vec::new(),
            }),
            other => Err(self.doc.error(
                &span,
                key,
                format!("expected a table, found {}", describe(other)),
            )),
        }
    }

    /// An array of tables (`[[key]]`); empty when the key is absent.
    pub fn tables(&mut self, key: &str) -> Result<Vec<Table<'a, 'i>>, ConfigError> {
        let Some((v, kspan)) = self.raw(key) else {
            return Ok(Vec::new());
        };
        let DeValue::Array(items) = v.get_ref() else {
            return Err(self.doc.error(
                &kspan,
                key,
                format!(
                    "expected an array of tables [[{key}]], found {}",
                    describe(v.get_ref())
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
                    format!("expected a table, found {}", describe(other)),
                )),
            })
            .collect()
    }

    /// Rejects every key of this table that no getter asked for, the first
    /// in file order.
    pub fn finish(self) -> Result<(), ConfigError> {
        let mut known = self.used.clone();
        known.sort();
        known.dedup();
        let mut keys: Vec<_> = self.table.iter().collect();
        keys.sort_by_key(|(k, _)| k.span().start);
        for (k, _) in keys {
            let name: &str = k.get_ref().as_ref();
            if !self.used.iter().any(|u| u == name) {
                return Err(self.doc.error(
                    &k.span(),
                    name,
                    format!("unknown key (known keys: {})", known.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// Every entry, in file order (tables with free-form keys); marks them
    /// all as read.
    pub fn entries(&mut self) -> Vec<Entry<'a, 'i>> {
        let table: &'a DeTable<'i> = self.table;
        let mut out: Vec<Entry<'a, 'i>> = table
            .iter()
            .map(|(k, v)| Entry {
                key: k.get_ref().as_ref(),
                key_span: k.span(),
                value: v,
            })
            .collect();
        out.sort_by_key(|e| e.key_span.start);
        self.used.extend(out.iter().map(|e| e.key.to_owned()));
        out
    }

    /// The sub-table of an [`Entry`].
    pub fn entry_table(&self, e: &Entry<'a, 'i>) -> Result<Table<'a, 'i>, ConfigError> {
        self.sub_table(e.value, e.key_span.clone(), e.key)
    }

    fn typed<T>(
        &mut self,
        key: &str,
        expected: &str,
        f: impl FnOnce(&'a DeValue<'i>) -> Option<T>,
    ) -> Result<Option<At<T>>, ConfigError> {
        let Some((v, kspan)) = self.raw(key) else {
            return Ok(None);
        };
        match f(v.get_ref()) {
            Some(value) => Ok(Some(At {
                value,
                line: self.doc.line(kspan.start),
            })),
            None => Err(self.doc.error(
                &kspan,
                key,
                format!("expected {expected}, found {}", describe(v.get_ref())),
            )),
        }
    }

    /// A finite number > 0.
    pub fn positive_f64(&mut self, key: &str) -> Result<Option<At<f64>>, ConfigError> {
        self.typed(key, "a finite number > 0", |v| {
            number(v).filter(|x: &f64| x.is_finite() && *x > 0.0)
        })
    }

    /// A non-negative integer.
    pub fn u64(&mut self, key: &str) -> Result<Option<At<u64>>, ConfigError> {
        self.typed(key, "an integer >= 0", |v| match v {
            DeValue::Integer(i) => {
                u64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).ok()
            }
            _ => None,
        })
    }

    /// A string, or an array of strings (a string becomes a one-element list).
    pub fn str_list(&mut self, key: &str) -> Result<Option<At<Vec<String>>>, ConfigError> {
        self.typed(key, "a string or an array of strings", |v| match v {
            DeValue::String(s) => Some(vec![s.to_string()]),
            DeValue::Array(items) => items
                .iter()
                .map(|i| match i.get_ref() {
                    DeValue::String(s) => Some(s.to_string()),
                    _ => None,
                })
                .collect(),
            _ => None,
        })
    }
}

/// One entry of a table with free-form keys ([`Table::entries`]).
pub struct Entry<'a, 'i> {
    pub key: &'a str,
    pub key_span: Range<usize>,
    pub value: &'a Spanned<DeValue<'i>>,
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

/// A short description of a value for error messages.
pub fn describe(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("the string \"{s}\""),
        DeValue::Integer(i) => format!("the integer {}", i.as_str()),
        DeValue::Float(f) => format!("the float {}", f.as_str()),
        DeValue::Boolean(b) => format!("the boolean {b}"),
        DeValue::Datetime(_) => "a datetime".to_owned(),
        DeValue::Array(_) => "an array".to_owned(),
        DeValue::Table(_) => "a table".to_owned(),
    }
}

//! A reader over a TOML document that keeps every key's position, so each
//! check of `launch.toml` can name file, line and key in a
//! [`ConfigError`]. Unlike a plain serde derive it also iterates tables with
//! free-form keys (`[process.<name>]`, `env`) and hands out raw spanned
//! values (`params`) for validation against a layer's own params struct.

use std::ops::Range;

use capstep_interfaces::config::ConfigError;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// A parsed document with its file name and text.
pub struct Doc<'i> {
    file: String,
    text: &'i str,
    root: Spanned<DeTable<'i>>,
}

impl<'i> Doc<'i> {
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

    /// The top-level table.
    pub fn root(&self) -> Tab<'_, 'i> {
        Tab {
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

    /// The file name given to [`Doc::parse`].
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The document's text.
    pub fn text(&self) -> &'i str {
        self.text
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

/// A value with the line of its key.
#[derive(Debug, Clone, PartialEq)]
pub struct At<T> {
    pub value: T,
    pub line: usize,
}

/// One table. Read keys with the typed getters, then [`Tab::finish`]
/// rejects every key no getter asked for.
pub struct Tab<'a, 'i> {
    doc: &'a Doc<'i>,
    table: &'a DeTable<'i>,
    span: Range<usize>,
    used: Vec<String>,
}

/// One entry of a table with free-form keys.
pub struct Entry<'a, 'i> {
    pub key: &'a str,
    pub key_span: Range<usize>,
    pub value: &'a Spanned<DeValue<'i>>,
}

impl<'a, 'i> Tab<'a, 'i> {
    /// 1-based line of the table's header (or of its key).
    pub fn line(&self) -> usize {
        self.doc.line(self.span.start)
    }

    /// The raw spanned value of `key` and the span of the key.
    pub fn raw(&mut self, key: &str) -> Option<(&'a Spanned<DeValue<'i>>, Range<usize>)> {
        self.used.push(key.to_owned());
        let table: &'a DeTable<'i> = self.table;
        table
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == key)
            .map(|(k, v)| (v, k.span()))
    }

    /// Every entry, in file order; marks them all as read.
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

    /// A string.
    pub fn str(&mut self, key: &str) -> Result<Option<At<&'a str>>, ConfigError> {
        self.typed(key, "a string", |v| match v {
            DeValue::String(s) => Some(s.as_ref()),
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

    /// A boolean.
    pub fn bool(&mut self, key: &str) -> Result<Option<At<bool>>, ConfigError> {
        self.typed(key, "true or false", |v| match v {
            DeValue::Boolean(b) => Some(*b),
            _ => None,
        })
    }

    /// A sub-table (`[key]` or `key = { ... }`).
    pub fn table(&mut self, key: &str) -> Result<Option<Tab<'a, 'i>>, ConfigError> {
        let Some((v, kspan)) = self.raw(key) else {
            return Ok(None);
        };
        match v.get_ref() {
            DeValue::Table(t) => Ok(Some(Tab {
                doc: self.doc,
                table: t,
                span: kspan,
                used: Vec::new(),
            })),
            other => Err(self.doc.error(
                &kspan,
                key,
                format!("expected a table, found {}", describe(other)),
            )),
        }
    }

    /// The sub-table of an [`Entry`].
    pub fn entry_table(&self, e: &Entry<'a, 'i>) -> Result<Tab<'a, 'i>, ConfigError> {
        match e.value.get_ref() {
            DeValue::Table(t) => Ok(Tab {
                doc: self.doc,
                table: t,
                span: e.key_span.clone(),
                used: Vec::new(),
            }),
            other => Err(self.doc.error(
                &e.key_span,
                e.key,
                format!("expected a table, found {}", describe(other)),
            )),
        }
    }

    /// Rejects every key of this table that no getter asked for.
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
}

/// A TOML integer or float as f64; `inf`/`nan` included (callers reject them).
fn number(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Float(f) => f.as_str().parse().ok(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_on_line_handles_headers_and_assignments() {
        assert_eq!(key_on_line("[process.balance]"), "balance");
        assert_eq!(key_on_line("  [[a.\"b c\"]] # x"), "b c");
        assert_eq!(key_on_line("rate = 3"), "rate");
        assert_eq!(key_on_line("a.b = 3"), "b");
        assert_eq!(key_on_line("# comment"), "");
    }

    #[test]
    fn numbers_reject_non_finite_and_strings() {
        let doc = Doc::parse("a.toml", "a = nan\nb = -inf\nc = '3'\nd = 1e3\ne = 0\n").unwrap();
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
        let doc = Doc::parse("a.toml", "[p.zeta]\nx = 1\n[p.alpha]\ny = 2\n").unwrap();
        let mut root = doc.root();
        let mut p = root.table("p").unwrap().unwrap();
        let names: Vec<_> = p.entries().iter().map(|e| e.key.to_owned()).collect();
        assert_eq!(names, ["zeta", "alpha"]);
        p.finish().unwrap();
        root.finish().unwrap();
    }
}

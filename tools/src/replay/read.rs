//! Reading a capstep log back: every readable record in file order, the
//! metadata, and where and why a damaged file ends. Never panics on a bad
//! file: a truncated or corrupted one yields what precedes the damage plus a
//! [`Damage`] note; a file that is not a capstep log is an error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use capstep_interfaces::Message;
use mcap::read::{ChunkFlattener, Options};
use mcap::records::Record;

use crate::logger::schema::{mcap_topic, schema_name};

/// One logged message, undecoded.
#[derive(Debug, Clone)]
pub struct Raw {
    /// Log time: the cycle's sim time, ns.
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// A channel of the log.
#[derive(Debug, Clone)]
pub struct Channel {
    pub schema: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub messages: Vec<Raw>,
}

/// Why a log ends before its summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Damage {
    /// What the reader found.
    pub reason: String,
}

/// A log read into memory.
#[derive(Debug, Clone)]
pub struct Log {
    pub path: PathBuf,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Channels by MCAP topic (`/sensors`, `/tf`, ...).
    pub channels: BTreeMap<String, Channel>,
    /// `Some` when the file ends early (truncated, corrupted, not finalized).
    pub damage: Option<Damage>,
}

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

impl Log {
    /// Reads `path`. Errors only when nothing can be read (no such file, not
    /// an MCAP file); damage after the header is reported in [`Log::damage`].
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let buf = std::fs::read(path)
            .with_context(|| format!("cannot read the log {}", path.display()))?;
        Self::parse(path, &buf)
    }

    /// Parses the bytes of a log file named `path`.
    pub fn parse(path: &Path, buf: &[u8]) -> anyhow::Result<Self> {
        if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
            bail!(
                "{}: not an MCAP file (no MCAP magic at its start)",
                path.display()
            );
        }
        let mut log = Log {
            path: path.to_owned(),
            metadata: BTreeMap::new(),
            channels: BTreeMap::new(),
            damage: None,
        };
        let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
        let mut topic_of: BTreeMap<u16, String> = BTreeMap::new();
        let reader = ChunkFlattener::new_with_options(
            buf,
            Options::IgnoreEndMagic | Options::ValidateChunkCrcs,
        )
        .with_context(|| format!("{}: cannot start reading", path.display()))?;
        let mut ended = false;
        for record in reader {
            let record = match record {
                Ok(r) => r,
                Err(e) => {
                    log.damage = Some(Damage {
                        reason: e.to_string(),
                    });
                    break;
                }
            };
            match record {
                Record::Schema { header, .. } => {
                    schemas.insert(header.id, (header.name.clone(), header.encoding.clone()));
                }
                Record::Channel(c) => {
                    let (schema, schema_encoding) =
                        schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    topic_of.insert(c.id, c.topic.clone());
                    log.channels.entry(c.topic.clone()).or_insert(Channel {
                        schema,
                        schema_encoding,
                        message_encoding: c.message_encoding.clone(),
                        messages: Vec::new(),
                    });
                }
                Record::Message { header, data } => {
                    let Some(topic) = topic_of.get(&header.channel_id) else {
                        log.damage = Some(Damage {
                            reason: format!(
                                "a message names channel {} which was never defined",
                                header.channel_id
                            ),
                        });
                        break;
                    };
                    if let Some(ch) = log.channels.get_mut(topic) {
                        ch.messages.push(Raw {
                            log_time: header.log_time,
                            data: data.into_owned(),
                        });
                    }
                }
                Record::Metadata(m) => {
                    log.metadata.insert(m.name, m.metadata);
                }
                Record::DataEnd(_) | Record::Footer(_) => {
                    ended = true;
                    break;
                }
                _ => {}
            }
        }
        if !ended && log.damage.is_none() {
            log.damage = Some(Damage {
                reason: "the file ends without its summary (the logger was killed or the file cut)"
                    .into(),
            });
        }
        Ok(log)
    }

    /// Where the readable part ends, for messages: the last cycle's log time.
    pub fn end_note(&self) -> Option<String> {
        let d = self.damage.as_ref()?;
        let last = self
            .channels
            .values()
            .filter_map(|c| c.messages.last())
            .map(|m| m.log_time)
            .max();
        Some(match last {
            Some(t) => format!(
                "{}: the log ends early at t = {:.3} s (sim time of the last readable message): {}",
                self.path.display(),
                t as f64 * 1e-9,
                d.reason
            ),
            None => format!(
                "{}: the log ends before any message: {}",
                self.path.display(),
                d.reason
            ),
        })
    }

    /// Every message of `T`'s topic, decoded, in file order. Empty when the
    /// log has no such channel; an error when its schema is not `T`'s or a
    /// message does not decode.
    pub fn messages<T: Message>(&self) -> anyhow::Result<Vec<T>> {
        let topic = mcap_topic(T::TOPIC);
        let Some(ch) = self.channels.get(&topic) else {
            return Ok(Vec::new());
        };
        let want = schema_name::<T>();
        if ch.schema != want || ch.message_encoding != "json" || ch.schema_encoding != "jsonschema"
        {
            bail!(
                "{}: topic {topic} has schema {:?} ({} / {}), expected {want:?} (jsonschema / json)",
                self.path.display(),
                ch.schema,
                ch.schema_encoding,
                ch.message_encoding
            );
        }
        ch.messages
            .iter()
            .enumerate()
            .map(|(i, m)| {
                serde_json::from_slice::<T>(&m.data).map_err(|e| {
                    let hint = if m.data.windows(4).any(|w| w == b"null") {
                        " (a NaN or infinite value, which JSON cannot hold, was logged as null)"
                    } else {
                        ""
                    };
                    anyhow::anyhow!(
                        "{}: message {i} of {topic} (t = {:.3} s) does not decode as {want}: {e}{hint}",
                        self.path.display(),
                        m.log_time as f64 * 1e-9
                    )
                })
            })
            .collect()
    }

    /// Like [`Log::messages`], but a missing or empty topic is an error.
    pub fn required<T: Message>(&self, why: &str) -> anyhow::Result<Vec<T>> {
        let v = self.messages::<T>()?;
        if v.is_empty() {
            bail!(
                "{}: no messages on {} ({why}); topics in the log: {}",
                self.path.display(),
                mcap_topic(T::TOPIC),
                self.topic_list()
            );
        }
        Ok(v)
    }

    fn topic_list(&self) -> String {
        let v: Vec<String> = self
            .channels
            .iter()
            .map(|(t, c)| format!("{t} ({})", c.messages.len()))
            .collect();
        v.join(", ")
    }

    /// A metadata value.
    pub fn meta(&self, record: &str, key: &str) -> Option<&str> {
        self.metadata.get(record)?.get(key).map(String::as_str)
    }
}

//! Where the logger's messages go: each is encoded once and written to the
//! file and sent to the live view's subscribers, with per-topic counts.
//!
//! Test hook: with `CAPSTEP_LOG_REFERENCE=FILE` in its environment the
//! logger also writes, for every capstep message as it came off the bus, one
//! JSON line `{"topic", "k", "floats": ["<16 hex digits>", ...]}` with the
//! bits of its floats in field order (straight from the struct, not through
//! the encoder): the values the pipeline published, that the third-party
//! readers compare the log with (`tools/capstep/tests/clients/`).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};

use anyhow::Context;
use capstep_interfaces::bus::HasHeader;
use capstep_interfaces::Message;
use foxglove::Encode;

use super::foxglove::log_time_ns;
use super::live::Live;
use super::ros2;
use super::schema::mcap_topic;
use super::writer::{is_disk_full, ChannelSpec, Counts, DiskFull, LogWriter, TopicStats};
use crate::leaves::{leaves, Leaf};

/// Environment variable naming the reference file (test hook).
pub const REFERENCE_ENV: &str = "CAPSTEP_LOG_REFERENCE";

pub struct Recorder {
    file: Option<LogWriter>,
    live: Option<Live>,
    stats: BTreeMap<String, TopicStats>,
    buf: Vec<u8>,
    leaves: Vec<Leaf>,
    /// Latest sim time seen, s: the log time of requests and console lines.
    t: f64,
    reference: Option<BufWriter<File>>,
    /// The file's path, and why it was abandoned (its file system is full).
    path: String,
    disk_full: Option<DiskFull>,
}

impl Recorder {
    /// Records to `file` and/or `live`, with stats for every channel of `specs`.
    pub fn new(
        file: Option<LogWriter>,
        live: Option<Live>,
        specs: &[ChannelSpec],
    ) -> anyhow::Result<Self> {
        let reference = match std::env::var_os(REFERENCE_ENV) {
            Some(p) => Some(BufWriter::new(File::create(&p).with_context(|| {
                format!("{REFERENCE_ENV}: cannot create {}", p.to_string_lossy())
            })?)),
            None => None,
        };
        Ok(Self {
            path: file
                .as_ref()
                .map_or_else(String::new, |f| f.path().display().to_string()),
            disk_full: None,
            file,
            live,
            stats: specs
                .iter()
                .map(|s| (s.topic.clone(), TopicStats::default()))
                .collect(),
            buf: Vec::with_capacity(4096),
            leaves: Vec::with_capacity(128),
            t: 0.0,
            reference,
        })
    }

    /// `topic` has a message every `n` cycles (the display rate).
    pub fn set_every(&mut self, topic: &str, n: u64) {
        if let Some(s) = self.stats.get_mut(topic) {
            s.every = n;
        }
    }

    /// Latest sim time seen, s.
    pub fn sim_time(&self) -> f64 {
        self.t
    }

    fn put(
        &mut self,
        topic: &str,
        log_time: u64,
        k: Option<u64>,
        nonfinite: bool,
    ) -> anyhow::Result<()> {
        if let Some(f) = &mut self.file {
            let r = f.write(topic, log_time, &self.buf);
            self.file_result(r)?;
        }
        if self.disk_full.is_some() && self.live.is_none() {
            // Counts are of what was recorded: nothing is, any more.
            return Ok(());
        }
        if let Some(l) = &self.live {
            l.log(topic, log_time, &self.buf);
        }
        if let Some(s) = self.stats.get_mut(topic) {
            s.see(k, nonfinite);
        }
        Ok(())
    }

    /// Encodes a capstep message into `buf`; whether it holds a NaN or ±∞.
    fn encode<T: Message>(&mut self, msg: &T, k: Option<u64>) -> anyhow::Result<bool> {
        ros2::encode(msg, &mut self.buf)
            .with_context(|| format!("encode {} as CDR", ros2::schema_name::<T>()))?;
        leaves(msg, &mut self.leaves)?;
        let nonfinite = self
            .leaves
            .iter()
            .any(|l| matches!(l, Leaf::F(b) if !f64::from_bits(*b).is_finite()));
        if let Some(r) = &mut self.reference {
            let floats: Vec<String> = self
                .leaves
                .iter()
                .filter_map(|l| match l {
                    Leaf::F(b) => Some(format!("{b:016x}")),
                    _ => None,
                })
                .collect();
            let line = serde_json::json!({"topic": mcap_topic(T::TOPIC), "k": k, "floats": floats});
            writeln!(r, "{line}")?;
        }
        Ok(nonfinite)
    }

    /// Records a cycle message at its sim time.
    pub fn cycle<T: Message + HasHeader>(&mut self, msg: &T) -> anyhow::Result<()> {
        let h = *msg.header();
        self.t = self.t.max(h.t);
        let nonfinite = self.encode(msg, Some(h.k))?;
        self.put(
            &mcap_topic(T::TOPIC),
            log_time_ns(h.t),
            Some(h.k),
            nonfinite,
        )
    }

    /// Records a request (no header) at the latest sim time seen.
    pub fn request<T: Message>(&mut self, msg: &T) -> anyhow::Result<()> {
        let nonfinite = self.encode(msg, None)?;
        self.put(&mcap_topic(T::TOPIC), log_time_ns(self.t), None, nonfinite)
    }

    /// Records a Foxglove message of cycle `k` (if any) at sim time `t`;
    /// `nonfinite`: it left out an element holding a NaN or ±∞.
    pub fn foxglove<M: Encode>(
        &mut self,
        topic: &str,
        k: Option<u64>,
        t: f64,
        msg: &M,
        nonfinite: bool,
    ) -> anyhow::Result<()> {
        self.buf.clear();
        msg.encode(&mut self.buf)
            .map_err(|e| anyhow::anyhow!("encode {topic}: {e}"))?;
        self.put(topic, log_time_ns(t), k, nonfinite)
    }

    /// Records already encoded bytes on `topic` at log time 0.
    pub fn raw(&mut self, topic: &str, data: &[u8]) -> anyhow::Result<()> {
        self.buf.clear();
        self.buf.extend_from_slice(data);
        self.put(topic, 0, None, false)
    }

    /// A write to the file failed with `r`: a full file system abandons the
    /// file (nothing more is written to it); any other error is returned.
    fn file_result(&mut self, r: anyhow::Result<()>) -> anyhow::Result<()> {
        let Err(e) = r else { return Ok(()) };
        if !is_disk_full(&e) {
            return Err(e);
        }
        let bytes = self.file.take().map_or(0, LogWriter::abandon);
        tracing::warn!(path = %self.path, bytes, t = self.t, "the log's file system is full: stopped writing ({e:#})");
        self.disk_full = Some(DiskFull {
            t: self.t,
            bytes,
            error: format!("{e:#}"),
        });
        Ok(())
    }

    /// Set once the file was abandoned because its file system is full.
    pub fn disk_full(&self) -> Option<&DiskFull> {
        self.disk_full.as_ref()
    }

    /// Closes the file's chunk when due, and tells the live view the sim time.
    pub fn tick(&mut self) -> anyhow::Result<()> {
        if let Some(f) = &mut self.file {
            let r = f.flush_if_due();
            self.file_result(r)?;
        }
        if let Some(l) = &mut self.live {
            l.time(log_time_ns(self.t));
        }
        Ok(())
    }

    /// Closes the file's current chunk now.
    pub fn flush_now(&mut self) -> anyhow::Result<()> {
        if let Some(f) = &mut self.file {
            let r = f.flush_now();
            self.file_result(r)?;
        }
        Ok(())
    }

    pub fn stats(&self) -> &BTreeMap<String, TopicStats> {
        &self.stats
    }

    /// Finalizes the file (if any) and stops the live view; the counts.
    pub fn finish(mut self) -> anyhow::Result<Counts> {
        if let Some(r) = &mut self.reference {
            r.flush()?;
        }
        if let Some(l) = self.live.take() {
            l.stop();
        }
        if let Some(mut f) = self.file.take() {
            match f.finish(&self.stats) {
                Ok(counts) => return Ok(counts),
                Err(e) => {
                    self.file = Some(f);
                    self.file_result(Err(e))?;
                }
            }
        }
        let mut counts = Counts::new(&self.path, &self.stats);
        counts.disk_full = self.disk_full.take();
        Ok(counts)
    }
}

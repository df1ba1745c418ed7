//! The MCAP file of a run: one channel per bus topic (`/<topic>`, schema
//! `capstep.<Type>`, jsonschema + json, see [`super::schema`]) plus the viewer
//! channels, zstd chunks closed at least every [`FLUSH_EVERY`] of wall time,
//! per-topic counts with the cycle gaps seen, and a `capstep.counts` metadata
//! record written when the file is finalized.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use capstep_interfaces::bus::{visit_topic, HasHeader, TopicVisitor};
use capstep_interfaces::{Message, TOPICS};
use serde::Serialize;

use super::foxglove::{log_time_ns, MARKERS_TOPIC, TF_TOPIC};
use super::{exact, schema};

/// A chunk is closed (and its bytes handed to the OS) at least this often,
/// so that a SIGKILL loses at most this much of the run.
pub const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// Name of the metadata record with the counts, written at the end.
pub const COUNTS: &str = "capstep.counts";

/// What was logged of one topic.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TopicStats {
    pub messages: u64,
    /// First and last cycle k seen (cycle topics).
    pub first_k: Option<u64>,
    pub last_k: Option<u64>,
    /// Cycles missing between first_k and last_k: lost on the way.
    pub dropped: u64,
    /// Messages whose k was not above the previous one's (a second publisher).
    pub repeated: u64,
    /// Messages holding a NaN or ±∞ (logged exactly, see [`super::exact`]):
    /// a layer published a non-finite value.
    pub nonfinite: u64,
}

impl TopicStats {
    fn see(&mut self, k: Option<u64>, nonfinite: bool) {
        self.messages += 1;
        self.nonfinite += u64::from(nonfinite);
        let Some(k) = k else { return };
        match self.last_k {
            None => self.first_k = Some(k),
            Some(last) if k > last => self.dropped += k - last - 1,
            Some(_) => {
                self.repeated += 1;
                return;
            }
        }
        self.last_k = Some(k);
    }
}

struct Schemas;
impl TopicVisitor for Schemas {
    type Output = (String, serde_json::Value);
    fn visit<T: Message>(self) -> Self::Output {
        (schema::schema_name::<T>(), schema::json_schema::<T>())
    }
}

/// The log being written.
pub struct LogWriter {
    w: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    channels: HashMap<&'static str, u16>,
    tf: u16,
    markers: u16,
    seq: HashMap<u16, u32>,
    stats: BTreeMap<String, TopicStats>,
    buf: Vec<u8>,
    /// Latest sim time seen, s: the log time of request messages.
    t: f64,
    last_flush: Instant,
}

impl LogWriter {
    /// Creates `path` with every channel and the `metadata` records.
    pub fn create(path: &Path, metadata: &[mcap::records::Metadata]) -> anyhow::Result<Self> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // A chunk closes at 1 MiB of messages, or at the latest after
            // FLUSH_EVERY: a killed logger loses at most that much.
            .chunk_size(Some(1 << 20))
            .profile("")
            .library(format!("capstep {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .context("start the MCAP file")?;
        let mut channels = HashMap::new();
        let mut stats = BTreeMap::new();
        for topic in TOPICS {
            let (name, json) = visit_topic(topic, Schemas)?;
            let sid = w.add_schema(&name, "jsonschema", json.to_string().as_bytes())?;
            let meta = BTreeMap::from([("bus_topic".to_owned(), (*topic).to_owned())]);
            let cid = w.add_channel(sid, &schema::mcap_topic(topic), "json", &meta)?;
            channels.insert(*topic, cid);
            stats.insert(schema::mcap_topic(topic), TopicStats::default());
        }
        // The launcher's process events (a restart's gap, swaps): not a
        // cycle topic, so not in TOPICS.
        {
            use capstep_interfaces::ProcessEvent;
            let topic = ProcessEvent::TOPIC;
            let json = schema::json_schema::<ProcessEvent>();
            let sid = w.add_schema(
                &schema::schema_name::<ProcessEvent>(),
                "jsonschema",
                json.to_string().as_bytes(),
            )?;
            let meta = BTreeMap::from([("bus_topic".to_owned(), topic.to_owned())]);
            let cid = w.add_channel(sid, &schema::mcap_topic(topic), "json", &meta)?;
            channels.insert(topic, cid);
        }
        let none = BTreeMap::new();
        let sid = w.add_schema(
            schema::FRAME_TRANSFORMS,
            "jsonschema",
            schema::frame_transforms().to_string().as_bytes(),
        )?;
        let tf = w.add_channel(sid, TF_TOPIC, "json", &none)?;
        let sid = w.add_schema(
            schema::SCENE_UPDATE,
            "jsonschema",
            schema::scene_update().to_string().as_bytes(),
        )?;
        let markers = w.add_channel(sid, MARKERS_TOPIC, "json", &none)?;
        for topic in [TF_TOPIC, MARKERS_TOPIC] {
            stats.insert(topic.to_owned(), TopicStats::default());
        }
        for m in metadata {
            w.write_metadata(m)?;
        }
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "robot.urdf".into(),
            media_type: "application/xml".into(),
            data: std::borrow::Cow::Borrowed(capstep_model::robot::DEFAULT_URDF.as_bytes()),
        })?;
        w.flush()?;
        Ok(Self {
            w,
            path: path.to_owned(),
            channels,
            tf,
            markers,
            seq: HashMap::new(),
            stats,
            buf: Vec::with_capacity(4096),
            t: 0.0,
            last_flush: Instant::now(),
        })
    }

    fn put(
        &mut self,
        channel: u16,
        topic: &str,
        log_time: u64,
        k: Option<u64>,
        nonfinite: bool,
    ) -> anyhow::Result<()> {
        let seq = self.seq.entry(channel).or_insert(0);
        *seq = seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time,
            publish_time: log_time,
        };
        self.w.write_to_known_channel(&header, &self.buf)?;
        if let Some(s) = self.stats.get_mut(topic) {
            s.see(k, nonfinite);
        }
        Ok(())
    }

    /// Logs a cycle message at its sim time.
    pub fn cycle<T: Message + HasHeader>(&mut self, msg: &T) -> anyhow::Result<()> {
        let h = *msg.header();
        self.t = self.t.max(h.t);
        let nonfinite = exact::to_json(msg, &mut self.buf)?;
        let ch = self.channels[T::TOPIC];
        self.put(
            ch,
            &schema::mcap_topic(T::TOPIC),
            log_time_ns(h.t),
            Some(h.k),
            nonfinite,
        )
    }

    /// Logs a request (no header) at the latest sim time seen.
    pub fn request<T: Message>(&mut self, msg: &T) -> anyhow::Result<()> {
        let nonfinite = exact::to_json(msg, &mut self.buf)?;
        let ch = self.channels[T::TOPIC];
        self.put(
            ch,
            &schema::mcap_topic(T::TOPIC),
            log_time_ns(self.t),
            None,
            nonfinite,
        )
    }

    /// Logs a viewer message (`/tf` or `/markers`) of cycle `k` at sim time `t`.
    /// A transform or marker with a NaN or ±∞ (a `null` in `msg`) is left out
    /// of it: the viewer keeps showing its last pose.
    pub fn viewer(
        &mut self,
        topic: &str,
        k: u64,
        t: f64,
        msg: &serde_json::Value,
    ) -> anyhow::Result<()> {
        let ch = if topic == TF_TOPIC {
            self.tf
        } else {
            self.markers
        };
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg)?;
        let nonfinite = self.buf.windows(4).any(|w| w == b"null");
        if nonfinite {
            let mut clean = msg.clone();
            drop_nulls(&mut clean);
            self.buf.clear();
            serde_json::to_writer(&mut self.buf, &clean)?;
        }
        self.put(ch, topic, log_time_ns(t), Some(k), nonfinite)
    }

    /// Closes the current chunk if the last one was closed [`FLUSH_EVERY`] ago.
    pub fn flush_if_due(&mut self) -> anyhow::Result<()> {
        if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.flush_now()?;
        }
        Ok(())
    }

    /// Closes the current chunk now.
    pub fn flush_now(&mut self) -> anyhow::Result<()> {
        self.w.flush().context("flush the MCAP file")?;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Time until the next flush is due.
    pub fn until_flush(&self) -> Duration {
        FLUSH_EVERY.saturating_sub(self.last_flush.elapsed())
    }

    pub fn stats(&self) -> &BTreeMap<String, TopicStats> {
        &self.stats
    }

    /// Writes the counts and the summary with its index; returns the counts.
    pub fn finish(mut self) -> anyhow::Result<Counts> {
        let counts = Counts::new(&self.path, &self.stats);
        let mut m = BTreeMap::new();
        for (topic, s) in &self.stats {
            m.insert(topic.clone(), serde_json::to_string(s)?);
        }
        m.insert("cycles".into(), counts.cycles.to_string());
        m.insert("messages".into(), counts.messages.to_string());
        m.insert("dropped".into(), counts.dropped.to_string());
        m.insert("nonfinite".into(), counts.nonfinite.to_string());
        self.w.write_metadata(&mcap::records::Metadata {
            name: COUNTS.into(),
            metadata: m,
        })?;
        self.w.finish().context("write the MCAP summary")?;
        Ok(counts)
    }
}

/// Removes from every array the elements that still hold a `null` after
/// their own arrays were cleaned: the innermost transform or marker with a
/// non-finite number.
fn drop_nulls(v: &mut serde_json::Value) -> bool {
    use serde_json::Value;
    match v {
        Value::Null => true,
        Value::Array(a) => {
            a.retain_mut(|x| !drop_nulls(x));
            false
        }
        Value::Object(o) => {
            let mut any = false;
            for x in o.values_mut() {
                any |= drop_nulls(x);
            }
            any
        }
        _ => false,
    }
}

/// The totals printed at exit and written into the file.
#[derive(Debug, Clone, Serialize)]
pub struct Counts {
    pub path: String,
    /// Cycles of the run: Sensors messages logged.
    pub cycles: u64,
    pub messages: u64,
    pub dropped: u64,
    /// Messages holding a NaN or ±∞, all topics (see [`TopicStats::nonfinite`]).
    pub nonfinite: u64,
    pub topics: BTreeMap<String, u64>,
}

impl Counts {
    fn new(path: &Path, stats: &BTreeMap<String, TopicStats>) -> Self {
        let sensors = schema::mcap_topic(capstep_interfaces::Sensors::TOPIC);
        Self {
            path: path.display().to_string(),
            cycles: stats.get(&sensors).map_or(0, |s| s.messages),
            messages: stats.values().map(|s| s.messages).sum(),
            dropped: stats.values().map(|s| s.dropped).sum(),
            nonfinite: stats.values().map(|s| s.nonfinite).sum(),
            topics: stats.iter().map(|(t, s)| (t.clone(), s.messages)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viewer_elements_with_a_non_finite_number_are_left_out() {
        let mut v = serde_json::json!({"transforms": [
            {"child_frame_id": "a", "translation": {"x": 1.0, "y": null}},
            {"child_frame_id": "b", "translation": {"x": 2.0, "y": 0.0}}],
            "entities": [{"id": "com", "spheres": [{"pose": {"x": null}}, {"pose": {"x": 3.0}}]}]});
        drop_nulls(&mut v);
        assert_eq!(v["transforms"].as_array().unwrap().len(), 1);
        assert_eq!(v["transforms"][0]["child_frame_id"], "b");
        assert_eq!(v["entities"][0]["spheres"].as_array().unwrap().len(), 1);
        assert_eq!(v["entities"][0]["spheres"][0]["pose"]["x"], 3.0);
    }

    #[test]
    fn stats_count_gaps_and_repeats() {
        let mut s = TopicStats::default();
        for k in [3, 4, 5, 8, 8, 9] {
            s.see(Some(k), false);
        }
        assert_eq!(s.messages, 6);
        assert_eq!(s.first_k, Some(3));
        assert_eq!(s.last_k, Some(9));
        assert_eq!(s.dropped, 2);
        assert_eq!(s.repeated, 1);
    }
}

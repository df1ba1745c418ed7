//! The MCAP file of a run: the channels it is given (see [`super::channels`]),
//! zstd chunks closed at least every [`FLUSH_EVERY`] of wall time or of sim
//! time, and a `capstep.counts` metadata record with the per-topic counts
//! (and the cycle gaps seen) written when the file is finalized. A full file
//! system ([`is_disk_full`]) ends the file where it is ([`LogWriter::abandon`]).

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use capstep_interfaces::Message;
use serde::Serialize;

use super::schema;

/// A chunk is closed (and its bytes handed to the OS) at least this often,
/// of wall time and of sim time, so that a SIGKILL loses at most this much
/// of the run (in lockstep, sim time runs faster than the wall clock).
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
    /// Messages holding a NaN or ±∞ (logged exactly; for the display
    /// topics: an element left out): a layer published a non-finite value.
    pub nonfinite: u64,
    /// A message every this many cycles (the display topics), else 1.
    #[serde(skip_serializing_if = "is_one")]
    pub every: u64,
}

fn is_one(n: &u64) -> bool {
    *n <= 1
}

impl TopicStats {
    pub fn see(&mut self, k: Option<u64>, nonfinite: bool) {
        self.messages += 1;
        self.nonfinite += u64::from(nonfinite);
        let Some(k) = k else { return };
        match self.last_k {
            None => self.first_k = Some(k),
            Some(last) if k > last => self.dropped += (k - last) / self.every.max(1) - 1,
            Some(_) => {
                self.repeated += 1;
                return;
            }
        }
        self.last_k = Some(k);
    }
}

/// One channel of the file: its topic, schema and message encoding.
#[derive(Debug, Clone)]
pub struct ChannelSpec {
    /// MCAP topic, e.g. `/sensors`.
    pub topic: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub schema_data: Vec<u8>,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// The log being written.
pub struct LogWriter {
    w: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    channels: HashMap<String, u16>,
    seq: HashMap<u16, u32>,
    /// Messages written since the last chunk was closed.
    unflushed: usize,
    last_flush: Instant,
    /// Log time of the newest message when the last chunk was closed, ns.
    flushed_log_time: u64,
    newest_log_time: u64,
}

impl LogWriter {
    /// Creates `path` with the `metadata` records, the URDF attachment and
    /// `channels`. The first chunk holds the schemas and channels together
    /// with the first messages: no chunk is ever without a message index.
    pub fn create(
        path: &Path,
        metadata: &[mcap::records::Metadata],
        channels: &[ChannelSpec],
    ) -> anyhow::Result<Self> {
        Self::create_for(
            path,
            metadata,
            channels,
            capstep_model::robot::DEFAULT_URDF,
            None,
        )
    }

    /// Like [`LogWriter::create`], with `urdf` as the attached robot
    /// description (`launch --robot`) and `config` as its attached robot
    /// config (`robot.toml`, `--robot-config`).
    pub fn create_for(
        path: &Path,
        metadata: &[mcap::records::Metadata],
        channels: &[ChannelSpec],
        urdf: &str,
        config: Option<&str>,
    ) -> anyhow::Result<Self> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // A chunk closes at 1 MiB of messages, or at the latest after
            // FLUSH_EVERY of wall or sim time: a killed logger loses at most that much.
            .chunk_size(Some(1 << 20))
            .profile("")
            .library(format!("capstep {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .context("start the MCAP file")?;
        // Metadata and the attachments first: writing either closes the open
        // chunk, and a chunk of schemas and channels alone (no message, so no
        // message index) is what Foxglove Studio 1.48 refuses to open.
        for m in metadata {
            w.write_metadata(m)?;
        }
        let config = config.map(|c| ("robot.toml", "application/toml", c));
        for (name, media_type, text) in [("robot.urdf", "application/xml", urdf)]
            .into_iter()
            .chain(config)
        {
            w.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: name.into(),
                media_type: media_type.into(),
                data: std::borrow::Cow::Borrowed(text.as_bytes()),
            })?;
        }
        let mut ids = HashMap::new();
        let mut schemas: HashMap<(String, Vec<u8>), u16> = HashMap::new();
        for c in channels {
            let key = (c.schema_name.clone(), c.schema_data.clone());
            let sid = match schemas.get(&key) {
                Some(id) => *id,
                None => {
                    let id = w.add_schema(&c.schema_name, &c.schema_encoding, &c.schema_data)?;
                    schemas.insert(key, id);
                    id
                }
            };
            let cid = w.add_channel(sid, &c.topic, &c.message_encoding, &c.metadata)?;
            ids.insert(c.topic.clone(), cid);
        }
        Ok(Self {
            w,
            path: path.to_owned(),
            channels: ids,
            seq: HashMap::new(),
            unflushed: 0,
            last_flush: Instant::now(),
            flushed_log_time: 0,
            newest_log_time: 0,
        })
    }

    /// Writes one message of `topic` (a channel given to [`Self::create`]).
    pub fn write(&mut self, topic: &str, log_time: u64, data: &[u8]) -> anyhow::Result<()> {
        let Some(&channel) = self.channels.get(topic) else {
            anyhow::bail!("the log has no channel {topic}");
        };
        let seq = self.seq.entry(channel).or_insert(0);
        *seq = seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time,
            publish_time: log_time,
        };
        self.w.write_to_known_channel(&header, data)?;
        self.unflushed += 1;
        self.newest_log_time = self.newest_log_time.max(log_time);
        Ok(())
    }

    /// Closes the current chunk if the last one was closed [`FLUSH_EVERY`]
    /// ago, of wall time or of log (sim) time, and it holds a message.
    pub fn flush_if_due(&mut self) -> anyhow::Result<()> {
        let sim_due = self.newest_log_time.saturating_sub(self.flushed_log_time)
            >= FLUSH_EVERY.as_nanos() as u64;
        if self.unflushed > 0 && (sim_due || self.last_flush.elapsed() >= FLUSH_EVERY) {
            self.flush_now()?;
        }
        Ok(())
    }

    /// Closes the current chunk now.
    pub fn flush_now(&mut self) -> anyhow::Result<()> {
        self.w.flush().context("flush the MCAP file")?;
        self.last_flush = Instant::now();
        self.flushed_log_time = self.newest_log_time;
        self.unflushed = 0;
        Ok(())
    }

    /// Stops writing without another byte: the chunk being written and the
    /// buffered bytes are dropped, so the file ends after its last complete
    /// chunk (plus a torn record that readers stop at). Returns the file's
    /// size, bytes.
    pub fn abandon(self) -> u64 {
        let (file, _unwritten) = self.w.into_inner().into_parts();
        file.metadata().map_or(0, |m| m.len())
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the counts and the summary with its index.
    pub fn finish(&mut self, stats: &BTreeMap<String, TopicStats>) -> anyhow::Result<Counts> {
        let counts = Counts::new(&self.path.display().to_string(), stats);
        let mut m = BTreeMap::new();
        for (topic, s) in stats {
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

/// Whether `e` says the file system is full (ENOSPC) or a disk quota is
/// exhausted (EDQUOT).
pub fn is_disk_full(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        let io = c
            .downcast_ref::<std::io::Error>()
            .or_else(|| match c.downcast_ref() {
                Some(mcap::McapError::Io(io)) => Some(io),
                _ => None,
            });
        io.is_some_and(|io| {
            matches!(
                io.kind(),
                std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded
            )
        })
    })
}

/// The file was abandoned because its file system is full.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiskFull {
    /// Sim time of the newest message when a write failed, s.
    pub t: f64,
    /// Size of the file as left, bytes.
    pub bytes: u64,
    pub error: String,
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
    /// Set when the file system filled: the file ends there, not finalized.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disk_full: Option<DiskFull>,
}

impl Counts {
    /// The totals of `stats`; `path` is the file ("" when none was written).
    pub fn new(path: &str, stats: &BTreeMap<String, TopicStats>) -> Self {
        let sensors = schema::mcap_topic(capstep_interfaces::Sensors::TOPIC);
        Self {
            path: path.to_owned(),
            cycles: stats.get(&sensors).map_or(0, |s| s.messages),
            messages: stats.values().map(|s| s.messages).sum(),
            dropped: stats.values().map(|s| s.dropped).sum(),
            nonfinite: stats.values().map(|s| s.nonfinite).sum(),
            topics: stats.iter().map(|(t, s)| (t.clone(), s.messages)).collect(),
            disk_full: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn a_full_disk_or_quota_is_told_from_other_errors() {
        use std::io::Error;
        let mcap = |e: Error| anyhow::Error::from(mcap::McapError::Io(e)).context("flush");
        // ENOSPC, EDQUOT (Linux), through mcap or not, under context.
        assert!(is_disk_full(&mcap(Error::from_raw_os_error(28))));
        assert!(is_disk_full(&mcap(Error::from_raw_os_error(122))));
        assert!(is_disk_full(
            &anyhow::Error::from(Error::from_raw_os_error(28)).context("create")
        ));
        // EACCES, EIO, and an mcap error that is not I/O.
        assert!(!is_disk_full(&mcap(Error::from_raw_os_error(13))));
        assert!(!is_disk_full(&mcap(Error::from_raw_os_error(5))));
        assert!(!is_disk_full(&anyhow::Error::from(
            mcap::McapError::UnknownChannel(0, 7)
        )));
    }

    #[test]
    fn a_log_on_a_full_device_fails_as_disk_full() {
        // Writes to /dev/full fail with ENOSPC; the URDF attachment alone
        // overflows the write buffer.
        let specs = crate::channels::all().unwrap();
        match LogWriter::create(Path::new("/dev/full"), &[], &specs) {
            Err(e) => assert!(is_disk_full(&e), "{e:#}"),
            Ok(_) => panic!("writing /dev/full succeeded"),
        }
    }
}

//! Reading a capstep log back: every readable record in file order, the
//! metadata, and where and why a damaged file ends. Never panics on a bad
//! file: a truncated or corrupted one yields what precedes the damage plus a
//! [`Damage`] note; a file that is not a capstep log is an error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use capstep_interfaces::Message;
use mcap::parse_record;
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use capstep_logger::schema::{json_schema_name, mcap_topic};
use capstep_logger::{exact, ros2};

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
    /// The schema's text (a ros2msg definition, a JSON schema, ...).
    pub schema_data: Vec<u8>,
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
    /// The attached robot description (`robot.urdf`), if any.
    pub urdf: Option<String>,
    /// The attached robot config (`robot.toml`, `launch --robot-config`).
    pub robot_config: Option<String>,
}

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

type Decoder<T> = fn(&[u8]) -> Result<T, String>;
/// Largest record or (decompressed) chunk a log may hold: 256 MiB (the
/// logger's chunks are 8 MiB).
const RECORD_LIMIT: usize = 256 << 20;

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
            urdf: None,
            robot_config: None,
        };
        let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
        let mut topic_of: BTreeMap<u16, String> = BTreeMap::new();
        // Chunks are checked against their CRC before any of their records is
        // used, and no record or chunk may claim more than RECORD_LIMIT bytes
        // (a corrupted length must not become a huge allocation).
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(RECORD_LIMIT),
        );
        let mut rest = buf;
        let mut ended = false;
        while let Some(event) = reader.next_event() {
            let record = match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(rest.len());
                    reader.insert(len).copy_from_slice(&rest[..len]);
                    reader.notify_read(len);
                    rest = &rest[len..];
                    continue;
                }
                Ok(LinearReadEvent::Record { data, opcode }) => parse_record(opcode, data),
                Err(e) => Err(e),
            };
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
                Record::Schema { header, data } => {
                    schemas.insert(
                        header.id,
                        (
                            header.name.clone(),
                            header.encoding.clone(),
                            data.into_owned(),
                        ),
                    );
                }
                Record::Channel(c) => {
                    let (schema, schema_encoding, schema_data) =
                        schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    topic_of.insert(c.id, c.topic.clone());
                    log.channels.entry(c.topic.clone()).or_insert(Channel {
                        schema,
                        schema_encoding,
                        schema_data,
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
                Record::Attachment { header, data, .. } if header.name == "robot.urdf" => {
                    log.urdf = Some(String::from_utf8_lossy(&data).into_owned());
                }
                Record::Attachment { header, data, .. } if header.name == "robot.toml" => {
                    log.robot_config = Some(String::from_utf8_lossy(&data).into_owned());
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

    /// Every message of `T`'s topic, decoded, in file order: ROS 2 CDR
    /// (`ros2msg` + `cdr`, today's logger) or JSON (`jsonschema` + `json`,
    /// logs written before it, read bit-exactly by [`exact`]). Empty when
    /// the log has no such channel; an error when its schema is not `T`'s or
    /// a message does not decode.
    pub fn messages<T: Message>(&self) -> anyhow::Result<Vec<T>> {
        let topic = mcap_topic(T::TOPIC);
        let Some(ch) = self.channels.get(&topic) else {
            return Ok(Vec::new());
        };
        let encodings = (ch.schema_encoding.as_str(), ch.message_encoding.as_str());
        let (want, decode): (String, Decoder<T>) = match encodings {
            (ros2::SCHEMA_ENCODING, ros2::MESSAGE_ENCODING) => {
                let want = ros2::schema_name::<T>();
                let current = ros2::ros2msg::<T>().map_err(|e| anyhow::anyhow!("{want}: {e}"))?;
                if ch.schema == want && ch.schema_data != current.as_bytes() {
                    // A log of an older (or newer) layout of the message:
                    // decoded by its own schema, field by field.
                    let text = String::from_utf8_lossy(&ch.schema_data).into_owned();
                    let layout = ros2::Layout::parse(&text).map_err(|e| {
                        anyhow::anyhow!(
                            "{}: topic {topic}: its ros2msg schema does not parse: {e}",
                            self.path.display()
                        )
                    })?;
                    return self.decode_each(&topic, &want, ch, |d| {
                        layout.decode::<T>(d).map_err(|e| e.to_string())
                    });
                }
                (want, |d| ros2::decode::<T>(d).map_err(|e| e.to_string()))
            }
            ("jsonschema", "json") => (json_schema_name::<T>(), exact::from_json::<T>),
            (se, me) => bail!(
                "{}: topic {topic} is encoded as {se} / {me}, expected ros2msg / cdr (or jsonschema / json)",
                self.path.display()
            ),
        };
        if ch.schema != want {
            bail!(
                "{}: topic {topic} has schema {:?} ({} / {}), expected {want:?} (ros2msg / cdr, or jsonschema / json)",
                self.path.display(),
                ch.schema,
                ch.schema_encoding,
                ch.message_encoding
            );
        }
        self.decode_each(&topic, &want, ch, decode)
    }

    fn decode_each<T>(
        &self,
        topic: &str,
        want: &str,
        ch: &Channel,
        decode: impl Fn(&[u8]) -> Result<T, String>,
    ) -> anyhow::Result<Vec<T>> {
        ch.messages
            .iter()
            .enumerate()
            .map(|(i, m)| {
                decode(&m.data).map_err(|e| {
                    anyhow::anyhow!(
                        "{}: message {i} of {topic} (t = {:.3} s) does not decode as {want}: {e}",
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

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::Sensors;
    use capstep_logger::channels;
    use capstep_logger::record::Recorder;
    use capstep_logger::writer::LogWriter;

    /// A recorder writing `path` with every channel.
    fn recorder(path: &Path) -> Recorder {
        let specs = channels::all().unwrap();
        let file = LogWriter::create(path, &[], &specs).unwrap();
        Recorder::new(Some(file), None, &specs).unwrap()
    }

    /// A finalized log of `n` Sensors cycles, flushed into a chunk every 10.
    fn small_log(n: u64) -> Vec<u8> {
        let path =
            std::env::temp_dir().join(format!("capstep-read-{}-{n}.mcap", std::process::id()));
        let mut w = recorder(&path);
        for k in 0..n {
            let mut s = Sensors::default();
            s.header.k = k;
            s.header.t = k as f64 * 0.01;
            s.gyro = [k as f64 * 0.1, -1.0 / 3.0, 1e-300];
            w.cycle(&s).unwrap();
            if k % 10 == 9 {
                w.flush_now().unwrap();
            }
        }
        let counts = w.finish().unwrap();
        assert_eq!(counts.cycles, n);
        let buf = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        buf
    }

    #[test]
    fn a_finalized_log_reads_back_bit_exact() {
        let buf = small_log(30);
        let log = Log::parse(Path::new("t.mcap"), &buf).unwrap();
        assert_eq!(log.damage, None);
        let s: Vec<Sensors> = log.messages().unwrap();
        assert_eq!(s.len(), 30);
        assert_eq!(s[7].gyro[0].to_bits(), (7.0f64 * 0.1).to_bits());
        assert_eq!(s[7].gyro[1].to_bits(), (-1.0f64 / 3.0).to_bits());
        assert_eq!(log.channels["/sensors"].messages[7].log_time, 70_000_000);
        assert_eq!(
            log.meta(capstep_logger::writer::COUNTS, "cycles"),
            Some("30")
        );
    }

    /// A JSON log of capstep main at b2ac1bb (tools/capstep/tests/fixtures) reads
    /// bit-exactly: the NaN, NaN payload, ±∞ and -0.0 its scenario injected.
    #[test]
    fn a_json_log_of_the_old_logger_reads_bit_exact() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../capstep/tests/fixtures/json-log-b2ac1bb.mcap"
        );
        let log = Log::read(Path::new(path)).unwrap();
        assert_eq!(log.damage, None);
        assert_eq!(log.channels["/sensors"].message_encoding, "json");
        let s: Vec<Sensors> = log.messages().unwrap();
        assert_eq!(s.len(), 51);
        assert!(s.iter().enumerate().all(|(i, m)| m.header.k == i as u64));
        assert_eq!(s[20].q.left.knee.to_bits(), 0x7ff8_0000_0000_0000);
        assert_eq!(s[24].gyro[1].to_bits(), 0xfff8_0000_0000_0001);
        assert_eq!(s[28].accel[2], f64::INFINITY);
        assert_eq!(s[32].foot_force[0], f64::NEG_INFINITY);
        assert_eq!(s[36].qd.right.ankle_roll.to_bits(), (-0.0f64).to_bits());
        assert!(s[23].gyro.iter().all(|v| v.is_finite()));
        let states: Vec<capstep_interfaces::State> = log.messages().unwrap();
        assert_eq!(states.len(), 51);
    }

    #[test]
    fn nan_infinities_negative_zero_and_nan_payloads_read_back_bit_exact() {
        let path =
            std::env::temp_dir().join(format!("capstep-read-nan-{}.mcap", std::process::id()));
        let specials = [
            f64::NAN.to_bits(),
            (-f64::NAN).to_bits(),
            0x7ff8_0000_0000_0001,
            0x7ff0_0000_0000_0001,
            f64::INFINITY.to_bits(),
            f64::NEG_INFINITY.to_bits(),
            (-0.0f64).to_bits(),
            1, // smallest subnormal
        ];
        let mut w = recorder(&path);
        let mut sent = Vec::new();
        for (k, b) in specials.iter().enumerate() {
            let mut s = Sensors::default();
            s.header.k = k as u64;
            s.header.t = k as f64 * 0.01;
            s.gyro = [f64::from_bits(*b), 0.25, -0.0];
            s.q.right.knee = f64::from_bits(specials[(k + 3) % specials.len()]);
            w.cycle(&s).unwrap();
            sent.push(s);
        }
        let counts = w.finish().unwrap();
        // Every message holds a NaN or ±∞ in its gyro or its knee.
        assert_eq!(counts.nonfinite, 8);
        let log = Log::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let back: Vec<Sensors> = log.messages().unwrap();
        assert_eq!(back.len(), sent.len());
        let bits = |s: &Sensors| {
            let mut v = Vec::new();
            capstep_logger::leaves::leaves(s, &mut v).unwrap();
            v
        };
        for (a, b) in sent.iter().zip(&back) {
            assert_eq!(bits(a), bits(b), "k {}", a.header.k);
        }
    }

    /// An abandoned file (the logger's disk filled) ends after its last
    /// closed chunk: the open chunk's messages are not written.
    #[test]
    fn an_abandoned_log_reads_up_to_its_last_closed_chunk() {
        let path =
            std::env::temp_dir().join(format!("capstep-abandon-{}.mcap", std::process::id()));
        let specs = channels::all().unwrap();
        let mut w = LogWriter::create(&path, &[], &specs).unwrap();
        for k in 0..25u64 {
            let mut s = Sensors::default();
            s.header.k = k;
            s.header.t = k as f64 * 0.01;
            let mut buf = Vec::new();
            ros2::encode(&s, &mut buf).unwrap();
            w.write("/sensors", (s.header.t * 1e9) as u64, &buf)
                .unwrap();
            if k % 10 == 9 {
                w.flush_now().unwrap();
            }
        }
        let bytes = w.abandon();
        assert_eq!(bytes, std::fs::metadata(&path).unwrap().len());
        let log = Log::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let ks: Vec<u64> = log
            .messages::<Sensors>()
            .unwrap()
            .iter()
            .map(|s| s.header.k)
            .collect();
        assert_eq!(ks, (0..20).collect::<Vec<_>>());
        assert!(log.damage.is_some());
        assert!(log.meta(capstep_logger::writer::COUNTS, "cycles").is_none());
    }

    #[test]
    fn every_truncation_and_corruption_is_a_note_or_an_error_never_a_panic() {
        let buf = small_log(40);
        let mut last = 0;
        for cut in (0..buf.len()).step_by(37) {
            match Log::parse(Path::new("cut.mcap"), &buf[..cut]) {
                Ok(log) => {
                    let n = log.messages::<Sensors>().unwrap().len();
                    // Cut in the summary: every message is there.
                    assert!(
                        log.damage.is_some() || n == 40,
                        "cut at {cut} of {}",
                        buf.len()
                    );
                    // Whole chunks only, more of them the later the cut.
                    assert!(n >= last && n % 10 == 0, "cut {cut}: {n} after {last}");
                    last = n;
                }
                Err(e) => assert!(cut < 8, "cut {cut}: {e}"),
            }
        }
        assert_eq!(last, 40);
        for at in (8..buf.len()).step_by(5) {
            let mut bad = buf.clone();
            bad[at] ^= 0xff;
            if let Ok(log) = Log::parse(Path::new("bad.mcap"), &bad) {
                // A flipped byte may break a record, a chunk CRC or a message.
                let _ = log.messages::<Sensors>();
                let _ = log.end_note();
            }
        }
    }
}

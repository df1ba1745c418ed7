//! `capstep replay` on real logs: --verify of each layer is identical on the
//! run that made the log and finds the first difference when the recorded
//! controller differs; republishing on the bus delivers the logged messages
//! bit-exact at the logged pace; bad logs (truncated, corrupted, SIGKILLed,
//! wrong schema, missing topics, not MCAP) get clear errors, never a panic.

mod common;

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use capstep_interfaces::State;
use common::{dir, run_pipeline, Proc, EXE};

/// The log of one 2 s lockstep run, shared by the tests of this file.
fn real_log() -> &'static PathBuf {
    static LOG: OnceLock<PathBuf> = OnceLock::new();
    LOG.get_or_init(|| {
        let log = dir("replay").join("run.mcap");
        let counts = run_pipeline("replay", &log, "2");
        assert_eq!(counts["cycles"], 201, "{counts}");
        assert_eq!(counts["dropped"], 0, "{counts}");
        log
    })
}

fn replay(args: &[&str]) -> Output {
    Command::new(EXE).arg("replay").args(args).output().unwrap()
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn every_layer_verifies_identical_on_its_own_run() {
    let log = real_log().to_str().unwrap();
    for layer in ["estimator", "balance", "motion"] {
        let o = replay(&[log, "--verify", layer]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{layer}: {out}\n{err}");
        assert!(
            out.contains(&format!("identical: {layer}: 201 cycles, 201 compared")),
            "{out}"
        );
    }
}

#[test]
fn balance_verify_throughput_is_measured_and_fast() {
    let log = real_log().to_str().unwrap();
    let o = replay(&[log, "--verify", "balance", "--repeat", "300"]);
    let (out, _) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    let rate: f64 = out
        .split(" M cycles/s")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no rate in {out}"));
    eprintln!("balance verify: {rate} M cycles/s");
    // The target is 1 M/s (measured 1.1-1.5 M/s on a loaded 2-core machine);
    // the bound leaves room for a CI machine busy with other tests.
    assert!(rate > 0.3, "{out}");
}

/// Copies `src` to `dst`, passing each message through `edit_channel` and
/// replacing the metadata with `metadata`.
fn rewrite(
    src: &Path,
    dst: &Path,
    edit_channel: impl Fn(&mcap::Channel<'static>) -> mcap::Channel<'static>,
    metadata: &[(&str, BTreeMap<String, String>)],
) {
    let buf = std::fs::read(src).unwrap();
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(dst).unwrap())).unwrap();
    for (name, m) in metadata {
        w.write_metadata(&mcap::records::Metadata {
            name: (*name).to_owned(),
            metadata: m.clone(),
        })
        .unwrap();
    }
    let mut channels: BTreeMap<u16, Arc<mcap::Channel<'static>>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let owned = mcap::Channel {
            id: m.channel.id,
            topic: m.channel.topic.clone(),
            schema: m.channel.schema.as_ref().map(|s| {
                Arc::new(mcap::Schema {
                    id: s.id,
                    name: s.name.clone(),
                    encoding: s.encoding.clone(),
                    data: Cow::Owned(s.data.to_vec()),
                })
            }),
            message_encoding: m.channel.message_encoding.clone(),
            metadata: m.channel.metadata.clone(),
        };
        let ch = channels
            .entry(m.channel.id)
            .or_insert_with(|| Arc::new(edit_channel(&owned)))
            .clone();
        w.write(&mcap::Message {
            channel: ch,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: Cow::Owned(m.data.to_vec()),
        })
        .unwrap();
    }
    w.finish().unwrap();
}

fn run_meta(balance: &str) -> Vec<(&'static str, BTreeMap<String, String>)> {
    let p = BTreeMap::from([
        ("estimator".to_owned(), "default".to_owned()),
        ("balance".to_owned(), balance.to_owned()),
        ("motion".to_owned(), "default".to_owned()),
    ]);
    let run = BTreeMap::from([("control_hz".to_owned(), "100".to_owned())]);
    vec![("capstep", run), ("capstep.params", p)]
}

#[test]
fn a_changed_controller_is_reported_with_its_first_difference() {
    let d = dir("changed");
    let same = d.join("same.mcap");
    rewrite(
        real_log(),
        &same,
        |c| c.clone(),
        &run_meta(common::BALANCE_PARAMS),
    );
    let o = replay(&[same.to_str().unwrap(), "--verify", "balance"]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    // The run used alpha = 0.055; verifying with the default alpha = 0.05.
    let changed = d.join("changed.mcap");
    rewrite(real_log(), &changed, |c| c.clone(), &run_meta("default"));
    let o = replay(&[changed.to_str().unwrap(), "--verify", "balance"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(out.starts_with("DIFFERENT: balance"), "{out}");
    assert!(
        out.contains("/step_plan: ") && out.contains("first at cycle k = "),
        "{out}"
    );
    assert!(
        out.contains("  logged:     ") && out.contains("  recomputed: "),
        "{out}"
    );
    assert!(
        out.contains("max |logged - recomputed| per differing field"),
        "{out}"
    );
}

#[test]
fn republished_messages_arrive_bit_exact_at_the_logged_pace() {
    let log = real_log().to_str().unwrap();
    let instance = format!("replaytest-bus-{}", std::process::id());
    let echo = Proc::start(
        "echo",
        &[
            "echo",
            "state",
            "--instance",
            &instance,
            "--count",
            "201",
            "--timeout",
            "30",
        ],
    );
    std::thread::sleep(Duration::from_millis(500));
    let t = Instant::now();
    let o = replay(&[
        log,
        "--instance",
        &instance,
        "--topics",
        "state,sensors",
        "--speed",
        "4",
    ]);
    let wall = t.elapsed().as_secs_f64();
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{err}");
    assert!(
        out.contains("replayed 402 messages of sensors, state"),
        "{out}"
    );
    // 2 s of sim time at 4x: 0.5 s, plus the 0.5 s linger and start-up.
    assert!((0.9..4.0).contains(&wall), "{wall} s");
    let (code, lines, _) = echo.finish();
    assert_eq!(code, Some(0));
    assert_eq!(lines.len(), 201);
    let buf = std::fs::read(real_log()).unwrap();
    let logged: Vec<State> = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/state")
        .map(|m| cdr::deserialize(&m.data).unwrap())
        .collect();
    for (line, l) in lines.iter().zip(&logged) {
        let got: State = serde_json::from_str(line).unwrap();
        assert_eq!(got.header.k, l.header.k);
        for (a, b) in got.c.iter().zip(&l.c) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(&got, l);
    }
}

#[test]
fn a_truncated_log_verifies_what_is_readable_and_says_where_it_ends() {
    let buf = std::fs::read(real_log()).unwrap();
    let d = dir("trunc");
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &buf[..buf.len() * 3 / 4]).unwrap();
    let o = replay(&[cut.to_str().unwrap(), "--verify", "estimator"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{err}");
    assert!(err.contains("the log ends early at t = "), "{err}");
    assert!(out.contains("identical: estimator"), "{out}");
    // Corrupted bytes at a few places: a chunk CRC or decompression error
    // where they hit a chunk (bytes in a message index, which the reader
    // does not use, change nothing), never a panic.
    let mut noticed = 0;
    for at in [3, 4, 5, 6, 7] {
        let mut bad = buf.clone();
        let mid = bad.len() * at / 10;
        for b in &mut bad[mid..mid + 64] {
            *b ^= 0x5a;
        }
        let corrupt = d.join(format!("corrupt-{at}.mcap"));
        std::fs::write(&corrupt, &bad).unwrap();
        let o = replay(&[corrupt.to_str().unwrap(), "--verify", "balance"]);
        let (out, err) = text(&o);
        assert!(matches!(o.status.code(), Some(0) | Some(2)), "{out}\n{err}");
        assert!(!err.contains("panicked"), "{err}");
        noticed += usize::from(err.contains("ends early") || err.contains("error"));
    }
    assert!(noticed >= 3, "{noticed} of 5 corruptions noticed");
}

#[test]
fn bad_logs_get_clear_errors() {
    let d = dir("bad");
    let not = d.join("not.mcap");
    std::fs::write(&not, "hello").unwrap();
    let o = replay(&[not.to_str().unwrap(), "--verify", "balance"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("not an MCAP file"), "{:?}", text(&o));
    let o = replay(&[d.join("missing.mcap").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("cannot read the log"), "{:?}", text(&o));
    // /state with another type's schema.
    let wrong = d.join("wrong.mcap");
    rewrite(
        real_log(),
        &wrong,
        |c| {
            let mut c = c.clone();
            if c.topic == "/state" {
                let s = c.schema.as_ref().unwrap();
                c.schema = Some(Arc::new(mcap::Schema {
                    id: s.id,
                    name: "capstep.Sensors".into(),
                    encoding: s.encoding.clone(),
                    data: s.data.clone(),
                }));
            }
            c
        },
        &run_meta("default"),
    );
    let o = replay(&[wrong.to_str().unwrap(), "--verify", "balance"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("topic /state has schema \"capstep.Sensors\""),
        "{err}"
    );
    // A held simulator run has no State: nothing to verify the balance layer on.
    let held = d.join("held.mcap");
    let instance = format!("replaytest-held-{}", std::process::id());
    let logger = common::start_logger(&instance, &held, &[]);
    let sim = Proc::start(
        "simulator",
        &[
            "node",
            "simulator",
            "--instance",
            &instance,
            "--hold",
            "--duration",
            "0.5",
        ],
    );
    assert_eq!(sim.finish().0, Some(0));
    logger.signal(nix::sys::signal::Signal::SIGINT);
    let (code, out, _) = logger.finish();
    assert_eq!(code, Some(0));
    assert_eq!(common::counts_line(&out)["cycles"], 51);
    let o = replay(&[held.to_str().unwrap(), "--verify", "balance"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no messages on /state"), "{err}");
}

#[test]
fn a_sigkilled_logger_loses_at_most_the_last_second() {
    let d = dir("kill");
    let log = d.join("killed.mcap");
    let instance = format!("replaytest-kill-{}", std::process::id());
    let logger = common::start_logger(&instance, &log, &[]);
    let sim = Proc::start(
        "simulator",
        &[
            "node",
            "simulator",
            "--instance",
            &instance,
            "--hold",
            "--realtime",
            "--duration",
            "5",
        ],
    );
    sim.expect("simulator ready", true);
    let t = Instant::now();
    std::thread::sleep(Duration::from_millis(2500));
    logger.signal(nix::sys::signal::Signal::SIGKILL);
    let ran = t.elapsed().as_secs_f64();
    let (code, _, _) = logger.finish();
    assert_eq!(code, None, "killed by a signal");
    sim.signal(nix::sys::signal::Signal::SIGINT);
    let _ = sim.finish();
    let o = replay(&[
        log.to_str().unwrap(),
        "--instance",
        &instance,
        "--speed",
        "0",
        "--topics",
        "sensors",
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{err}");
    let t_end: f64 = err
        .split("ends early at t = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no end time in {err}"));
    // Realtime: sim time ≈ wall time since the simulator started; at most
    // one flush period (0.5 s, bound 1 s) plus scheduling is lost.
    assert!(
        t_end > ran - 1.2 && t_end <= ran + 0.1,
        "ends at {t_end} s after {ran} s"
    );
    let n: u64 = out
        .split("replayed ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(
        n as f64 >= (t_end * 100.0).floor(),
        "{n} sensors messages up to {t_end} s"
    );
}

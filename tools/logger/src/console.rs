//! The processes' console output as `foxglove.Log` messages (`/log`), so that
//! a recording holds what `capstep launch` showed.
//!
//! The launcher writes every line it prints for a child (and its own notes)
//! to the logger's stdin as one JSON object per line, [`ConsoleLine`]; the
//! logger (`--console-stdin`) reads them on a thread of their own and records
//! each at the latest sim time it has seen. Lines from `tracing` keep their
//! level (`2026-01-01T00:00:00.000000Z  WARN target: message`); other lines
//! are INFO, and a panic is FATAL.

use std::io::BufRead;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, TrySendError};
use std::sync::Arc;

use foxglove::messages::log::Level;
use foxglove::messages::{Log, Timestamp};
use serde::{Deserialize, Serialize};

/// One line of a process's output, as the launcher forwards it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConsoleLine {
    /// The process's name in the launch file (`launch` for the launcher).
    pub name: String,
    /// The line came from its stderr.
    #[serde(default)]
    pub stderr: bool,
    pub line: String,
}

/// Lines queued between the stdin reader and the logger's loop; more are
/// dropped (and counted) rather than slowing the launcher down.
const QUEUE: usize = 8192;

/// Reads [`ConsoleLine`]s from stdin until EOF. Returns the queue and the
/// count of lines dropped because it was full or malformed.
pub fn read_stdin() -> std::io::Result<(Receiver<ConsoleLine>, Arc<AtomicU64>)> {
    let (tx, rx) = sync_channel(QUEUE);
    let dropped = Arc::new(AtomicU64::new(0));
    let d = dropped.clone();
    std::thread::Builder::new()
        .name("console-in".into())
        .spawn(move || {
            let stdin = std::io::stdin();
            for line in stdin.lock().lines() {
                let Ok(line) = line else { break };
                let msg = serde_json::from_str::<ConsoleLine>(&line).unwrap_or(ConsoleLine {
                    name: "launch".into(),
                    stderr: false,
                    line,
                });
                match tx.try_send(msg) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => {
                        d.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(TrySendError::Disconnected(_)) => break,
                }
            }
        })?;
    Ok((rx, dropped))
}

/// The level and message of a line: a `tracing` line's level, the line
/// without its time stamp and level; otherwise INFO (FATAL for a panic).
pub fn level_of(line: &str) -> (Level, &str) {
    let mut rest = line.trim_start();
    // tracing's default format: an RFC 3339 time stamp, then the level.
    if let Some((first, after)) = rest.split_once(char::is_whitespace) {
        let stamp = first.len() >= 20
            && first.as_bytes()[4] == b'-'
            && first.contains('T')
            && first.ends_with('Z');
        if stamp {
            rest = after.trim_start();
        }
    }
    let levels = [
        ("ERROR", Level::Error),
        ("WARN", Level::Warning),
        ("INFO", Level::Info),
        ("DEBUG", Level::Debug),
        ("TRACE", Level::Debug),
    ];
    for (word, level) in levels {
        if let Some(msg) = rest.strip_prefix(word) {
            if msg.starts_with(char::is_whitespace) {
                return (level, msg.trim_start());
            }
        }
    }
    if line.contains("panicked at") {
        return (Level::Fatal, line);
    }
    (Level::Info, line)
}

/// The `foxglove.Log` of `line` at sim time `stamp`.
pub fn to_log(line: &ConsoleLine, stamp: Timestamp) -> Log {
    let (level, message) = level_of(&line.line);
    Log {
        timestamp: Some(stamp),
        level: level as i32,
        message: message.to_owned(),
        name: line.name.clone(),
        file: if line.stderr { "stderr" } else { "stdout" }.to_owned(),
        line: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_of_tracing_and_other_lines() {
        let (l, m) = level_of("2026-12-18T06:29:00.123456Z  WARN capstep_balance::node: held k=3");
        assert_eq!(l, Level::Warning);
        assert_eq!(m, "capstep_balance::node: held k=3");
        assert_eq!(
            level_of("2026-12-18T06:29:00.1Z ERROR x: y").0,
            Level::Error
        );
        assert_eq!(level_of(" INFO capstep: ready").0, Level::Info);
        assert_eq!(level_of("ready"), (Level::Info, "ready"));
        assert_eq!(level_of("INFORMATION").0, Level::Info);
        assert_eq!(
            level_of("thread 'main' panicked at src/x.rs:1:2").0,
            Level::Fatal
        );
        let c = ConsoleLine {
            name: "motion".into(),
            stderr: true,
            line: "2026-12-18T06:29:00.123456Z DEBUG m: x".into(),
        };
        let log = to_log(&c, Timestamp::new(1, 5));
        assert_eq!(log.level, Level::Debug as i32);
        assert_eq!(log.name, "motion");
        assert_eq!(log.message, "m: x");
        assert_eq!(log.file, "stderr");
        let back: ConsoleLine = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }
}

//! The launcher's console: every child's stdout and stderr line, prefixed
//! with the child's name (`[balance] ...`, colored on a TTY), and the live
//! status line on stderr (an indicatif spinner on a TTY, a plain line every
//! few seconds otherwise), without the two garbling each other.

use std::io::{BufRead, BufReader, IsTerminal, Read, Write};
use std::sync::mpsc::{sync_channel, Receiver, Sender, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// The line a node prints on stdout once its subscriptions and publishers
/// are open (or it logs `<name> ready`, see [`ReadyWatch`]).
pub const READY_TOKEN: &str = "ready";

/// ANSI colors for the prefixes, one per process in start order.
const COLORS: [&str; 6] = ["36", "33", "35", "32", "34", "31"];

/// Shared between the reader threads and the status line.
pub struct Console {
    bar: Option<ProgressBar>,
    color_out: bool,
    color_err: bool,
    /// Last time a plain (non-TTY) status line was printed.
    last_plain: Mutex<Option<Instant>>,
    /// Serialises writes so lines of two children never interleave.
    lock: Mutex<()>,
    /// Every line shown, as JSON for the logger's stdin (`--console-stdin`),
    /// once [`Console::expect_input`] was called; the lines wait in the
    /// queue until the logger's stdin is attached.
    tee: Mutex<Option<SyncSender<String>>>,
    tee_rx: Mutex<Option<Receiver<String>>>,
}

/// Lines the console queues for the logger before it starts or while it is
/// busy; more are dropped (the console itself shows every one).
const TEE_QUEUE: usize = 8192;

/// Interval of the plain status line when stderr is not a TTY.
pub const PLAIN_STATUS_EVERY: Duration = Duration::from_secs(3);

impl Console {
    pub fn new() -> Arc<Self> {
        let tty = std::io::stderr().is_terminal();
        let bar = tty.then(|| {
            let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template("{spinner} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            b.enable_steady_tick(Duration::from_millis(200));
            b
        });
        Arc::new(Self {
            bar,
            color_out: std::io::stdout().is_terminal(),
            color_err: tty,
            last_plain: Mutex::new(None),
            lock: Mutex::new(()),
            tee: Mutex::new(None),
            tee_rx: Mutex::new(None),
        })
    }

    /// From now on, every line shown is also queued for a logger's stdin.
    pub fn expect_input(&self) {
        let (tx, rx) = sync_channel(TEE_QUEUE);
        *self.tee.lock().unwrap_or_else(|e| e.into_inner()) = Some(tx);
        *self.tee_rx.lock().unwrap_or_else(|e| e.into_inner()) = Some(rx);
    }

    /// Writes the queued and all later lines to `input` (the logger's
    /// stdin) on a thread of its own, until it closes.
    pub fn attach_input(&self, mut input: impl Write + Send + 'static) {
        let Some(rx) = self.tee_rx.lock().unwrap_or_else(|e| e.into_inner()).take() else {
            return;
        };
        let _ = std::thread::Builder::new()
            .name("console-tee".into())
            .spawn(move || {
                for line in rx {
                    if writeln!(input, "{line}")
                        .and_then(|()| input.flush())
                        .is_err()
                    {
                        break;
                    }
                }
            });
    }

    fn tee(&self, name: &str, stderr: bool, line: &str) {
        if let Some(tx) = &*self.tee.lock().unwrap_or_else(|e| e.into_inner()) {
            let msg = capstep_logger::console::ConsoleLine {
                name: name.to_owned(),
                stderr,
                line: line.to_owned(),
            };
            if let Ok(j) = serde_json::to_string(&msg) {
                let _ = tx.try_send(j);
            }
        }
    }

    fn prefix(&self, name: &str, index: usize, color: bool) -> String {
        if color {
            format!("\x1b[{}m[{name}]\x1b[0m ", COLORS[index % COLORS.len()])
        } else {
            format!("[{name}] ")
        }
    }

    /// Writes one line of child `name` to the launcher's stdout or stderr.
    pub fn child_line(&self, name: &str, index: usize, to_stderr: bool, line: &str) {
        self.tee(name, to_stderr, line);
        let _g = self.lock.lock().unwrap_or_else(|e| e.into_inner());
        let write = || {
            if to_stderr {
                let p = self.prefix(name, index, self.color_err);
                let _ = writeln!(std::io::stderr().lock(), "{p}{line}");
            } else {
                let p = self.prefix(name, index, self.color_out);
                let _ = writeln!(std::io::stdout().lock(), "{p}{line}");
            }
        };
        match &self.bar {
            Some(b) => b.suspend(write),
            None => write(),
        }
    }

    /// A message of the launcher for the log only (the console's tee), not
    /// printed: what is too long for a person to read while the run goes.
    pub fn record(&self, msg: &str) {
        self.tee("launch", true, msg);
    }

    /// A message of the launcher itself, on stderr.
    pub fn note(&self, msg: &str) {
        self.tee("launch", true, msg);
        let _g = self.lock.lock().unwrap_or_else(|e| e.into_inner());
        let write = || {
            let _ = writeln!(std::io::stderr().lock(), "capstep launch: {msg}");
        };
        match &self.bar {
            Some(b) => b.suspend(write),
            None => write(),
        }
    }

    /// Updates the status line: redrawn in place on a TTY, otherwise printed
    /// at most every [`PLAIN_STATUS_EVERY`].
    pub fn status(&self, msg: String) {
        match &self.bar {
            Some(b) => b.set_message(msg),
            None => {
                let mut last = self.last_plain.lock().unwrap_or_else(|e| e.into_inner());
                if last.is_none_or(|t| t.elapsed() >= PLAIN_STATUS_EVERY) {
                    *last = Some(Instant::now());
                    drop(last);
                    self.note(&msg);
                }
            }
        }
    }

    /// Removes the status line (at the end of the run).
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// How a reader recognises a child's readiness: the line `ready` on its
/// stdout, or a log line (either stream) with the words `<name> ready`
/// (what the nodes log through `tracing` once their ports are open).
pub struct ReadyWatch {
    pub tx: Sender<String>,
    /// `<name> ready`.
    phrase: String,
}

impl ReadyWatch {
    pub fn new(tx: Sender<String>, name: &str) -> Self {
        Self {
            tx,
            phrase: format!("{name} ready"),
        }
    }

    /// Whether `line` (of stdout when `stdout`) announces readiness.
    pub fn matches(&self, line: &str, stdout: bool) -> bool {
        if stdout && line.trim() == READY_TOKEN {
            return true;
        }
        let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
        line.match_indices(&self.phrase).any(|(i, _)| {
            !word(line[..i].chars().next_back())
                && !word(line[i + self.phrase.len()..].chars().next())
        })
    }
}

/// Forwards every line of `stream` (a child's stdout or stderr) to the
/// console until EOF, reporting the child's name on `ready` when a line
/// announces its readiness (see [`ReadyWatch`]).
pub fn spawn_reader(
    console: Arc<Console>,
    name: String,
    index: usize,
    to_stderr: bool,
    stream: impl Read + Send + 'static,
    ready: Option<ReadyWatch>,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name(format!("out-{name}"))
        .spawn(move || {
            let mut r = BufReader::new(stream);
            let mut buf = Vec::new();
            loop {
                buf.clear();
                match r.read_until(b'\n', &mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(_) => {
                        let line = String::from_utf8_lossy(&buf);
                        let line = line.trim_end_matches(['\n', '\r']);
                        if let Some(w) = &ready {
                            if w.matches(line, !to_stderr) {
                                let _ = w.tx.send(name.clone());
                            }
                        }
                        console.child_line(&name, index, to_stderr, line);
                    }
                }
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readiness_is_the_ready_line_or_the_named_log_phrase() {
        let (tx, _rx) = std::sync::mpsc::channel();
        let w = ReadyWatch::new(tx, "motion");
        assert!(w.matches("ready", true));
        assert!(w.matches("  ready  ", true));
        assert!(
            !w.matches("ready", false),
            "the bare token counts on stdout only"
        );
        let log = "\x1b[32m INFO\x1b[0m capstep_motion::node: motion ready instance=x";
        assert!(w.matches(log, false));
        assert!(w.matches("motion ready", true));
        assert!(!w.matches("motion readying", false));
        assert!(!w.matches("locomotion ready", false));
        assert!(!w.matches("estimator ready", false));
        assert!(!w.matches("not ready yet", true));
    }
}

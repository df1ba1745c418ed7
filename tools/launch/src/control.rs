//! The launcher's control socket: `capstep swap` and `capstep status` talk
//! to a running launcher over a Unix socket, one JSON request line and one
//! JSON reply line per connection. The socket of instance I is
//! `$TMPDIR/capstep-I.launcher.sock`; a launcher killed by SIGKILL leaves the
//! file, which the next launcher of I finds dead (nobody accepts) and
//! replaces.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Longest a request may wait for the launcher's answer (a swap with its
/// longest timeout fits).
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(300);

/// What a client asks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cmd", rename_all = "kebab-case")]
pub enum Request {
    /// Every process with its PID, state, uptime, restarts, last cycle seen.
    Status,
    /// Replace the running `process` (only `motion` can be swapped).
    Swap {
        process: String,
        /// The new process's program and arguments; `None`: the same as the
        /// running one's; only a program: that program with the same
        /// arguments.
        #[serde(default)]
        argv: Option<Vec<String>>,
        /// Motion parameters as JSON for the new process (default: the
        /// launch file's).
        #[serde(default)]
        params_json: Option<String>,
        /// Longest time for the new process to take over, s.
        timeout_s: f64,
    },
}

/// A request from a connection, and where its answer goes.
pub struct Incoming {
    pub request: Request,
    pub reply: Sender<serde_json::Value>,
}

/// The socket path of `instance`.
pub fn socket_path(instance: &str) -> PathBuf {
    std::env::temp_dir().join(format!("capstep-{instance}.launcher.sock"))
}

/// The listening socket and its accept thread.
pub struct Server {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    pub requests: Receiver<Incoming>,
}

impl Server {
    /// Binds the socket of `instance`, replacing a dead one's file.
    pub fn start(instance: &str) -> Result<Self, String> {
        let path = socket_path(instance);
        if path.exists() {
            if UnixStream::connect(&path).is_ok() {
                return Err(format!(
                    "{}: another launcher of instance '{instance}' answers there",
                    path.display()
                ));
            }
            let _ = std::fs::remove_file(&path);
        }
        let listener = UnixListener::bind(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let (tx, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = stop.clone();
        let thread = std::thread::Builder::new()
            .name("launch-control".into())
            .spawn(move || accept_loop(listener, tx, stop2))
            .map_err(|e| e.to_string())?;
        Ok(Self {
            path,
            stop,
            thread: Some(thread),
            requests: rx,
        })
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wakes the accept.
        let _ = UnixStream::connect(&self.path);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

fn accept_loop(listener: UnixListener, tx: Sender<Incoming>, stop: Arc<AtomicBool>) {
    for conn in listener.incoming() {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        let Ok(conn) = conn else { continue };
        let tx = tx.clone();
        // One thread per connection: a slow swap does not hold a status.
        let _ = std::thread::Builder::new()
            .name("launch-client".into())
            .spawn(move || serve(conn, tx));
    }
}

fn serve(conn: UnixStream, tx: Sender<Incoming>) {
    let _ = conn.set_read_timeout(Some(Duration::from_secs(5)));
    let mut line = String::new();
    let Ok(mut w) = conn.try_clone() else { return };
    let answer = match BufReader::new(conn).read_line(&mut line) {
        Err(e) => error(&format!("read the request: {e}")),
        Ok(_) => match serde_json::from_str::<Request>(&line) {
            Err(e) => error(&format!("bad request: {e}")),
            Ok(request) => {
                let (rtx, rrx) = mpsc::channel();
                if tx
                    .send(Incoming {
                        request,
                        reply: rtx,
                    })
                    .is_err()
                {
                    error("the launcher is stopping")
                } else {
                    rrx.recv_timeout(REPLY_TIMEOUT)
                        .unwrap_or_else(|_| error("the launcher did not answer"))
                }
            }
        },
    };
    let _ = writeln!(w, "{answer}");
}

/// `{"ok": false, "error": why}`.
pub fn error(why: &str) -> serde_json::Value {
    serde_json::json!({"ok": false, "error": why})
}

/// Sends `request` to the launcher of `instance` and returns its answer.
pub fn ask(instance: &str, request: &Request) -> Result<serde_json::Value, String> {
    let path = socket_path(instance);
    let conn = UnixStream::connect(&path).map_err(|e| {
        format!(
            "no launcher of instance '{instance}' is running ({}: {e})",
            path.display()
        )
    })?;
    let _ = conn.set_read_timeout(Some(REPLY_TIMEOUT + Duration::from_secs(5)));
    let mut w = conn.try_clone().map_err(|e| e.to_string())?;
    let text = serde_json::to_string(request).map_err(|e| e.to_string())?;
    writeln!(w, "{text}").map_err(|e| format!("send the request: {e}"))?;
    let mut line = String::new();
    BufReader::new(conn)
        .read_line(&mut line)
        .map_err(|e| format!("read the answer: {e}"))?;
    serde_json::from_str(&line).map_err(|e| format!("bad answer {line:?}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_is_answered_and_a_dead_socket_is_replaced() {
        let inst = format!("ctl-test-{}", std::process::id());
        let server = Server::start(&inst).unwrap();
        // A second launcher of the instance is refused.
        let refused = Server::start(&inst).err().unwrap_or_default();
        assert!(refused.contains("another launcher"), "{refused}");
        let t = std::thread::spawn({
            let inst = inst.clone();
            move || ask(&inst, &Request::Status)
        });
        let got = server
            .requests
            .recv_timeout(Duration::from_secs(5))
            .unwrap();
        assert_eq!(got.request, Request::Status);
        got.reply
            .send(serde_json::json!({"ok": true, "n": 3}))
            .unwrap();
        assert_eq!(t.join().unwrap().unwrap()["n"], 3);
        drop(server);
        assert!(!socket_path(&inst).exists());
        assert!(ask(&inst, &Request::Status)
            .unwrap_err()
            .contains("no launcher"));
        // A file left by a killed launcher: nobody accepts, it is replaced.
        let stale = UnixListener::bind(socket_path(&inst)).unwrap();
        drop(stale);
        assert!(socket_path(&inst).exists());
        let again = Server::start(&inst).unwrap();
        drop(again);
    }

    #[test]
    fn requests_round_trip_as_json() {
        let r: Request = serde_json::from_str(
            r#"{"cmd":"swap","process":"motion","argv":["/x/capstep"],"timeout_s":5}"#,
        )
        .unwrap();
        assert_eq!(
            r,
            Request::Swap {
                process: "motion".into(),
                argv: Some(vec!["/x/capstep".into()]),
                params_json: None,
                timeout_s: 5.0
            }
        );
        assert!(serde_json::from_str::<Request>(r#"{"cmd":"nope"}"#).is_err());
    }
}

//! Process supervision: spawn each child in its own process group with its
//! output piped through the console, watch for exits, and stop everything
//! with SIGTERM, a grace period, then SIGKILL of the whole group.

use std::io::IsTerminal;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nix::sys::signal::{killpg, Signal};
use nix::unistd::Pid;

use super::output::{spawn_reader, Console, ReadyWatch};
use super::plan::Planned;
use super::report::ProcessExit;

/// How long children get between SIGTERM and SIGKILL.
pub const STOP_GRACE: Duration = Duration::from_secs(3);

/// One running child.
pub struct Running {
    pub name: String,
    pub child: Child,
    /// Set once the child has exited (by itself or stopped by us).
    pub exit: Option<ExitStatus>,
    /// True when the launcher asked it to stop.
    pub stopped: bool,
    /// When it was started.
    pub started: Instant,
    /// Set once it is no longer its slot's current process: "swapped out",
    /// "died: …; restarted", "swap failed", "exited".
    pub retired: Option<String>,
    readers: Vec<JoinHandle<()>>,
}

impl Running {
    /// The process id, which is also its process group id.
    pub fn pid(&self) -> Pid {
        Pid::from_raw(self.child.id() as i32)
    }

    /// Checks for an exit without blocking; returns true if it has exited.
    pub fn poll(&mut self) -> bool {
        if self.exit.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.exit = Some(s);
            }
        }
        self.exit.is_some()
    }

    /// Still its slot's process and not seen to exit.
    pub fn is_live(&self) -> bool {
        self.retired.is_none() && self.exit.is_none()
    }

    /// Its exit for the report.
    pub fn record(&self) -> ProcessExit {
        let mut e = ProcessExit::new(&self.name, self.child.id(), self.exit, self.stopped);
        e.retired = self.retired.clone();
        e
    }
}

/// `exit status 3` or `killed by signal 9 (SIGKILL)`.
pub fn describe_exit(s: &ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(sig)) => match Signal::try_from(sig) {
            Ok(n) => format!("killed by signal {sig} ({n})"),
            Err(_) => format!("killed by signal {sig}"),
        },
        (None, None) => "unknown exit".to_owned(),
    }
}

/// Spawns `p` as the leader of a new process group, stdin closed, stdout and
/// stderr forwarded through `console`, with its real-time settings applied
/// (a refusal is a note on the console). `index` picks its color; with
/// `ready` its stdout is watched for [`super::output::READY_TOKEN`]. Used for the first
/// start, restarts and swaps alike.
pub fn spawn(
    p: &Planned,
    index: usize,
    console: &Arc<Console>,
    ready: Option<Sender<String>>,
) -> std::io::Result<Running> {
    let mut cmd = Command::new(&p.program);
    if !std::io::stderr().is_terminal() {
        // Children's logs end up in a file or pipe: no color codes (the
        // launch file's `env` may still set NO_COLOR otherwise).
        cmd.env("NO_COLOR", "1");
    }
    cmd.args(&p.args)
        .envs(&p.env)
        .stdin(if p.console_input {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    // Should the launcher itself die (SIGKILL), each child gets SIGTERM
    // rather than running on as an orphan.
    let launcher = nix::unistd::getpid();
    // SAFETY: between fork and exec the closure makes only async-signal-safe
    // system calls (prctl(2), getppid(2)) and allocates nothing.
    unsafe {
        cmd.pre_exec(move || {
            let gone = || std::io::Error::from_raw_os_error(nix::errno::Errno::ESRCH as i32);
            nix::sys::prctl::set_pdeathsig(Signal::SIGTERM).map_err(|_| gone())?;
            // The launcher died before prctl took effect: do not start.
            if nix::unistd::getppid() != launcher {
                return Err(gone());
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn()?;
    if let Some(input) = child.stdin.take() {
        console.attach_input(input);
    }
    for w in super::rt::apply(&p.rt, child.id()) {
        console.note(&format!("{}: {w}", p.name));
    }
    let mut readers = Vec::new();
    let watch = |tx: &Sender<String>| ReadyWatch::new(tx.clone(), &p.name);
    if let Some(out) = child.stdout.take() {
        let w = ready.as_ref().map(watch);
        readers.push(spawn_reader(
            console.clone(),
            p.name.clone(),
            index,
            false,
            out,
            w,
        )?);
    }
    if let Some(err) = child.stderr.take() {
        let w = ready.as_ref().map(watch);
        readers.push(spawn_reader(
            console.clone(),
            p.name.clone(),
            index,
            true,
            err,
            w,
        )?);
    }
    Ok(Running {
        name: p.name.clone(),
        child,
        exit: None,
        stopped: false,
        started: Instant::now(),
        retired: None,
        readers,
    })
}

/// Stops every child still running: SIGTERM to each process group, up to
/// `grace` for them to exit, then SIGKILL to the groups of the stragglers.
/// Also signals the groups of children that already exited, so no
/// grandchild survives. Waits for the output readers to drain.
pub fn stop_all(children: &mut [Running], grace: Duration, console: &Console) {
    for c in children.iter_mut() {
        if !c.poll() {
            c.stopped = true;
            let _ = killpg(c.pid(), Signal::SIGTERM);
        }
    }
    let deadline = Instant::now() + grace;
    while Instant::now() < deadline && children.iter_mut().any(|c| !c.poll()) {
        std::thread::sleep(Duration::from_millis(10));
    }
    for c in children.iter_mut() {
        if !c.poll() {
            console.note(&format!(
                "{} did not stop within {:.1} s of SIGTERM: sending SIGKILL",
                c.name,
                grace.as_secs_f64()
            ));
        }
        // The group may hold grandchildren even when the leader is gone.
        let _ = killpg(c.pid(), Signal::SIGKILL);
        if c.exit.is_none() {
            if let Ok(s) = c.child.wait() {
                c.exit = Some(s);
            }
        }
    }
    for c in children.iter_mut() {
        for r in c.readers.drain(..) {
            let _ = r.join();
        }
    }
}

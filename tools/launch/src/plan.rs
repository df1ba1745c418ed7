//! From a checked launch file and the command-line overrides to the exact
//! command line of every process. Every program is resolved (the file
//! exists and is executable, or is found on `PATH`) before anything starts.
//!
//! # The node convention
//! A process without `program` runs `capstep node <name>` (this very
//! executable) with `--instance I` and those of the standard flags its
//! command line has (see `node_flags`): `--control-hz C --physics-hz P
//! --lockstep|--realtime`, `--params-json '<json>'` when its table has
//! `params`, `--balance-params-json` (motion), and for the simulator
//! `--scenario`, `--duration` and `--report`. A process with its own
//! `program` gets only its `program` and `args`. Every process, either kind,
//! sees the same values in its environment: `CAPSTEP_INSTANCE`,
//! `CAPSTEP_CONTROL_HZ`, `CAPSTEP_PHYSICS_HZ`, `CAPSTEP_MODE` and, with
//! params, `CAPSTEP_PARAMS_JSON`. Then `args` and `env` of the table follow.
//!
//! Readiness: a process with `wait_ready` (default: true for capstep nodes,
//! false for custom programs) must print the line `ready` on stdout once its
//! bus ports are open; the simulator starts only when all have.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

use capstep_interfaces::config::ConfigError;

use super::config::{LaunchConfig, Mode, ProcessSpec};
use super::node_flags::{flags_of, Flag, LOGGER};

/// Name of the process that owns the clock and ends the run.
pub const SIMULATOR: &str = "simulator";

/// Values of this run after command-line overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    pub instance: String,
    pub control_hz: f64,
    pub physics_hz: f64,
    pub mode: Mode,
    pub scenario: Option<PathBuf>,
    pub duration: Option<f64>,
    /// Where the simulator writes its report.
    pub sim_report: PathBuf,
    /// MCAP log of the run; without one (and without `foxglove`) the logger
    /// is not started.
    pub log: Option<PathBuf>,
    /// Address of the live view (`capstep launch --foxglove`), served by the logger.
    pub foxglove: Option<String>,
    /// The `capstep node` subcommands of this executable; a process without
    /// `program` must name one. Empty: not checked.
    pub nodes: Vec<String>,
    /// Lockstep: where the processes may run.
    pub pin: Pin,
}

/// Where a lockstep run's processes may run. Realtime applies the launch
/// file's real-time keys as they are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pin {
    /// Any CPU (`--no-pin`, a launch file without `cpus`, or every CPU leased).
    Off,
    /// The launch file's `cpus` as they are (`--pin`).
    LaunchFile,
    /// The launch file's `cpus` with the chain's CPU `home` swapped for the
    /// leased `cpu` (the default, `lease`).
    Leased { home: usize, cpu: usize },
}

/// One process, ready to spawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    pub name: String,
    pub program: PathBuf,
    pub args: Vec<OsString>,
    pub env: BTreeMap<String, String>,
    /// True for `capstep node <name>` processes.
    pub is_node: bool,
    /// Wait for its `ready` line before starting the simulator.
    pub wait_ready: bool,
    /// Real-time scheduling, applied by the launcher after the spawn.
    pub rt: super::rt::RtSpec,
    /// Its stdin gets the console's lines (the logger, `--console-stdin`).
    pub console_input: bool,
    /// Motion: keep a hot standby of it (`standby = true`).
    pub standby: bool,
}

impl Planned {
    /// The command line as one string, for messages.
    pub fn display(&self) -> String {
        let mut s = self.program.display().to_string();
        for a in &self.args {
            s.push(' ');
            s.push_str(&a.to_string_lossy());
        }
        s
    }

    /// The command line for the console: every JSON object argument (the
    /// parameters, a takeover state) shortened to its number of keys. The
    /// whole line goes to the log ([`Planned::display`]).
    pub fn summary(&self) -> String {
        let mut s = self.program.display().to_string();
        for a in &self.args {
            let a = a.to_string_lossy();
            s.push(' ');
            let object = a.starts_with('{').then(|| {
                serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&a).ok()
            });
            match object.flatten() {
                Some(m) => {
                    let keys = if m.len() == 1 { "key" } else { "keys" };
                    s.push_str(&format!("{{{} {keys}}}", m.len()));
                }
                _ => s.push_str(&a),
            }
        }
        s
    }
}

/// Builds every enabled process's command line. `exe` is this executable.
/// The simulator, when present, is placed last: it is started after the
/// others (see `run.rs`).
pub fn plan(
    cfg: &LaunchConfig,
    run: &RunSettings,
    exe: &Path,
) -> Result<Vec<Planned>, ConfigError> {
    let mut out = Vec::new();
    for p in cfg.enabled() {
        if p.name == LOGGER && run.log.is_none() && run.foxglove.is_none() {
            continue;
        }
        out.push(plan_one(cfg, run, exe, p)?);
    }
    out.sort_by_key(|p| p.name == SIMULATOR);
    Ok(out)
}

fn plan_one(
    cfg: &LaunchConfig,
    run: &RunSettings,
    exe: &Path,
    p: &ProcessSpec,
) -> Result<Planned, ConfigError> {
    let mode = match run.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let mut env = BTreeMap::new();
    env.insert("CAPSTEP_INSTANCE".to_owned(), run.instance.clone());
    env.insert("CAPSTEP_CONTROL_HZ".to_owned(), run.control_hz.to_string());
    env.insert("CAPSTEP_PHYSICS_HZ".to_owned(), run.physics_hz.to_string());
    env.insert("CAPSTEP_MODE".to_owned(), mode.to_owned());
    let params = p.params.as_ref().map(|j| j.to_string());
    if let Some(j) = &params {
        env.insert("CAPSTEP_PARAMS_JSON".to_owned(), j.clone());
    }
    // Real-time keys serve deadlines: a lockstep run has none, and SCHED_FIFO
    // processes stepping as fast as they can would starve their CPU. Pinned,
    // lockstep keeps the affinity: the chain's hand-offs stay on one CPU
    // instead of waking another (`lease`).
    let lockstep_cpus = |cpus: &Option<Vec<usize>>| super::rt::RtSpec {
        cpus: cpus.clone(),
        ..Default::default()
    };
    let rt = match (run.mode, run.pin) {
        (Mode::Realtime, _) => p.rt.clone(),
        (Mode::Lockstep, Pin::Off) => super::rt::RtSpec::default(),
        (Mode::Lockstep, Pin::LaunchFile) => lockstep_cpus(&p.rt.cpus),
        (Mode::Lockstep, Pin::Leased { home, cpu }) => lockstep_cpus(
            &p.rt
                .cpus
                .as_ref()
                .map(|c| super::lease::remap(c, home, cpu)),
        ),
    };
    env.extend(rt.env());
    env.extend(p.env.iter().map(|(k, v)| (k.clone(), v.clone())));

    if p.program.is_none() && !run.nodes.is_empty() && !run.nodes.contains(&p.name) {
        return Err(ConfigError {
            file: cfg.file.clone(),
            line: p.line,
            key: p.name.clone(),
            message: format!(
                "[process.{}]: this capstep has no `node {}` (nodes: {}); set `program` or `enabled = false`",
                p.name,
                p.name,
                run.nodes.join(", ")
            ),
        });
    }
    let mut console_input = false;
    let (program, mut args, is_node) = match &p.program {
        None => (
            exe.to_owned(),
            vec!["node".into(), p.name.clone().into()],
            true,
        ),
        Some(prog) => {
            let resolved =
                resolve_program(&prog.value[0], &cfg.dir).ok_or_else(|| ConfigError {
                    file: cfg.file.clone(),
                    line: prog.line,
                    key: "program".into(),
                    message: format!(
                    "[process.{}]: program '{}' not found (not an executable file, nor on PATH)",
                    p.name, prog.value[0]
                ),
                })?;
            let args = prog.value[1..].iter().map(OsString::from).collect();
            (resolved, args, false)
        }
    };
    if is_node {
        // A flag and its value, or (value `None`) a switch.
        let mut push = |a: &str, v: Option<String>| {
            args.push(a.into());
            args.extend(v.map(OsString::from));
        };
        push("--instance", Some(run.instance.clone()));
        for f in flags_of(&p.name) {
            match f {
                Flag::ControlHz => push("--control-hz", Some(run.control_hz.to_string())),
                Flag::PhysicsHz => push("--physics-hz", Some(run.physics_hz.to_string())),
                Flag::Mode => push(run.mode.flag(), None),
                Flag::ParamsJson => {
                    if let Some(j) = &params {
                        push("--params-json", Some(j.clone()));
                    }
                }
                Flag::BalanceParamsJson => {
                    let balance = cfg.processes.iter().find(|q| q.name == "balance");
                    if let Some(j) = balance.and_then(|b| b.params.as_ref()) {
                        push("--balance-params-json", Some(j.to_string()));
                    }
                }
                Flag::Log => {
                    if let Some(l) = &run.log {
                        push("--log", Some(l.display().to_string()));
                    }
                    if let Some(a) = &run.foxglove {
                        push("--foxglove", Some(a.clone()));
                    }
                    push("--console-stdin", None);
                    console_input = true;
                    push("--launch-file", Some(cfg.file.clone()));
                    if let Some(s) = &run.scenario {
                        push("--scenario", Some(s.display().to_string()));
                    }
                    // The layers' params, as they ran (the logger's own
                    // come with --params-json).
                    for q in cfg.enabled() {
                        if let Some(j) = q
                            .params
                            .as_ref()
                            .filter(|_| capstep_logger::meta::LAYERS.contains(&q.name.as_str()))
                        {
                            push("--params", Some(format!("{}={j}", q.name)));
                        }
                    }
                }
                Flag::Run => {
                    if let Some(s) = &run.scenario {
                        push("--scenario", Some(s.display().to_string()));
                    }
                    if let Some(d) = run.duration {
                        push("--duration", Some(d.to_string()));
                    }
                    push("--report", Some(run.sim_report.display().to_string()));
                }
            }
        }
    }
    args.extend(p.args.iter().map(OsString::from));
    Ok(Planned {
        name: p.name.clone(),
        program,
        args,
        env,
        is_node,
        wait_ready: p.name != SIMULATOR && p.wait_ready.unwrap_or(is_node),
        rt,
        console_input,
        standby: p.standby && is_node,
    })
}

/// A program named with a `/` is a path (relative to `dir`, the launch
/// file's directory); a bare name is looked up on `PATH`. Returns the
/// executable's path when it exists and is executable.
pub fn resolve_program(name: &str, dir: &Path) -> Option<PathBuf> {
    if name.contains('/') {
        let p = dir.join(name);
        return is_executable(&p).then_some(p);
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

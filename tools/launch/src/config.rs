//! `launch.toml`: global settings and one `[process.<name>]` table per
//! process. Every check names file, line and key ([`ConfigError`]); nothing
//! is started when any check fails.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use capstep_interfaces::config::ConfigError;

use super::params::validate_params;
use capstep_interfaces::config::{describe, At, Table, TomlDoc};

/// How the simulator paces cycles (see DESIGN.md, "One cycle").
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Step only when `JointTargets[k]` has arrived: deterministic.
    Lockstep,
    /// Pace to the wall clock; late targets are missed deadlines.
    Realtime,
}

impl Mode {
    /// The node flag for this mode.
    pub fn flag(self) -> &'static str {
        match self {
            Mode::Lockstep => "--lockstep",
            Mode::Realtime => "--realtime",
        }
    }
}

/// What to do when a process exits. Parsed and stored; acting on it is a
/// later issue (the launcher currently treats any early exit as a failure).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    Never,
    OnFailure,
    Always,
}

/// One `[process.<name>]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSpec {
    /// The table's name, e.g. `balance`; prefixes the process's output.
    pub name: String,
    /// Line of the `[process.<name>]` header.
    pub line: usize,
    /// Executable and leading arguments; `None` means this executable with
    /// `node <name>` (a capstep node, which also gets the standard flags).
    pub program: Option<At<Vec<String>>>,
    /// Extra arguments, appended last.
    pub args: Vec<String>,
    /// Extra environment variables.
    pub env: BTreeMap<String, String>,
    pub enabled: bool,
    /// Whether the launcher waits for this process to print `ready` before
    /// starting the simulator; `None`: yes for capstep nodes, no for
    /// custom programs.
    pub wait_ready: Option<bool>,
    pub restart: Restart,
    pub max_restarts: u64,
    /// Only restarts in the last this many seconds count against
    /// `max_restarts` (0: the whole run).
    pub restart_window_s: f64,
    /// Delay before a restart, ms.
    pub backoff_ms: u64,
    /// Motion only: keep a hot standby that publishes in its place the
    /// cycle it dies (see `standby.rs`).
    pub standby: bool,
    /// The layer's parameters, validated, as JSON; `None` when the table has
    /// no `params`.
    pub params: Option<serde_json::Value>,
    /// Optional real-time scheduling: keys `priority`, `cpus`, `mlock`.
    pub rt: super::rt::RtSpec,
}

/// A parsed, checked launch file.
#[derive(Debug, Clone, PartialEq)]
pub struct LaunchConfig {
    /// The file as named to the user (`<embedded>/launch.toml` for the
    /// built-in one).
    pub file: String,
    /// Directory that relative paths in the file are resolved against.
    pub dir: PathBuf,
    /// Control rate, Hz: one cycle of every layer per control period.
    pub control_hz: f64,
    /// Physics rate, Hz; a whole multiple of `control_hz`.
    pub physics_hz: f64,
    pub mode: Mode,
    /// Bus prefix of this run: services are `capstep/<instance>/<topic>`.
    pub instance: Option<String>,
    /// MCAP log path (used by the logger, a later issue).
    pub log: Option<PathBuf>,
    /// Default run duration, s.
    pub duration: Option<f64>,
    /// Default scenario, resolved against `dir`; checked to exist.
    pub scenario: Option<PathBuf>,
    /// Watchdog: a layer that owes its output this many control periods
    /// is stalled (0: no watchdog). See `watchdog.rs`.
    pub watchdog_cycles: u64,
    /// Processes in file order.
    pub processes: Vec<ProcessSpec>,
}

/// Default `watchdog_cycles`: 2 periods (10 ms at 200 Hz), so that a stall
/// is declared within 3 cycles of its start.
pub const DEFAULT_WATCHDOG_CYCLES: u64 = 2;

/// Default control rate, Hz (the paper's robots run their gait at 100 Hz).
pub const DEFAULT_CONTROL_HZ: f64 = 100.0;
/// Default physics rate, Hz.
pub const DEFAULT_PHYSICS_HZ: f64 = 1000.0;

/// A name usable in a bus service name and a prefix: `[A-Za-z0-9_-]+`.
pub fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 64
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl LaunchConfig {
    /// Parses and checks `text`, read from `file` (as named to the user),
    /// with relative paths resolved against `dir`.
    pub fn parse(file: &str, dir: &Path, text: &str) -> Result<Self, ConfigError> {
        let doc = TomlDoc::parse(file, text)?;
        let mut root = doc.root();
        let control = root.positive_f64("control_hz")?;
        let physics = root.positive_f64("physics_hz")?;
        let control_hz = control.as_ref().map_or(DEFAULT_CONTROL_HZ, |a| a.value);
        let physics_hz = physics.as_ref().map_or(DEFAULT_PHYSICS_HZ, |a| a.value);
        check_rates(
            &doc,
            control_hz,
            physics_hz,
            physics.as_ref().or(control.as_ref()),
        )?;
        let mode = match root.str("mode")? {
            None => Mode::Lockstep,
            Some(At {
                value: "lockstep", ..
            }) => Mode::Lockstep,
            Some(At {
                value: "realtime", ..
            }) => Mode::Realtime,
            Some(At { value, line }) => {
                return Err(err(
                    &doc,
                    line,
                    "mode",
                    format!("expected \"lockstep\" or \"realtime\", found \"{value}\""),
                ))
            }
        };
        let instance = match root.str("instance")? {
            Some(At { value, line }) if !valid_name(value) => {
                return Err(err(
                    &doc,
                    line,
                    "instance",
                    format!("\"{value}\" is not a valid instance name (1-64 of A-Z a-z 0-9 _ -)"),
                ))
            }
            other => other.map(|a| a.value.to_owned()),
        };
        let log = match root.str("log")? {
            Some(At { value, line }) => {
                let p = dir.join(value);
                if let Some(bad) = missing_parent(&p) {
                    return Err(err(
                        &doc,
                        line,
                        "log",
                        format!("no such directory: {} (for {})", bad.display(), p.display()),
                    ));
                }
                Some(p)
            }
            None => None,
        };
        let duration = root.positive_f64("duration")?.map(|a| a.value);
        let watchdog_cycles = match root.u64("watchdog_cycles")? {
            Some(At { value, line }) if value > 1000 => {
                return Err(err(
                    &doc,
                    line,
                    "watchdog_cycles",
                    format!("expected 0 (off) to 1000 control periods, found {value}"),
                ))
            }
            other => other.map_or(DEFAULT_WATCHDOG_CYCLES, |a| a.value),
        };
        let scenario = match root.str("scenario")? {
            Some(At { value, line }) => {
                let p = dir.join(value);
                if !p.is_file() {
                    return Err(err(
                        &doc,
                        line,
                        "scenario",
                        format!("no such file: {}", p.display()),
                    ));
                }
                // Checked now, so that a bad scenario starts nothing; the
                // error names the scenario's own file, line and key.
                capstep_interfaces::scenario::Scenario::load(&p)?;
                Some(p)
            }
            None => None,
        };
        let mut processes = Vec::new();
        if let Some(mut table) = root.table("process")? {
            for e in table.entries() {
                if !valid_name(e.key) {
                    return Err(doc.error(
                        &e.key_span,
                        e.key,
                        "process names are 1-64 of A-Z a-z 0-9 _ -",
                    ));
                }
                let mut t = table.entry_table(&e)?;
                processes.push(process(&doc, e.key, &mut t)?);
                t.finish()?;
            }
            table.finish()?;
        }
        root.finish()?;
        Ok(Self {
            file: file.to_owned(),
            dir: dir.to_owned(),
            control_hz,
            physics_hz,
            mode,
            instance,
            log,
            duration,
            scenario,
            watchdog_cycles,
            processes,
        })
    }

    /// The enabled processes, in file order.
    pub fn enabled(&self) -> impl Iterator<Item = &ProcessSpec> {
        self.processes.iter().filter(|p| p.enabled)
    }
}

/// The parent directory of a file to be written, when it does not exist.
pub fn missing_parent(file: &Path) -> Option<PathBuf> {
    let parent = file.parent().filter(|p| !p.as_os_str().is_empty())?;
    (!parent.is_dir()).then(|| parent.to_owned())
}

fn err(doc: &TomlDoc<'_>, line: usize, key: &str, message: String) -> ConfigError {
    ConfigError {
        file: doc.file().to_owned(),
        line,
        key: key.to_owned(),
        message,
    }
}

/// The simulator takes `physics_hz / control_hz` physics steps per control
/// cycle, so the ratio must be a whole number ≥ 1.
fn check_rates(
    doc: &TomlDoc<'_>,
    control_hz: f64,
    physics_hz: f64,
    at: Option<&At<f64>>,
) -> Result<(), ConfigError> {
    let ratio = physics_hz / control_hz;
    if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) {
        let line = at.map_or(0, |a| a.line);
        return Err(err(
            doc,
            line,
            "physics_hz",
            format!(
            "physics_hz ({physics_hz} Hz) must be a whole multiple of control_hz ({control_hz} Hz)"
        ),
        ));
    }
    Ok(())
}

fn process(
    doc: &TomlDoc<'_>,
    name: &str,
    t: &mut Table<'_, '_>,
) -> Result<ProcessSpec, ConfigError> {
    let line = t.line();
    let program = t.str_list("program")?;
    if let Some(At { value, line }) = &program {
        if value.first().is_none_or(|p| p.is_empty()) {
            return Err(err(
                doc,
                *line,
                "program",
                "expected a non-empty program name".into(),
            ));
        }
    }
    let args = t.str_list("args")?.map(|a| a.value).unwrap_or_default();
    let mut env = BTreeMap::new();
    if let Some(mut et) = t.table("env")? {
        for e in et.entries() {
            match e.value.get_ref() {
                toml::de::DeValue::String(s) => {
                    env.insert(e.key.to_owned(), s.to_string());
                }
                other => {
                    return Err(doc.error(
                        &e.key_span,
                        e.key,
                        format!("expected a string, found {}", describe(other)),
                    ))
                }
            }
        }
        et.finish()?;
    }
    let enabled = t.bool("enabled")?.is_none_or(|a| a.value);
    let wait_ready = t.bool("wait_ready")?.map(|a| a.value);
    let restart = match t.str("restart")? {
        None => Restart::Never,
        Some(At { value: "never", .. }) => Restart::Never,
        Some(At {
            value: "on-failure",
            ..
        }) => Restart::OnFailure,
        Some(At {
            value: "always", ..
        }) => Restart::Always,
        Some(At { value, line }) => {
            return Err(err(
                doc,
                line,
                "restart",
                format!("expected \"never\", \"on-failure\" or \"always\", found \"{value}\""),
            ))
        }
    };
    let max_restarts = t.u64("max_restarts")?.map_or(0, |a| a.value);
    let restart_window_s = t
        .non_negative_f64("restart_window_s")?
        .map_or(0.0, |a| a.value);
    let backoff_ms = t.u64("backoff_ms")?.map_or(0, |a| a.value);
    let standby = match t.bool("standby")? {
        Some(At { value: true, line }) if name != "motion" || program.is_some() => {
            return Err(err(
                doc,
                line,
                "standby",
                format!(
                    "[process.{name}]: only the motion layer (capstep's own node) has a standby"
                ),
            ))
        }
        Some(At { value: true, line }) if restart == Restart::Never => {
            return Err(err(
                doc,
                line,
                "standby",
                "a standby takes over as a restart: set restart = \"on-failure\" or \"always\""
                    .into(),
            ))
        }
        b => b.is_some_and(|a| a.value),
    };
    let params = match t.raw("params") {
        Some((v, span)) => Some(validate_params(doc, name, v, &span)?),
        None => None,
    };
    let rt = rt_spec(doc, t)?;
    Ok(ProcessSpec {
        name: name.to_owned(),
        line,
        program,
        args,
        env,
        enabled,
        wait_ready,
        restart,
        max_restarts,
        restart_window_s,
        backoff_ms,
        standby,
        params,
        rt,
    })
}

/// `priority = 1..=99` (SCHED_FIFO), `cpus = [0, 1]` (affinity), `mlock = true`.
fn rt_spec(doc: &TomlDoc<'_>, t: &mut Table<'_, '_>) -> Result<super::rt::RtSpec, ConfigError> {
    use super::rt::MAX_PRIORITY;
    let priority = match t.u64("priority")? {
        None => None,
        Some(At { value, line }) if !(1..=MAX_PRIORITY).contains(&value) => {
            return Err(err(
                doc,
                line,
                "priority",
                format!("expected a SCHED_FIFO priority 1..={MAX_PRIORITY}, found {value}"),
            ))
        }
        Some(At { value, .. }) => u8::try_from(value).ok(),
    };
    let cpus = match t.raw("cpus") {
        None => None,
        Some((v, span)) => {
            let list = match v.get_ref() {
                toml::de::DeValue::Array(items) if !items.is_empty() => items
                    .iter()
                    .map(|i| match i.get_ref() {
                        toml::de::DeValue::Integer(n) => {
                            usize::from_str_radix(&n.as_str().replace('_', ""), n.radix()).ok()
                        }
                        _ => None,
                    })
                    .collect::<Option<Vec<usize>>>(),
                _ => None,
            };
            Some(list.ok_or_else(|| {
                doc.error(
                    &span,
                    "cpus",
                    format!(
                        "expected a non-empty array of CPU indices >= 0, found {}",
                        describe(v.get_ref())
                    ),
                )
            })?)
        }
    };
    let mlock = t.bool("mlock")?.is_some_and(|a| a.value);
    Ok(super::rt::RtSpec {
        priority,
        cpus,
        mlock,
    })
}

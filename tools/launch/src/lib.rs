//! `capstep launch`: reads a launch file, starts the process set, shows a
//! live status line, stops everything cleanly and reports the outcome.
//!
//! Start order: every process except the simulator first, in file order;
//! each with `wait_ready` (default for `capstep node`s) must print the line
//! `ready` on stdout once its bus ports are open (within
//! [`READY_TIMEOUT`]); then the simulator, which owns the clock, so cycle 0
//! is published to subscribers that exist. The run ends when the simulator exits (at `duration`); a set
//! without a simulator ends when all processes have exited, or after
//! `duration` wall seconds.

mod args;
mod child;
mod cleanup;
pub mod cmd;
mod config;
pub mod control;
pub mod control_client;
mod faults;
pub mod lease;
mod monitor;
mod node_flags;
mod output;
mod params;
mod plan;
mod report;
mod restart;
mod robot;
pub mod rt;
mod run;
mod standby;
mod status_line;
mod supervisor;
mod swap;
mod watchdog;

#[cfg(test)]
mod config_tests;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use capstep_interfaces::config::ConfigError;

pub use args::LaunchArgs;
pub use config::LaunchConfig;

/// The launch file built into the binary, used when no file is named and
/// there is no `launch.toml` in the current directory.
pub const EMBEDDED_LAUNCH: &str = include_str!("../../../launch.toml");
/// The directory the embedded launch file's relative paths refer to: the
/// repository the binary was built from.
pub const EMBEDDED_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
/// The subcommands of `capstep node`: the processes the launcher can spawn
/// from its own executable (the binary's test checks that they match).
pub const NODES: [&str; 5] = ["estimator", "balance", "motion", "simulator", "logger"];
/// How the embedded file is named in messages.
pub const EMBEDDED_NAME: &str = "<embedded>/launch.toml";

/// A bad flag value: exit 2, nothing started.
fn bad_flag(flag: &str, message: String) -> anyhow::Error {
    anyhow::anyhow!("--{flag}: {message}")
}

/// Reads the launch file named, or `./launch.toml`, or the embedded one.
pub fn load(file: Option<&Path>) -> Result<LaunchConfig, ConfigError> {
    let read = |p: &Path| {
        capstep_interfaces::config::read_file(p, "the launch file").map(|(_, text)| text)
    };
    let dir_of = |p: &Path| {
        p.parent()
            .filter(|d| !d.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    };
    match file {
        Some(p) => LaunchConfig::parse(&p.display().to_string(), &dir_of(p), &read(p)?),
        None if Path::new("launch.toml").is_file() => {
            let p = Path::new("launch.toml");
            LaunchConfig::parse("launch.toml", Path::new("."), &read(p)?)
        }
        None => {
            let dir = std::fs::canonicalize(EMBEDDED_DIR).unwrap_or_else(|_| EMBEDDED_DIR.into());
            LaunchConfig::parse(EMBEDDED_NAME, &dir, EMBEDDED_LAUNCH)
        }
    }
}

/// Reads a launch file for the logger's metadata ([`capstep_logger::meta`]):
/// its text, and each process's `params` as JSON. `EMBEDDED_NAME` is the
/// built-in file.
pub fn launch_file_for_log(p: &Path) -> anyhow::Result<capstep_logger::meta::LaunchFile> {
    use anyhow::Context;
    let name = p.display().to_string();
    let (text, cfg) = if name == EMBEDDED_NAME {
        let cfg = LaunchConfig::parse(EMBEDDED_NAME, Path::new(EMBEDDED_DIR), EMBEDDED_LAUNCH)?;
        (EMBEDDED_LAUNCH.to_owned(), cfg)
    } else {
        let text = std::fs::read_to_string(p)
            .with_context(|| format!("--launch-file: cannot read {name}"))?;
        (text, load(Some(p))?)
    };
    let params = cfg
        .processes
        .iter()
        .filter_map(|q| Some((q.name.clone(), q.params.as_ref()?.to_string())))
        .collect();
    Ok(capstep_logger::meta::LaunchFile { name, text, params })
}

/// Runs an already loaded (and possibly adjusted) launch configuration, as
/// `capstep launch` does after reading the file (used by `capstep bench`).
pub fn run_config(cfg: LaunchConfig, args: LaunchArgs) -> anyhow::Result<ExitCode> {
    run::run(cfg, args)
}

/// Runs `capstep launch`.
pub fn main(args: LaunchArgs) -> anyhow::Result<ExitCode> {
    let mut cfg = load(args.launch_file.as_deref())?;
    if let Some(urdf) = &args.robot {
        let p = robot::retarget(&mut cfg, urdf, args.robot_config.as_deref())?;
        eprintln!(
            "capstep launch: robot {} ({:.2} kg, CoM {:.3} m): C {:.4}, the launch file's keys scaled",
            p.name, p.mass, p.com_height, p.c
        );
    } else if args.robot_config.is_some() {
        return Err(bad_flag("robot-config", "needs --robot URDF".into()));
    }
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(bad_flag(
                "duration",
                format!("expected a finite number > 0, found {d}"),
            ));
        }
    }
    if let Some(s) = &args.scenario {
        if !s.is_file() {
            return Err(bad_flag(
                "scenario",
                format!("no such file: {}", s.display()),
            ));
        }
        // A bad scenario starts nothing: file:line:key of the scenario.
        capstep_interfaces::scenario::Scenario::load(s)?;
    }
    if let Some(bad) = args.log.as_deref().and_then(config::missing_parent) {
        return Err(bad_flag(
            "log",
            format!("no such directory: {}", bad.display()),
        ));
    }
    if let Some(a) = &args.foxglove {
        capstep_logger::live::parse_addr(a).map_err(|e| bad_flag("foxglove", e))?;
    }
    if let Some(i) = &args.instance {
        if !config::valid_name(i) {
            return Err(bad_flag(
                "instance",
                format!("\"{i}\" is not a valid instance name (1-64 of A-Z a-z 0-9 _ -)"),
            ));
        }
    }
    // With no arguments at all: the paper's experiment, logged and plotted.
    let bare = args.launch_file.is_none()
        && args.scenario.is_none()
        && args.duration.is_none()
        && !args.lockstep
        && !args.realtime
        && args.log.is_none()
        && args.report.is_none()
        && args.instance.is_none();
    let mut args = args;
    if bare && cfg.log.is_none() {
        args.log = Some(default_log_path(&cfg)?);
    }
    let log = args.log.clone().or_else(|| cfg.log.clone());
    let code = run::run(cfg, args)?;
    if let Some(log) = log.filter(|l| bare && l.is_file()) {
        let png = log.with_extension("png");
        let plotted = capstep_replay::read::Log::read(&log)
            .and_then(|l| capstep_replay::plot::plot(&l, &png, (1400, 900)));
        match plotted {
            Ok(_) => eprintln!(
                "capstep launch: plot (paper Fig. 5) written to {}",
                png.display()
            ),
            Err(e) => eprintln!("capstep launch: no plot: {e:#}"),
        }
    }
    Ok(code)
}

/// `runs/<scenario>-<unix time>.mcap` in the current directory.
fn default_log_path(cfg: &LaunchConfig) -> anyhow::Result<PathBuf> {
    let stem = cfg
        .scenario
        .as_ref()
        .and_then(|s| s.file_stem())
        .map_or_else(|| "run".to_owned(), |s| s.to_string_lossy().into_owned());
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    std::fs::create_dir_all("runs").map_err(|e| anyhow::anyhow!("runs/: {e}"))?;
    Ok(PathBuf::from(format!("runs/{stem}-{secs}.mcap")))
}

#[cfg(test)]
mod log_meta_tests {
    use super::launch_file_for_log;
    use capstep_logger::meta::{RunFacts, DEFAULT, LAUNCH, PARAMS, RUN};

    #[test]
    fn launch_file_gives_each_layers_params() {
        let dir = std::env::temp_dir().join(format!("capstep-meta-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("launch.toml");
        std::fs::write(
            &file,
            "control_hz = 100.0\nphysics_hz = 1000.0\n[process.simulator]\n\
             [process.balance]\n[process.balance.params]\nC = 4.5\n\
             [process.estimator]\n[process.estimator.params]\nvelocity_window = 7\n",
        )
        .unwrap();
        let mut f = RunFacts::default();
        f.load_files(Some(&file), None, launch_file_for_log)
            .unwrap();
        let b: serde_json::Value = serde_json::from_str(&f.params["balance"]).unwrap();
        assert_eq!(b["C"], 4.5);
        let e: serde_json::Value = serde_json::from_str(&f.params["estimator"]).unwrap();
        assert_eq!(e["velocity_window"], 7);
        let recs = f.records();
        let params = recs.iter().find(|m| m.name == PARAMS).unwrap();
        assert_eq!(params.metadata["motion"], DEFAULT);
        let run = recs.iter().find(|m| m.name == RUN).unwrap();
        assert_eq!(run.metadata["version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(
            run.metadata["git_commit"].len(),
            40,
            "{:?}",
            run.metadata["git_commit"]
        );
        let launch = recs.iter().find(|m| m.name == LAUNCH).unwrap();
        assert!(launch.metadata["text"].contains("C = 4.5"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

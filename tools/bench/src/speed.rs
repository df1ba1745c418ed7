//! `capstep bench --speed`: lockstep sim speed of the full pipeline with
//! logging, and without, against the bare simulator stepping the same robot
//! (same physics parameters and rates) with no controller (`--hold`); and
//! what the logged run cost: log bytes per sim second, the logger's CPU per
//! cycle, dropped messages.

use std::collections::BTreeMap;
use std::process::{Command, ExitCode, Stdio};
use std::time::Duration;

use capstep_interfaces::exit;
use serde::Serialize;

use super::procstat::Sampler;
use super::{launch_args, load_average, prepared, BenchArgs};
use capstep_launch::{self as launch, LaunchConfig};

/// One lockstep run as the simulator reported it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SpeedRun {
    /// Sim seconds per wall second.
    pub sim_speed: f64,
    /// Wall time of the simulator's loop, s.
    pub wall_s: f64,
    pub cycles: u64,
    /// Of that, the time spent in the simulation step (physics and sensor
    /// readout), s; 0 from a report without it.
    pub step_s: f64,
}

impl SpeedRun {
    /// The fraction of the loop's wall time spent stepping the simulation.
    pub fn step_share(&self) -> f64 {
        ratio(self.step_s, self.wall_s)
    }

    /// Simulation step time per control cycle, ms.
    pub fn step_ms_per_cycle(&self) -> f64 {
        ratio(self.step_s * 1e3, self.cycles as f64)
    }

    /// From a simulator or launch report (`sim_speed`, `wall_time`, `cycles`).
    pub fn from_report(j: &serde_json::Value) -> anyhow::Result<Self> {
        let f = |k: &str| {
            j.get(k)
                .and_then(serde_json::Value::as_f64)
                .ok_or_else(|| anyhow::anyhow!("the report has no `{k}`"))
        };
        Ok(Self {
            sim_speed: f("sim_speed")?,
            wall_s: f("wall_time")?,
            cycles: j
                .get("cycles")
                .and_then(serde_json::Value::as_u64)
                .unwrap_or(0),
            step_s: j
                .get("step_time")
                .and_then(serde_json::Value::as_f64)
                .unwrap_or(0.0),
        })
    }
}

/// The result of `capstep bench --speed` (`--json`).
#[derive(Debug, Clone, Serialize)]
pub struct SpeedResult {
    pub rate_hz: f64,
    pub physics_hz: f64,
    pub duration_s: f64,
    /// estimator, balance, motion, logger and simulator in lockstep (the
    /// run of median speed).
    pub pipeline: SpeedRun,
    /// Whether the pipeline run was logged (the launch file has a logger).
    pub logged: bool,
    /// The same pipeline without the logger (the run of median speed).
    pub unlogged: SpeedRun,
    /// unlogged.sim_speed / bare.sim_speed.
    pub ratio_unlogged: f64,
    /// pipeline.sim_speed / unlogged.sim_speed: what logging costs (target ≥ 0.95).
    pub logged_vs_unlogged: f64,
    /// Sim speed of every unlogged run, in order.
    pub unlogged_all: Vec<f64>,
    /// The logged runs' MCAP files, bytes per sim second (each run).
    pub log_bytes_per_sim_s: Vec<f64>,
    /// The logger's CPU time per cycle in the logged runs, µs (each run).
    pub logger_cpu_us_per_cycle: Vec<f64>,
    /// Messages the logger lost (all logged runs).
    pub log_dropped: u64,
    /// The simulator alone, joints held (`capstep node simulator --hold`).
    pub bare: SpeedRun,
    /// pipeline.sim_speed / bare.sim_speed of the median runs (target ≥ 0.9).
    pub ratio: f64,
    /// pipeline.step_share() / bare.step_share(): the pipeline's speed with
    /// the physics' own cost left out (a walking robot's step costs more
    /// than a held one's), so what the handshake and the logger cost.
    pub step_share_ratio: f64,
    /// Sim speed of every pipeline run, in order.
    pub pipeline_all: Vec<f64>,
    /// Sim speed of every bare run, in order.
    pub bare_all: Vec<f64>,
    /// CPU use per process during the last pipeline run, % of one core.
    pub cpu: BTreeMap<String, f64>,
    pub load_average: Option<f64>,
    /// `--pin`: the launch file's `cpus` applied in lockstep.
    pub pinned: bool,
    /// Where the runs' processes ran: "leased" (the default), "launch file"
    /// (`--pin`) or "any CPU" (`--no-pin`).
    pub placement: &'static str,
}

fn read_json(path: &std::path::Path) -> anyhow::Result<serde_json::Value> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("no report {}: {e}", path.display()))?;
    let _ = std::fs::remove_file(path);
    Ok(serde_json::from_str(&text)?)
}

/// One run of the bare held simulator.
fn bare_run(
    cfg: &LaunchConfig,
    duration: f64,
    instance: &str,
    i: usize,
    args: &BenchArgs,
) -> anyhow::Result<SpeedRun> {
    let report = std::env::temp_dir().join(format!("capstep-{instance}-bare-{i}.json"));
    let sim = cfg.processes.iter().find(|p| p.name == "simulator");
    let sim_params = sim.and_then(|p| p.params.as_ref()).map(|j| j.to_string());
    let mut bare = Command::new(std::env::current_exe()?);
    bare.args(["node", "simulator", "--hold", "--lockstep", "--instance"])
        .arg(format!("{instance}-bare-{i}"))
        .arg("--control-hz")
        .arg(cfg.control_hz.to_string())
        .arg("--physics-hz")
        .arg(cfg.physics_hz.to_string())
        .arg("--duration")
        .arg(duration.to_string())
        .arg("--report")
        .arg(&report)
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    if let Some(j) = &sim_params {
        bare.arg("--params-json").arg(j);
    }
    // No real-time keys: the pipeline runs lockstep, where the launcher does
    // not apply them either (a fair comparison); the affinity the pipeline's
    // simulator gets: the launch file's (--pin), or a leased CPU.
    let sim_cpus = sim.and_then(|p| p.rt.cpus.clone());
    let home = sim_cpus.as_ref().and_then(|c| c.first().copied());
    let lease = home
        .filter(|_| !args.pin && !args.no_pin)
        .and_then(|h| launch::lease::take(h, &launch::lease::allowed_cpus()));
    let cpus = match (&lease, home) {
        (Some(l), Some(h)) => sim_cpus.map(|c| launch::lease::remap(&c, h, l.cpu)),
        _ if args.pin => sim_cpus,
        _ => None,
    };
    let mut child = bare.spawn()?;
    if let Some(cpus) = cpus {
        let spec = launch::rt::RtSpec {
            cpus: Some(cpus),
            ..Default::default()
        };
        for w in launch::rt::apply(&spec, child.id()) {
            eprintln!("capstep bench: the bare simulator: {w}");
        }
    }
    let status = child.wait()?;
    if !status.success() {
        anyhow::bail!("the bare simulator failed ({status})");
    }
    SpeedRun::from_report(&read_json(&report)?)
}

/// A completed pipeline run.
struct PipelineRun {
    speed: SpeedRun,
    /// CPU use per process, % of one core.
    cpu: BTreeMap<String, f64>,
    fell: bool,
    /// The log's size, bytes, and the messages it lost (logged runs).
    log: Option<(u64, u64)>,
}

/// One run of the pipeline in lockstep, logged or not; `Err` when it did
/// not complete (then the launcher's exit code).
fn pipeline_run(
    cfg: &LaunchConfig,
    duration: f64,
    instance: &str,
    i: usize,
    logged: bool,
    args: &BenchArgs,
) -> anyhow::Result<Result<PipelineRun, ExitCode>> {
    let tmp = std::env::temp_dir();
    let tag = if logged { "speed" } else { "speed-nolog" };
    let report = tmp.join(format!("capstep-{instance}-{tag}-{i}.json"));
    let log = tmp.join(format!("capstep-{instance}-{tag}-{i}.mcap"));
    let mut largs = launch_args(
        &format!("{instance}-{tag}-{i}"),
        duration,
        report.clone(),
        false,
    );
    // Without a log file (and no live view) the launcher starts no logger.
    largs.log = logged.then(|| log.clone());
    (largs.pin, largs.no_pin) = (args.pin, args.no_pin);
    let sampler = Sampler::start(Duration::from_millis(200));
    let code = super::quiet(|| launch::run_config(cfg.clone(), largs));
    let (cpu, _) = super::procstat::split(sampler.finish());
    let code = code?;
    let size = std::fs::metadata(&log).map(|m| m.len()).ok();
    let _ = std::fs::remove_file(&log);
    let j = read_json(&report)?;
    if j.get("outcome").and_then(|o| o.as_str()) != Some("completed") {
        return Ok(Err(code));
    }
    let fell = j.get("fell").and_then(|f| f.as_bool()).unwrap_or(false);
    let dropped = j["log"]["dropped"].as_u64().unwrap_or(0);
    Ok(Ok(PipelineRun {
        speed: SpeedRun::from_report(&j)?,
        cpu,
        fell,
        log: size.filter(|_| logged).map(|s| (s, dropped)),
    }))
}

/// The run of median sim speed.
fn median(mut runs: Vec<SpeedRun>) -> SpeedRun {
    runs.sort_by(|a, b| a.sim_speed.total_cmp(&b.sim_speed));
    runs[runs.len() / 2].clone()
}

pub fn run(
    args: &BenchArgs,
    rate: Option<f64>,
    duration: f64,
    instance: &str,
) -> anyhow::Result<ExitCode> {
    let cfg = prepared(args, rate)?;
    let (control_hz, physics_hz) = (cfg.control_hz, cfg.physics_hz);
    let load = load_average();
    let logged = cfg.enabled().any(|p| p.name == "logger");
    let repeat = args.repeat.max(1);
    // Alternate bare, logged and unlogged runs: the machine's load drifts.
    let (mut bares, mut pipes, mut unlogged, mut cpu, mut fell) =
        (Vec::new(), Vec::new(), Vec::new(), BTreeMap::new(), false);
    let (mut bytes, mut logger_cpu, mut dropped) = (Vec::new(), Vec::new(), 0);
    for i in 0..repeat {
        eprintln!(
            "capstep bench: {}/{repeat}: bare simulator ({duration} s, held)...",
            i + 1
        );
        bares.push(bare_run(&cfg, duration, instance, i, args)?);
        for log in [true, false].into_iter().filter(|l| logged || !l) {
            eprintln!(
                "capstep bench: {}/{repeat}: pipeline, lockstep, {} ({duration} s)...",
                i + 1,
                if log { "logged" } else { "not logged" }
            );
            let run = match pipeline_run(&cfg, duration, instance, i, log, args)? {
                Ok(run) => run,
                Err(code) => {
                    eprintln!("capstep bench: the pipeline run did not complete");
                    return Ok(code);
                }
            };
            fell |= run.fell;
            if let Some((size, d)) = run.log {
                bytes.push(size as f64 / duration);
                dropped += d;
                if let Some(pct) = run.cpu.get("logger") {
                    let cycles = run.speed.cycles.max(1) as f64;
                    logger_cpu.push(pct / 100.0 * run.speed.wall_s / cycles * 1e6);
                }
            }
            if log || !logged {
                cpu = run.cpu;
                pipes.push(run.speed);
            } else {
                unlogged.push(run.speed);
            }
        }
    }
    let pipeline_all: Vec<f64> = pipes.iter().map(|r| r.sim_speed).collect();
    let bare_all: Vec<f64> = bares.iter().map(|r| r.sim_speed).collect();
    let unlogged_all: Vec<f64> = unlogged.iter().map(|r| r.sim_speed).collect();
    let (pipeline, bare) = (median(pipes), median(bares));
    let unlogged = if unlogged.is_empty() {
        pipeline.clone()
    } else {
        median(unlogged)
    };
    let result = SpeedResult {
        rate_hz: control_hz,
        physics_hz,
        duration_s: duration,
        ratio: ratio(pipeline.sim_speed, bare.sim_speed),
        step_share_ratio: ratio(pipeline.step_share(), bare.step_share()),
        ratio_unlogged: ratio(unlogged.sim_speed, bare.sim_speed),
        logged_vs_unlogged: ratio(pipeline.sim_speed, unlogged.sim_speed),
        pipeline,
        logged,
        unlogged,
        unlogged_all,
        log_bytes_per_sim_s: bytes,
        logger_cpu_us_per_cycle: logger_cpu,
        log_dropped: dropped,
        bare,
        pipeline_all,
        bare_all,
        cpu,
        load_average: load,
        pinned: args.pin,
        placement: match (args.pin, args.no_pin) {
            (true, _) => "launch file",
            (_, true) => "any CPU",
            _ => "leased",
        },
    };
    if args.json {
        super::print_stdout(&serde_json::to_string_pretty(&result)?);
    } else {
        super::print_stdout(&format!(
            "lockstep{}, control {} Hz, physics {} Hz, {} sim s, median of {repeat}\n\
             pipeline{}: {:.2} sim s per wall s ({:.2} s wall)\n\
             bare simulator (held): {:.2} sim s per wall s ({:.2} s wall)\n\
             ratio: {:.3} (target >= 0.9)\n\
             in the simulation step: pipeline {:.1} % of its wall time ({:.3} ms per cycle, walking), bare {:.1} % ({:.3} ms, held); ratio {:.3}\n\
             without the logger: {:.2} sim s per wall s, ratio {:.3}; logged / unlogged {:.3} (target >= 0.95)\n\
             log: {} bytes per sim s, logger CPU {} µs per cycle, {} dropped\n\
             pipeline CPU (% of one core, last run): {}",
            match result.placement {
                "launch file" => " (--pin: the launch file's cpus)",
                "any CPU" => " (--no-pin: any CPU)",
                _ => " (each run's chain on a leased CPU)",
            },
            result.rate_hz,
            result.physics_hz,
            result.duration_s,
            if logged {
                " with logging"
            } else {
                " (no logger)"
            },
            result.pipeline.sim_speed,
            result.pipeline.wall_s,
            result.bare.sim_speed,
            result.bare.wall_s,
            result.ratio,
            100.0 * result.pipeline.step_share(),
            result.pipeline.step_ms_per_cycle(),
            100.0 * result.bare.step_share(),
            result.bare.step_ms_per_cycle(),
            result.step_share_ratio,
            result.unlogged.sim_speed,
            result.ratio_unlogged,
            result.logged_vs_unlogged,
            list(&result.log_bytes_per_sim_s, 0),
            list(&result.logger_cpu_us_per_cycle, 1),
            result.log_dropped,
            result
                .cpu
                .iter()
                .map(|(n, p)| format!("{n} {p:.1} %"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(ExitCode::from(if fell { exit::FAILED } else { exit::OK }))
}

/// Numbers with `decimals`, comma-separated; "-" for none.
fn list(v: &[f64], decimals: usize) -> String {
    if v.is_empty() {
        return "-".into();
    }
    let s: Vec<String> = v.iter().map(|x| format!("{x:.decimals$}")).collect();
    s.join(", ")
}

/// `pipeline / bare`, 0 when the bare speed is not positive.
pub fn ratio(pipeline: f64, bare: f64) -> f64 {
    if bare > 0.0 {
        pipeline / bare
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_from_a_report_and_ratio() {
        let j = serde_json::json!({"sim_speed": 4.0, "wall_time": 5.0, "cycles": 2000,
                                   "step_time": 4.0});
        let r = SpeedRun::from_report(&j).unwrap();
        assert_eq!(
            r,
            SpeedRun {
                sim_speed: 4.0,
                wall_s: 5.0,
                cycles: 2000,
                step_s: 4.0,
            }
        );
        assert_eq!(r.step_share(), 0.8);
        assert_eq!(r.step_ms_per_cycle(), 2.0);
        let old = serde_json::json!({"sim_speed": 4.0, "wall_time": 5.0});
        assert_eq!(SpeedRun::from_report(&old).unwrap().step_s, 0.0);
        assert!(SpeedRun::from_report(&serde_json::json!({"wall_time": 1.0})).is_err());
        assert_eq!(ratio(4.0, 5.0), 0.8);
        assert_eq!(ratio(4.0, 0.0), 0.0);
    }
}

//! `capstep bench` (realtime): loop latency, missed deadlines and CPU use of
//! the process pipeline paced to the wall clock.

use std::collections::BTreeMap;
use std::process::ExitCode;
use std::time::Duration;

use capstep_interfaces::exit;
use serde::Serialize;

use super::procstat::Sampler;
use super::{launch_args, load_average, prepared, BenchArgs};
use capstep_launch as launch;

/// How often the CPU sampler reads `/proc`.
const SAMPLE_EVERY: Duration = Duration::from_millis(200);

/// Sensors → JointTargets latency, µs (the simulator's `latency_us`).
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct Latency {
    pub p50: Option<f64>,
    pub p99: Option<f64>,
    pub p999: Option<f64>,
    pub max: Option<f64>,
    #[serde(default)]
    pub samples: usize,
}

/// The result of one realtime bench run (`--json`).
#[derive(Debug, Clone, Serialize)]
pub struct RealtimeResult {
    pub rate_hz: f64,
    pub physics_hz: f64,
    pub duration_s: f64,
    pub latency_us: Latency,
    pub missed_deadlines: u64,
    pub cycles: u64,
    /// CPU use per process over the run, % of one core (`launcher` is this
    /// process, which also samples).
    pub cpu: BTreeMap<String, f64>,
    /// Scheduling policy of every process as observed during the run.
    pub sched: BTreeMap<String, String>,
    pub fell: bool,
    /// Real-time settings per process, as asked in the launch file (or by
    /// `--fifo`); empty when none.
    pub rt: BTreeMap<String, String>,
    /// 1-minute load average before the run (the machine is shared).
    pub load_average: Option<f64>,
}

/// Reads the fields the bench reports from a launch report.
pub fn from_report(
    report: &serde_json::Value,
) -> anyhow::Result<(Latency, u64, u64, bool, String)> {
    let latency: Latency = serde_json::from_value(
        report
            .get("latency_us")
            .cloned()
            .ok_or_else(|| anyhow::anyhow!("the run report has no latency_us"))?,
    )?;
    let u = |k: &str| report.get(k).and_then(serde_json::Value::as_u64);
    let outcome = report
        .get("outcome")
        .and_then(|o| o.as_str())
        .unwrap_or("")
        .to_owned();
    Ok((
        latency,
        u("missed_deadlines").unwrap_or(0),
        u("cycles").unwrap_or(0),
        report
            .get("fell")
            .and_then(serde_json::Value::as_bool)
            .unwrap_or(false),
        outcome,
    ))
}

pub fn run(args: &BenchArgs, rate: f64, duration: f64, instance: &str) -> anyhow::Result<ExitCode> {
    let cfg = prepared(args, Some(rate))?;
    let rt: BTreeMap<String, String> = cfg
        .enabled()
        // No log: the logger is not started.
        .filter(|p| !p.rt.is_empty() && p.name != "logger")
        .map(|p| (p.name.clone(), p.rt.describe()))
        .collect();
    let physics_hz = cfg.physics_hz;
    let report_path = std::env::temp_dir().join(format!("capstep-{instance}-bench.json"));
    let _ = std::fs::remove_file(&report_path);
    let load = load_average();
    let sampler = Sampler::start(SAMPLE_EVERY);
    let code = super::quiet(|| {
        launch::run_config(
            cfg,
            launch_args(instance, duration, report_path.clone(), true),
        )
    });
    let (cpu, sched) = super::procstat::split(sampler.finish());
    let code = code?;
    let text = std::fs::read_to_string(&report_path)
        .map_err(|e| anyhow::anyhow!("no run report {}: {e}", report_path.display()))?;
    let _ = std::fs::remove_file(&report_path);
    let report: serde_json::Value = serde_json::from_str(&text)?;
    let (latency_us, missed, cycles, fell, outcome) = from_report(&report)?;
    if outcome != "completed" {
        eprintln!("capstep bench: the run did not complete ({outcome})");
        return Ok(code);
    }
    let result = RealtimeResult {
        rate_hz: rate,
        physics_hz,
        duration_s: duration,
        latency_us,
        missed_deadlines: missed,
        cycles,
        cpu,
        sched,
        fell,
        rt,
        load_average: load,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else {
        print_table(&result);
    }
    Ok(ExitCode::from(if fell { exit::FAILED } else { exit::OK }))
}

fn us(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), |x| format!("{x:.1}"))
}

fn print_table(r: &RealtimeResult) {
    println!(
        "realtime, control {} Hz, physics {} Hz, {} s, {} cycles{}",
        r.rate_hz,
        r.physics_hz,
        r.duration_s,
        r.cycles,
        if r.fell { ", FELL" } else { "" }
    );
    let l = &r.latency_us;
    println!(
        "latency sensors -> joint targets (us): p50 {}  p99 {}  p99.9 {}  max {}  ({} samples)",
        us(l.p50),
        us(l.p99),
        us(l.p999),
        us(l.max),
        l.samples
    );
    println!("missed deadlines: {}", r.missed_deadlines);
    let cpu: Vec<String> = r.cpu.iter().map(|(n, p)| format!("{n} {p:.1} %")).collect();
    println!("CPU (% of one core): {}", cpu.join(", "));
    for (n, s) in &r.rt {
        println!(
            "real-time {n}: asked {s}, observed {}",
            r.sched.get(n).map_or("-", String::as_str)
        );
    }
    if let Some(l) = r.load_average {
        println!("load average before the run: {l:.2}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_from_a_launch_report() {
        let j = serde_json::json!({
            "outcome": "completed", "fell": false, "cycles": 2000, "missed_deadlines": 3,
            "latency_us": {"samples": 1997, "p50": 40.5, "p99": 90.0, "p999": 150.0, "max": 400.0}
        });
        let (l, missed, cycles, fell, outcome) = from_report(&j).unwrap();
        assert_eq!(
            (l.p50, l.p99, l.p999, l.max, l.samples),
            (Some(40.5), Some(90.0), Some(150.0), Some(400.0), 1997)
        );
        assert_eq!(
            (missed, cycles, fell, outcome.as_str()),
            (3, 2000, false, "completed")
        );
        assert!(from_report(&serde_json::json!({"outcome": "failed"})).is_err());
    }
}

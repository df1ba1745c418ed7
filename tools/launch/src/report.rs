//! The launcher's run report (`--report FILE.json`): the simulator's report
//! fields passed through, plus each process's exit. A serde struct of its
//! own so later issues can add fields (steps, velocity tracking, recovered
//! pushes) without touching the launcher's logic.

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::ExitStatus;

use serde::{Deserialize, Serialize};

use super::config::Mode;
use super::restart::RestartRecord;
use super::swap::SwapRecord;

/// What the simulator reports at the end of its run (`--report`): the fields
/// the launcher acts on are typed; every other field (latency_us, wall time,
/// sim speed, ...) is kept in `extra` and written through unchanged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReport {
    /// True when the robot fell.
    pub fell: bool,
    /// Sim time of the fall, s; `None` when it did not fall.
    #[serde(default)]
    pub fall_time: Option<f64>,
    /// Sim time reached, s.
    pub sim_time: f64,
    /// Control cycles completed.
    pub cycles: u64,
    /// Cycles whose joint targets missed the deadline (realtime mode).
    #[serde(default)]
    pub missed_deadlines: u64,
    /// The pushes applied, as the simulator reports them.
    #[serde(default)]
    pub pushes: serde_json::Value,
    /// Any other field of the simulator's report.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl SimReport {
    /// Reads the simulator's report file.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// How one process ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProcessExit {
    pub name: String,
    pub pid: u32,
    /// Exit code, when it exited normally.
    pub code: Option<i32>,
    /// Signal number, when a signal ended it.
    pub signal: Option<i32>,
    /// True when the launcher stopped it (SIGTERM, then SIGKILL).
    pub stopped_by_launcher: bool,
    /// Why it stopped being its slot's process before the end: "swapped
    /// out", "died: …; restarted", "swap failed", "exited".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retired: Option<String>,
}

impl ProcessExit {
    pub fn new(name: &str, pid: u32, exit: Option<ExitStatus>, stopped: bool) -> Self {
        Self {
            name: name.to_owned(),
            pid,
            code: exit.and_then(|s| s.code()),
            signal: exit.and_then(|s| s.signal()),
            stopped_by_launcher: stopped,
            retired: None,
        }
    }
}

/// The settings the launcher ran with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaunchInfo {
    /// The launch file used (`<embedded>/launch.toml` for the built-in one).
    pub file: String,
    pub instance: String,
    pub mode: Mode,
    pub control_hz: f64,
    pub physics_hz: f64,
}

/// The report of `capstep launch`: the simulator's report at the top level,
/// plus `outcome`, `launch` and `processes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaunchReport {
    /// How the run ended: "completed", "interrupted", or "failed: <why>".
    pub outcome: String,
    pub launch: LaunchInfo,
    /// The simulator's report, flattened into this one (absent when the set
    /// had no simulator or it wrote none).
    #[serde(flatten)]
    pub sim: Option<SimReport>,
    pub processes: Vec<ProcessExit>,
    /// The MCAP log of the run, when one was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<LogInfo>,
    /// Hot-swaps that completed.
    #[serde(default)]
    pub swaps: u64,
    /// Every swap attempted, failed ones included.
    #[serde(default)]
    pub swap_log: Vec<SwapRecord>,
    /// Every restart of a process that died: `{process, at, cause, ...}`.
    #[serde(default)]
    pub restarts: Vec<RestartRecord>,
    /// The scenario's `[[process_fault]]`s as applied.
    #[serde(default)]
    pub process_faults: Vec<super::faults::FaultRecord>,
}

/// What the logger recorded, read back from the log's `capstep.counts`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogInfo {
    pub path: String,
    /// Cycles logged (k = 0 ..= last).
    pub cycles: u64,
    /// Messages of every topic.
    pub messages: u64,
    /// Cycles missing from some topic's sequence.
    pub dropped: u64,
}

impl LogInfo {
    /// Reads the counts the logger wrote when it finalized `path`.
    pub fn read(path: &Path) -> Result<Self, String> {
        let log = capstep_replay::read::Log::read(path).map_err(|e| format!("{e:#}"))?;
        let count = |key: &str| -> Result<u64, String> {
            log.meta(capstep_logger::writer::COUNTS, key)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| format!("{}: no `{key}` in its counts record", path.display()))
        };
        Ok(Self {
            path: path.display().to_string(),
            cycles: count("cycles")?,
            messages: count("messages")?,
            dropped: count("dropped")?,
        })
    }
}

impl LaunchReport {
    pub fn new(launch: LaunchInfo) -> Self {
        Self {
            outcome: String::new(),
            launch,
            sim: None,
            processes: Vec::new(),
            log: None,
            swaps: 0,
            swap_log: Vec::new(),
            restarts: Vec::new(),
            process_faults: Vec::new(),
        }
    }

    /// Writes the report as pretty JSON.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        std::fs::write(path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_fields_pass_through_and_extras_survive() {
        let sim: SimReport = serde_json::from_str(
            r#"{"fell":true,"fall_time":2.5,"sim_time":2.5,"cycles":250,"missed_deadlines":3,
                "latency_us":{"p50":12.0},"pushes":[{"at":1.0,"impulse":[1,0,0]}],"seed":7,
                "mode":"lockstep"}"#,
        )
        .unwrap();
        assert_eq!(sim.cycles, 250);
        assert_eq!(sim.fall_time, Some(2.5));
        assert_eq!(sim.extra.get("seed"), Some(&serde_json::json!(7)));
        let mut r = LaunchReport::new(LaunchInfo {
            file: "launch.toml".into(),
            instance: "x".into(),
            mode: Mode::Lockstep,
            control_hz: 100.0,
            physics_hz: 1000.0,
        });
        r.sim = Some(sim);
        r.processes.push(ProcessExit {
            name: "simulator".into(),
            pid: 42,
            code: Some(1),
            signal: None,
            stopped_by_launcher: false,
            retired: None,
        });
        let j = serde_json::to_value(&r).unwrap();
        assert_eq!(j["fell"], serde_json::json!(true));
        assert_eq!(j["seed"], serde_json::json!(7));
        assert_eq!(j["latency_us"]["p50"], serde_json::json!(12.0));
        assert_eq!(j["mode"], serde_json::json!("lockstep"));
        assert_eq!(j["launch"]["mode"], serde_json::json!("lockstep"));
        assert_eq!(j["pushes"][0]["impulse"][0], serde_json::json!(1));
        assert_eq!(j["processes"][0]["code"], serde_json::json!(1));
        let back: LaunchReport = serde_json::from_value(j).unwrap();
        assert_eq!(back.sim.as_ref().map(|s| s.missed_deadlines), Some(3));
    }
}

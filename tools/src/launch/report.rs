//! The launcher's run report (`--report FILE.json`): the simulator's report
//! fields passed through, plus each process's exit. A serde struct of its
//! own so later issues can add fields (steps, velocity tracking, recovered
//! pushes) without touching the launcher's logic.

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::ExitStatus;

use serde::{Deserialize, Serialize};

use super::config::Mode;

/// What the simulator reports at the end of its run (`--report`). Fields the
/// launcher does not know are kept in `extra` and written through unchanged.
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
    /// Latency statistics of the cycle, µs, as the simulator reports them.
    #[serde(default)]
    pub latency_us: serde_json::Value,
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
}

impl ProcessExit {
    pub fn new(name: &str, pid: u32, exit: Option<ExitStatus>, stopped: bool) -> Self {
        Self {
            name: name.to_owned(),
            pid,
            code: exit.and_then(|s| s.code()),
            signal: exit.and_then(|s| s.signal()),
            stopped_by_launcher: stopped,
        }
    }
}

/// The report of `capstep launch`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaunchReport {
    /// The launch file used (`<embedded>/launch.toml` for the built-in one).
    pub launch_file: String,
    pub instance: String,
    pub mode: String,
    pub control_hz: f64,
    pub physics_hz: f64,
    /// How the run ended: "completed", "interrupted", or "failed: <why>".
    pub outcome: String,
    /// The simulator's report, flattened into this one (absent when the set
    /// had no simulator or it wrote none).
    #[serde(flatten)]
    pub sim: Option<SimReport>,
    pub processes: Vec<ProcessExit>,
}

impl LaunchReport {
    pub fn new(
        launch_file: &str,
        instance: &str,
        mode: Mode,
        control_hz: f64,
        physics_hz: f64,
    ) -> Self {
        Self {
            launch_file: launch_file.to_owned(),
            instance: instance.to_owned(),
            mode: match mode {
                Mode::Lockstep => "lockstep".into(),
                Mode::Realtime => "realtime".into(),
            },
            control_hz,
            physics_hz,
            outcome: String::new(),
            sim: None,
            processes: Vec::new(),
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
                "latency_us":{"p50":12.0},"pushes":[{"t":1.0,"impulse":[1,0,0]}],"seed":7}"#,
        )
        .unwrap();
        assert_eq!(sim.cycles, 250);
        assert_eq!(sim.fall_time, Some(2.5));
        assert_eq!(sim.extra.get("seed"), Some(&serde_json::json!(7)));
        let mut r = LaunchReport::new("launch.toml", "x", Mode::Lockstep, 100.0, 1000.0);
        r.sim = Some(sim);
        r.processes.push(ProcessExit {
            name: "simulator".into(),
            pid: 42,
            code: Some(1),
            signal: None,
            stopped_by_launcher: false,
        });
        let j = serde_json::to_value(&r).unwrap();
        assert_eq!(j["fell"], serde_json::json!(true));
        assert_eq!(j["seed"], serde_json::json!(7));
        assert_eq!(j["pushes"][0]["impulse"][0], serde_json::json!(1));
        assert_eq!(j["processes"][0]["code"], serde_json::json!(1));
        let back: LaunchReport = serde_json::from_value(j).unwrap();
        assert_eq!(back.sim.as_ref().map(|s| s.missed_deadlines), Some(3));
    }
}

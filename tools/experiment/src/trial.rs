//! One push trial: its scenario file (pure) and one real lockstep run of the
//! pipeline (`capstep launch --lockstep`) that grades it.
//!
//! Protocol (IHMC's): a push is a velocity change Δv of the whole robot,
//! delivered within one control cycle as the impulse J = m · Δv on the trunk
//! (the simulator applies it as a change of the generalized velocities).
//! The robot walks with the gait's command V from t = 0; after
//! [`SETTLE`] s the push waits for the next touch-down of the **left** foot
//! (so the left foot supports during the pushed step, the right one swings),
//! then for `phase` × T̄, T̄ the mean of the last two measured step durations
//! (see the scenario's phase trigger). The run ends at a fall, [`MARGIN`] s
//! after the push is graded recovered, or at [`DURATION`] s.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

/// Walking time before the push is armed, s. Both gaits' footsteps are
/// steady from their second step on (≈ 0.7 s; step vectors within 0.3 mm
/// of the later walk, step times 0.295–0.33 s), so the grade's reference,
/// the last 4 steps before the push (from ≈ 1 s on), is the limit cycle.
pub const SETTLE: f64 = 1.5;
/// Run length, s: the push comes at ≈ 1.5–2.4 s (the next left touch-down,
/// then the phase), leaving ≥ 4.6 s to recover (the grade's window is 5 s).
pub const DURATION: f64 = 7.0;
/// Walking time kept after the recovery, s: one or two more steps. In the
/// full map run to 10 s (480 trials) no recovered trial fell later.
pub const MARGIN: f64 = 0.5;

/// A push direction in the robot's heading frame at the push (x forward
/// along the trunk's heading, y left), whichever way the robot has turned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Direction {
    pub name: &'static str,
    /// Angle from +x towards +y, degrees.
    pub deg: f64,
}

/// The 8 directions of the map.
pub const DIRECTIONS: [Direction; 8] = [
    Direction {
        name: "forward",
        deg: 0.0,
    },
    Direction {
        name: "forward-left",
        deg: 45.0,
    },
    Direction {
        name: "left",
        deg: 90.0,
    },
    Direction {
        name: "backward-left",
        deg: 135.0,
    },
    Direction {
        name: "backward",
        deg: 180.0,
    },
    Direction {
        name: "backward-right",
        deg: 225.0,
    },
    Direction {
        name: "right",
        deg: 270.0,
    },
    Direction {
        name: "forward-right",
        deg: 315.0,
    },
];

/// A walking gait: the velocity command V = (Vx m/s, Vy m/s, Vθ rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gait {
    pub name: &'static str,
    pub v: [f64; 3],
}

/// Walking on the spot, and forward at 0.2 m/s.
pub const GAITS: [Gait; 2] = [
    Gait {
        name: "spot",
        v: [0.0, 0.0, 0.0],
    },
    Gait {
        name: "forward",
        v: [0.2, 0.0, 0.0],
    },
];

/// One trial: gait, push direction (deg in the heading frame), phase of the step in [0, 1),
/// velocity change Δv (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrialSpec {
    pub v: [f64; 3],
    pub deg: f64,
    pub phase: f64,
    pub dv: f64,
}

impl TrialSpec {
    /// The impulse J = m · Δv · (cos θ, sin θ, 0), N·s in the heading frame,
    /// for total mass `mass` (kg).
    pub fn impulse(&self, mass: f64) -> [f64; 3] {
        let (s, c) = self.deg.to_radians().sin_cos();
        let j = mass * self.dv;
        [j * c, j * s, 0.0]
    }

    /// The scenario file of the trial.
    pub fn scenario_toml(&self, mass: f64) -> String {
        let [jx, jy, jz] = self.impulse(mass);
        let [vx, vy, vt] = self.v;
        format!(
            "description = \"push trial: dv {dv} m/s at {deg} deg, phase {phase}\"\n\
             duration = {DURATION:?}\nend_after_recovery = {MARGIN:?}\n\n\
             [[velocity]]\nat = 0.0\nv = [{vx:?}, {vy:?}, {vt:?}]\n\n\
             [[push]]\nat = {SETTLE:?}\nimpulse = [{jx:?}, {jy:?}, {jz:?}]\nframe = \"heading\"\n\
             phase = {phase:?}\nsupport = \"left\"\n",
            dv = self.dv,
            deg = self.deg,
            phase = self.phase,
        )
    }
}

/// What one trial measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrialOutcome {
    /// Δv tried, m/s.
    pub dv: f64,
    /// The simulator's fall detector fired.
    pub fell: bool,
    /// Sim time of the push, s (None: it was never applied).
    pub push_at: Option<f64>,
    /// Measured momentum change of the push, N·s in W.
    pub momentum_change: Option<[f64; 3]>,
    /// The simulator's grade: no fall and two footsteps back within 10 %.
    pub recovered: bool,
    pub steps_to_recover: Option<usize>,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// Sim time the run lasted, s: less than [`DURATION`] when it ended at
    /// its outcome.
    pub sim_s: f64,
}

impl TrialOutcome {
    /// Survived: the push was applied and the robot did not fall.
    pub fn survived(&self) -> bool {
        self.push_at.is_some() && !self.fell
    }
}

/// The part of the run report a trial reads.
#[derive(Debug, Deserialize)]
struct ReportJson {
    fell: bool,
    pushes: Vec<PushJson>,
    sim_time: f64,
    /// Why the simulator ended: "duration", "fell" or "recovered" when it
    /// ran the trial to its outcome.
    #[serde(default)]
    stopped_by: Option<String>,
}

#[derive(Debug, Deserialize)]
struct PushJson {
    at: f64,
    momentum_change: [f64; 3],
    recovered: bool,
    steps_to_recover: Option<usize>,
}

/// Runs trials as `capstep launch --lockstep --no-standby` processes, each
/// on its own bus instance, with the launch file's parameters.
#[derive(Debug)]
pub struct Runner {
    /// The `capstep` executable.
    pub exe: PathBuf,
    /// Launch file (None: the launcher's default, ./launch.toml).
    pub launch_file: Option<PathBuf>,
    /// Where scenario, report and log files go (created, removed on drop).
    pub dir: PathBuf,
    /// Total robot mass m, kg.
    pub mass: f64,
    next: AtomicU64,
}

impl Runner {
    pub fn new(launch_file: Option<PathBuf>, mass: f64) -> anyhow::Result<Self> {
        // Bad launch files fail here, before any run; a log file in it would
        // be written by every parallel trial at once.
        let cfg = capstep_launch::load(launch_file.as_deref())?;
        if let Some(log) = &cfg.log {
            bail!(
                "the launch file sets log = {}: every trial would write it; remove it for experiments",
                log.display()
            );
        }
        let exe = std::env::current_exe().context("cannot find the capstep executable")?;
        let dir = std::env::temp_dir().join(format!("capstep-experiment-{}", std::process::id()));
        std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
        Ok(Self {
            exe,
            launch_file,
            dir,
            mass,
            next: AtomicU64::new(0),
        })
    }

    /// Runs one trial; retries once when the run itself failed (not a fall).
    pub fn run(&self, spec: &TrialSpec) -> anyhow::Result<TrialOutcome> {
        match self.run_once(spec) {
            Ok(o) => Ok(o),
            Err(e) => {
                tracing::warn!("trial failed, retrying once: {e:#}");
                self.run_once(spec)
            }
        }
    }

    fn run_once(&self, spec: &TrialSpec) -> anyhow::Result<TrialOutcome> {
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        let instance = format!("pm{}-{id}", std::process::id());
        let scenario = self.dir.join(format!("{instance}.toml"));
        let report = self.dir.join(format!("{instance}.json"));
        let log = self.dir.join(format!("{instance}.log"));
        std::fs::write(&scenario, spec.scenario_toml(self.mass))
            .with_context(|| format!("{}", scenario.display()))?;
        let out = std::fs::File::create(&log).with_context(|| format!("{}", log.display()))?;
        let err = out.try_clone()?;
        let mut cmd = Command::new(&self.exe);
        cmd.arg("launch");
        if let Some(f) = &self.launch_file {
            cmd.arg(f);
        }
        // No standby: a trial has no fault to survive, and the shadowing
        // motion process costs 12-20 % of a trial's wall time.
        cmd.arg("--lockstep")
            .arg("--no-standby")
            .arg("--scenario")
            .arg(&scenario)
            .arg("--report")
            .arg(&report)
            .arg("--instance")
            .arg(&instance)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err);
        let t0 = Instant::now();
        let status = cmd.status().context("cannot start capstep launch")?;
        let wall_s = t0.elapsed().as_secs_f64();
        let complete = matches!(status.code(), Some(0) | Some(1));
        // A launcher that failed after the simulator ran the whole scenario
        // (e.g. it took the simulator's exit 1 on a fall for a crash) still
        // leaves a valid grade.
        let outcome = match read_report(&report, spec.dv, wall_s) {
            Ok((o, ran_through)) if complete || ran_through => o,
            Ok(_) | Err(_) => bail!(
                "capstep launch exited with {status} (log: {})",
                log.display()
            ),
        };
        for f in [&scenario, &report, &log] {
            let _ = std::fs::remove_file(f);
        }
        Ok(outcome)
    }
}

impl Drop for Runner {
    fn drop(&mut self) {
        // Only empty when every trial succeeded; failed trials' logs stay.
        let _ = std::fs::remove_dir(&self.dir);
    }
}

/// Reads a run report into the outcome of a trial at `dv`, and whether the
/// simulator ran the whole scenario.
fn read_report(path: &Path, dv: f64, wall_s: f64) -> anyhow::Result<(TrialOutcome, bool)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("no report {}", path.display()))?;
    let r: ReportJson =
        serde_json::from_str(&text).with_context(|| format!("report {}", path.display()))?;
    let p = r.pushes.first();
    let ran_through = matches!(
        r.stopped_by.as_deref(),
        Some("duration" | "fell" | "recovered")
    );
    let outcome = TrialOutcome {
        dv,
        fell: r.fell,
        push_at: p.map(|p| p.at),
        momentum_change: p.map(|p| p.momentum_change),
        recovered: p.is_some_and(|p| p.recovered),
        steps_to_recover: p.and_then(|p| p.steps_to_recover),
        wall_s,
        sim_s: r.sim_time,
    };
    Ok((outcome, ran_through))
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::scenario::{PhaseTrigger, Scenario};

    #[test]
    fn scenario_of_a_trial_parses_back() {
        let spec = TrialSpec {
            v: [0.2, 0.0, 0.0],
            deg: 135.0,
            phase: 0.3,
            dv: 0.4,
        };
        let s = Scenario::parse("trial.toml", &spec.scenario_toml(13.5)).unwrap();
        assert_eq!(s.duration, DURATION);
        assert_eq!(s.end_after_recovery, Some(MARGIN));
        assert_eq!(s.velocity_at(0.0), [0.2, 0.0, 0.0]);
        assert_eq!(s.pushes.len(), 1);
        let p = s.pushes[0];
        assert_eq!(p.at, SETTLE);
        assert_eq!(
            p.phase,
            Some(PhaseTrigger {
                phase: 0.3,
                support: Some(0)
            })
        );
        // J = m Δv = 13.5 · 0.4 = 5.4 N·s at 135°: (−3.818, 3.818, 0).
        let h = 5.4 / 2f64.sqrt();
        assert!((p.impulse[0] + h).abs() < 1e-9 && (p.impulse[1] - h).abs() < 1e-9);
        assert_eq!(p.impulse[2], 0.0);
        let n: f64 = p.impulse.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((n - 13.5 * 0.4).abs() < 1e-9);
    }

    #[test]
    fn directions_are_the_eight_compass_points() {
        for (i, d) in DIRECTIONS.iter().enumerate() {
            assert_eq!(d.deg, 45.0 * i as f64);
        }
        let left = TrialSpec {
            v: [0.0; 3],
            deg: 90.0,
            phase: 0.5,
            dv: 0.22,
        };
        // The paper's 3 N·s lateral push is Δv = 3 / 13.5 = 0.222 m/s.
        let j = left.impulse(13.5);
        assert!(j[0].abs() < 1e-12 && (j[1] - 2.97).abs() < 1e-9);
    }

    #[test]
    fn report_without_a_push_is_not_survived() {
        let dir = std::env::temp_dir().join(format!("capstep-trial-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("r.json");
        std::fs::write(
            &p,
            r#"{"fell": false, "pushes": [], "steps": 3, "sim_time": 8.0}"#,
        )
        .unwrap();
        let (o, ran_through) = read_report(&p, 0.3, 1.0).unwrap();
        assert!(!o.survived() && !o.fell && o.push_at.is_none() && !ran_through);
        std::fs::write(
            &p,
            r#"{"fell": false, "pushes": [{"at": 3.4, "impulse": [0,4,0], "momentum_change": [0, 4.0, 0],
               "recovered": true, "steps_to_recover": 2}], "stopped_by": "recovered", "sim_time": 5.2}"#,
        )
        .unwrap();
        let (o, ran_through) = read_report(&p, 0.3, 1.0).unwrap();
        assert!(o.survived() && o.recovered && o.steps_to_recover == Some(2) && ran_through);
        assert_eq!(o.sim_s, 5.2);
        std::fs::write(&p, "{").unwrap();
        assert!(read_report(&p, 0.3, 1.0).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

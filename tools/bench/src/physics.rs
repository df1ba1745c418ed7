//! `capstep bench --physics`: the simulator's physics against a peer engine.
//!
//! The same robot description, held standing by its servos (the launch
//! file's kp, kd and solver settings), is stepped in rapier (this crate's
//! simulator) and in MuJoCo (`scripts/physics-peer/mujoco_peer.py`, Python
//! `mujoco` pinned in its `requirements.txt`), alternately `--repeat`
//! times. Per engine: the per-step cost (p50/p90/p99), the speed (sim s per
//! wall s) and, after the same push J on the trunk's CoM, the whole-body CoM
//! trajectory over [`WINDOW`] s. The two trajectories are compared sample by
//! sample: both engines must simulate the same robot, so that a cheap engine
//! is not cheap because it is wrong. MuJoCo is a benchmark peer, not a
//! dependency of the pipeline.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

use anyhow::Context;
use capstep_simulator::report::nearest_rank;
use capstep_simulator::{sim::default_standing, CycleInput, Sim, SimConfig};
use serde::{Deserialize, Serialize};

use super::{load_average, BenchArgs};
use capstep_launch as launch;

/// Held standing before anything is measured, s.
pub const SETTLE: f64 = 1.0;
/// The push's observation window, s.
pub const WINDOW: f64 = 0.5;
/// Trajectory sample interval, s (one control cycle of the bench's Sim).
pub const SAMPLE: f64 = 0.01;

/// Per-step cost of one engine, µs.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StepCost {
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub mean: f64,
}

/// One engine's response to the push.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PushResponse {
    pub impulse: [f64; 3],
    /// Σ mᵢ vᵢ after the kick − before, N·s.
    pub momentum_change: [f64; 3],
    /// CoM(t) − CoM(push), every [`SAMPLE`] s from 0 to [`WINDOW`]: [t, x, y, z].
    pub trajectory: Vec<[f64; 4]>,
    pub com_displacement: [f64; 3],
    pub fell: bool,
}

/// One run of one engine.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EngineRun {
    pub engine: String,
    pub step_us: StepCost,
    /// Sim seconds per wall second over the timed steps.
    pub speed: f64,
    pub push: PushResponse,
}

/// The result of `capstep bench --physics` (`--json`).
#[derive(Debug, Clone, Serialize)]
pub struct PhysicsResult {
    pub physics_hz: f64,
    pub solver_iterations: usize,
    pub pgs_iterations: usize,
    pub steps: usize,
    /// The run of median p50 of each engine.
    pub rapier: EngineRun,
    pub mujoco: EngineRun,
    /// rapier's p50 step / MuJoCo's (target ≤ 3).
    pub step_ratio: f64,
    /// MuJoCo's speed / rapier's: the same ratio per sim second, which
    /// differs from `step_ratio` when the engines step at different rates.
    pub speed_ratio: f64,
    /// p50 of every run, µs, in order.
    pub rapier_p50_all: Vec<f64>,
    pub mujoco_p50_all: Vec<f64>,
    /// Largest |CoM_rapier(t) − CoM_mujoco(t)| over the window, m.
    pub trajectory_max_diff: f64,
    /// The largest CoM excursion of either engine over the window, m.
    pub trajectory_peak: f64,
    /// trajectory_max_diff / trajectory_peak.
    pub trajectory_rel_diff: f64,
    /// The largest CoM excursion along the push of each engine (the first
    /// swing: it decays after), m.
    pub rapier_peak_along_push: f64,
    pub mujoco_peak_along_push: f64,
    /// |rapier − MuJoCo| / MuJoCo of that excursion.
    pub peak_rel_diff: f64,
    pub load_average: Option<f64>,
}

/// Nearest-rank percentiles of `t` (µs), as the simulator's reports take them.
fn cost(t: Vec<f64>) -> StepCost {
    let q = |p: f64| nearest_rank(&t, p);
    StepCost {
        p50: q(0.5),
        p90: q(0.9),
        p99: q(0.99),
        mean: t.iter().sum::<f64>() / t.len() as f64,
    }
}

fn held_sim(cfg: &SimConfig) -> anyhow::Result<Sim> {
    let mut sim = Sim::new(cfg.clone(), default_standing()).context("the rapier robot")?;
    let hold = held(&sim);
    for _ in 0..(SETTLE / SAMPLE).round() as usize {
        sim.step(&hold)?;
    }
    Ok(sim)
}

fn held(sim: &Sim) -> CycleInput {
    CycleInput {
        q: sim.standing(),
        ..Default::default()
    }
}

/// The rapier side: `steps` timed physics steps held standing, then the
/// push from a freshly settled robot.
pub fn rapier_run(cfg: &SimConfig, steps: usize, push: [f64; 3]) -> anyhow::Result<EngineRun> {
    let mut sim = held_sim(cfg)?;
    let mut t = Vec::with_capacity(steps);
    let start = Instant::now();
    for _ in 0..steps {
        let s = Instant::now();
        sim.physics_step();
        t.push(s.elapsed().as_secs_f64() * 1e6);
    }
    let speed = steps as f64 / cfg.physics_hz / start.elapsed().as_secs_f64();

    let mut sim = held_sim(cfg)?;
    let hold = held(&sim);
    let c0 = sim.observe().truth.com;
    let mut trajectory = vec![[0.0; 4]];
    let mut fell = false;
    for i in 1..=(WINDOW / SAMPLE).round() as usize {
        let input = CycleInput {
            push: (i == 1).then_some(push),
            ..hold
        };
        let o = sim.step(&input)?;
        fell |= o.truth.fallen;
        let c = o.truth.com;
        trajectory.push([i as f64 * SAMPLE, c[0] - c0[0], c[1] - c0[1], c[2] - c0[2]]);
    }
    let last = trajectory[trajectory.len() - 1];
    Ok(EngineRun {
        engine: "rapier".into(),
        step_us: cost(t),
        speed,
        push: PushResponse {
            impulse: push,
            momentum_change: sim.pushes().first().map_or([0.0; 3], |p| p.momentum_change),
            trajectory,
            com_displacement: [last[1], last[2], last[3]],
            fell,
        },
    })
}

/// The peer script's path: `scripts/physics-peer/mujoco_peer.py` in the
/// repository this binary was built from.
pub fn peer_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/physics-peer/mujoco_peer.py")
}

/// The MuJoCo side, run by the peer script (`CAPSTEP_PYTHON`, default
/// `python3`).
pub fn mujoco_run(cfg: &SimConfig, steps: usize, push: [f64; 3]) -> anyhow::Result<EngineRun> {
    let python = std::env::var("CAPSTEP_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = peer_script();
    let v = |a: [f64; 3]| format!("{},{},{}", a[0], a[1], a[2]);
    let out = Command::new(&python)
        .arg(&script)
        .arg("--urdf")
        .arg(&cfg.urdf)
        .args(["--kp", &cfg.kp.to_string(), "--kv", &cfg.kd.to_string()])
        .args(["--dt", &(1.0 / cfg.physics_hz).to_string()])
        .args([
            "--settle",
            &SETTLE.to_string(),
            "--steps",
            &steps.to_string(),
        ])
        .args(["--push", &v(push), "--push-window", &WINDOW.to_string()])
        .args(["--solref", &solref(cfg)])
        .arg("--json")
        .stdin(Stdio::null())
        .output()
        .with_context(|| format!("cannot run {python} {}", script.display()))?;
    if !out.status.success() {
        anyhow::bail!(
            "the MuJoCo peer failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let mut run: EngineRun = serde_json::from_slice(&out.stdout)
        .with_context(|| format!("the MuJoCo peer's output ({})", script.display()))?;
    run.engine = "mujoco".into();
    Ok(run)
}

/// MuJoCo's contact `solref` for rapier's ground: critically damped, time
/// constant 1/ω of the contact's natural frequency, at least 2 dt (MuJoCo's
/// own lower clamp).
pub fn solref(cfg: &SimConfig) -> String {
    let omega = 2.0 * std::f64::consts::PI * cfg.contact_hz;
    let timeconst = (1.0 / omega).max(2.0 / cfg.physics_hz);
    format!("{timeconst},1")
}

/// Largest distance between two trajectories sampled at the same times, and
/// the largest excursion of either.
pub fn compare(a: &[[f64; 4]], b: &[[f64; 4]]) -> (f64, f64) {
    let norm = |p: &[f64; 4]| (p[1] * p[1] + p[2] * p[2] + p[3] * p[3]).sqrt();
    let mut diff = 0.0f64;
    let mut peak = 0.0f64;
    for (p, q) in a.iter().zip(b) {
        let d = [0.0, p[1] - q[1], p[2] - q[2], p[3] - q[3]];
        diff = diff.max(norm(&d));
        peak = peak.max(norm(p)).max(norm(q));
    }
    (diff, peak)
}

/// The largest excursion of a trajectory along the direction of `j`.
pub fn peak_along(t: &[[f64; 4]], j: [f64; 3]) -> f64 {
    let n = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt();
    if n == 0.0 {
        return 0.0;
    }
    t.iter()
        .map(|p| (p[1] * j[0] + p[2] * j[1] + p[3] * j[2]) / n)
        .fold(0.0, f64::max)
}

fn median_run(runs: &[EngineRun]) -> EngineRun {
    let mut v: Vec<&EngineRun> = runs.iter().collect();
    v.sort_by(|a, b| a.step_us.p50.total_cmp(&b.step_us.p50));
    v[v.len() / 2].clone()
}

/// The bench's robot: the launch file's simulator parameters, sampled every
/// [`SAMPLE`] s.
fn sim_config(args: &BenchArgs) -> anyhow::Result<SimConfig> {
    let cfg = launch::load(args.launch_file.as_deref())?;
    let params = cfg
        .processes
        .iter()
        .find(|p| p.name == "simulator")
        .and_then(|p| p.params.clone());
    let mut sim: SimConfig = match params {
        Some(j) => serde_json::from_value(j).context("the simulator's params")?,
        None => SimConfig::default(),
    };
    sim.physics_hz = cfg.physics_hz;
    sim.control_hz = 1.0 / SAMPLE;
    sim.steps_per_cycle()?;
    Ok(sim)
}

/// Runs `capstep bench --physics`.
pub fn run(args: &BenchArgs, steps: usize, push: [f64; 3]) -> anyhow::Result<ExitCode> {
    let cfg = sim_config(args)?;
    let (mut rapier, mut mujoco) = (Vec::new(), Vec::new());
    for _ in 0..args.repeat.max(1) {
        rapier.push(rapier_run(&cfg, steps, push)?);
        mujoco.push(mujoco_run(&cfg, steps, push)?);
    }
    let (r, m) = (median_run(&rapier), median_run(&mujoco));
    let (diff, peak) = compare(&r.push.trajectory, &m.push.trajectory);
    let (rp, mp) = (
        peak_along(&r.push.trajectory, push),
        peak_along(&m.push.trajectory, push),
    );
    let result = PhysicsResult {
        physics_hz: cfg.physics_hz,
        solver_iterations: cfg.solver_iterations,
        pgs_iterations: cfg.pgs_iterations,
        steps,
        step_ratio: r.step_us.p50 / m.step_us.p50,
        speed_ratio: m.speed / r.speed,
        rapier_p50_all: rapier.iter().map(|x| x.step_us.p50).collect(),
        mujoco_p50_all: mujoco.iter().map(|x| x.step_us.p50).collect(),
        trajectory_max_diff: diff,
        trajectory_peak: peak,
        trajectory_rel_diff: if peak > 0.0 { diff / peak } else { 0.0 },
        rapier_peak_along_push: rp,
        mujoco_peak_along_push: mp,
        peak_rel_diff: if mp > 0.0 { (rp - mp).abs() / mp } else { 0.0 },
        load_average: load_average(),
        rapier: r,
        mujoco: m,
    };
    if args.json {
        super::print_stdout(&serde_json::to_string(&result)?);
    } else {
        super::print_stdout(&table(&result));
    }
    Ok(ExitCode::SUCCESS)
}

fn table(r: &PhysicsResult) -> String {
    let row = |e: &EngineRun| {
        let d = e.push.com_displacement;
        format!(
            "{:<7} {:>8.1} {:>8.1} {:>8.1} {:>9.1}   ({:+.1}, {:+.1}, {:+.1}) mm{}",
            e.engine,
            e.step_us.p50,
            e.step_us.p90,
            e.step_us.p99,
            e.speed,
            d[0] * 1e3,
            d[1] * 1e3,
            d[2] * 1e3,
            if e.push.fell { "  FELL" } else { "" }
        )
    };
    format!(
        "held standing, {} Hz physics ({} substeps, {} PGS), {} steps, median of {} runs\n\
         engine   p50 µs   p90 µs   p99 µs  sim s/s   CoM {} s after J = {:?} N·s\n{}\n{}\n\
         rapier / MuJoCo: step {:.2}×, per sim second {:.2}×\n\
         CoM excursion along the push: rapier {:.2} mm, MuJoCo {:.2} mm ({:.0} % apart)\n\
         CoM trajectories: max difference {:.1} mm of a {:.1} mm peak ({:.0} %)",
        r.physics_hz,
        r.solver_iterations,
        r.pgs_iterations,
        r.steps,
        r.rapier_p50_all.len(),
        WINDOW,
        r.rapier.push.impulse,
        row(&r.rapier),
        row(&r.mujoco),
        r.step_ratio,
        r.speed_ratio,
        r.rapier_peak_along_push * 1e3,
        r.mujoco_peak_along_push * 1e3,
        r.peak_rel_diff * 100.0,
        r.trajectory_max_diff * 1e3,
        r.trajectory_peak * 1e3,
        r.trajectory_rel_diff * 100.0
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_ramp() {
        let c = cost((1..=100).map(f64::from).collect());
        // Nearest rank of 1..=100: the p-th value.
        assert_eq!((c.p50, c.p90, c.p99), (50.0, 90.0, 99.0));
        assert!((c.mean - 50.5).abs() < 1e-12);
    }

    #[test]
    fn trajectories_compared_sample_by_sample() {
        let a = [[0.0, 0.0, 0.0, 0.0], [0.01, 0.003, 0.004, 0.0]];
        let b = [[0.0, 0.0, 0.0, 0.0], [0.01, 0.0, 0.0, 0.0]];
        let (diff, peak) = compare(&a, &b);
        assert!((diff - 0.005).abs() < 1e-12 && (peak - 0.005).abs() < 1e-12);
    }

    #[test]
    fn the_peak_is_taken_along_the_push() {
        let t = [
            [0.0, 0.0, 0.0, 0.0],
            [0.1, 0.002, -0.004, 0.0],
            [0.2, -0.001, 0.003, 0.0],
        ];
        assert!((peak_along(&t, [0.0, -2.0, 0.0]) - 0.004).abs() < 1e-12);
        assert!((peak_along(&t, [1.0, 0.0, 0.0]) - 0.002).abs() < 1e-12);
        assert_eq!(peak_along(&t, [0.0; 3]), 0.0);
    }

    #[test]
    fn solref_is_the_contact_time_constant_clamped_to_two_steps() {
        let mut c = SimConfig {
            contact_hz: 500.0,
            physics_hz: 1000.0,
            ..SimConfig::default()
        };
        assert_eq!(solref(&c), "0.002,1");
        c.contact_hz = 10.0;
        let t: f64 = solref(&c).split(',').next().unwrap().parse().unwrap();
        assert!((t - 1.0 / (20.0 * std::f64::consts::PI)).abs() < 1e-12);
    }
}

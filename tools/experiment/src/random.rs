//! `capstep experiment random-pushes`: N pushes of random direction (uniform
//! in [0°, 360°) in the heading frame), phase (uniform in [0, 1) of the left-support step)
//! and magnitude (Δv uniform in [0, max-dv]), drawn from a seeded StdRng;
//! each a real lockstep run (see [`super::trial`]); the success rate.

use std::fmt::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::Serialize;

use super::pool::{default_jobs, parallel_map, progress};
use super::push_map::{commit, launch_name};
use super::trial::{Gait, Runner, TrialOutcome, TrialSpec, GAITS};

/// Flags of `capstep experiment random-pushes`.
#[derive(Debug, Clone, clap::Args)]
pub struct RandomArgs {
    /// Launch file whose parameters the trials use [default: ./launch.toml, else the built-in one].
    pub launch_file: Option<PathBuf>,
    /// Number of pushes.
    #[arg(long, default_value_t = 40)]
    pub n: usize,
    /// Seed of the random generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Largest Δv, m/s.
    #[arg(long, default_value_t = 0.6, value_name = "M/S")]
    pub max_dv: f64,
    /// Gait: spot (V = 0) or forward (V = 0.2 m/s).
    #[arg(long, default_value = "spot")]
    pub gait: String,
    /// Write every trial and the rate as JSON here.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Trials run in parallel [default: the number of cores].
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
}

/// One random push and its outcome.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RandomTrial {
    pub spec: TrialSpec,
    /// None: the run failed twice (counted as not survived).
    pub outcome: Option<TrialOutcome>,
}

/// The experiment's result.
#[derive(Debug, Clone, Serialize)]
pub struct RandomPushes {
    pub launch_file: String,
    pub commit: Option<String>,
    pub gait: Gait,
    pub seed: u64,
    pub max_dv: f64,
    pub n: usize,
    pub survived: usize,
    pub success_rate: f64,
    pub recovered: usize,
    pub wall_s: f64,
    pub trials: Vec<RandomTrial>,
}

/// The `n` pushes of `seed` (pure, deterministic).
pub fn draw(n: usize, seed: u64, max_dv: f64, gait: Gait) -> Vec<TrialSpec> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| TrialSpec {
            v: gait.v,
            deg: rng.random_range(0.0..360.0),
            phase: rng.random_range(0.0..1.0),
            dv: max_dv * rng.random::<f64>(),
        })
        .collect()
}

/// Survived / tried per quarter of [0, max-dv], as a markdown table.
pub fn markdown(r: &RandomPushes) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nRandom pushes, gait `{}`, seed {}, Δv uniform in [0, {}] m/s: **{}/{} survived ({:.0} %)**, {} graded recovered.\n",
        r.gait.name,
        r.seed,
        r.max_dv,
        r.survived,
        r.n,
        100.0 * r.success_rate,
        r.recovered
    );
    let _ = writeln!(out, "| Δv (m/s) | pushes | survived |\n|---|---|---|");
    for q in 0..4 {
        let (lo, hi) = (r.max_dv * q as f64 / 4.0, r.max_dv * (q + 1) as f64 / 4.0);
        let bin: Vec<&RandomTrial> = r
            .trials
            .iter()
            .filter(|t| t.spec.dv >= lo && (t.spec.dv < hi || (q == 3 && t.spec.dv <= hi)))
            .collect();
        let ok = bin
            .iter()
            .filter(|t| t.outcome.is_some_and(|o| o.survived()))
            .count();
        let _ = writeln!(out, "| {lo:.2}–{hi:.2} | {} | {ok} |", bin.len());
    }
    out
}

/// Runs `capstep experiment random-pushes`.
pub fn run(args: RandomArgs) -> anyhow::Result<ExitCode> {
    if !(args.max_dv.is_finite() && args.max_dv > 0.0) {
        bail!(
            "--max-dv: expected a finite number > 0, found {}",
            args.max_dv
        );
    }
    if args.n == 0 {
        bail!("--n: expected at least one push");
    }
    let gait = GAITS
        .iter()
        .copied()
        .find(|g| g.name == args.gait)
        .with_context(|| format!("--gait: unknown \"{}\" (spot or forward)", args.gait))?;
    if let Some(f) = &args.launch_file {
        if !f.is_file() {
            bail!("no such launch file: {}", f.display());
        }
    }
    let mass = capstep_model::robot::Robot::builtin().total_mass();
    let runner = Runner::new(args.launch_file.clone(), mass)?;
    let specs = draw(args.n, args.seed, args.max_dv, gait);
    let pb = progress(specs.len() as u64, "random-pushes");
    let t0 = Instant::now();
    let jobs = args.jobs.unwrap_or_else(default_jobs).max(1);
    let trials = parallel_map(&specs, jobs, |s| {
        let outcome = runner.run(s).map_err(|e| tracing::error!("{e:#}")).ok();
        pb.inc(1);
        RandomTrial { spec: *s, outcome }
    });
    pb.finish_and_clear();
    let survived = trials
        .iter()
        .filter(|t| t.outcome.is_some_and(|o| o.survived()))
        .count();
    let recovered = trials
        .iter()
        .filter(|t| t.outcome.is_some_and(|o| o.recovered))
        .count();
    let r = RandomPushes {
        launch_file: launch_name(&args.launch_file),
        commit: commit(),
        gait,
        seed: args.seed,
        max_dv: args.max_dv,
        n: trials.len(),
        survived,
        success_rate: survived as f64 / trials.len().max(1) as f64,
        recovered,
        wall_s: t0.elapsed().as_secs_f64(),
        trials,
    };
    print!("{}", markdown(&r));
    if let Some(p) = &args.json {
        let j = serde_json::to_string_pretty(&r)?;
        std::fs::write(p, j + "\n").with_context(|| format!("{}", p.display()))?;
        eprintln!("random-pushes: JSON written to {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_seeded_and_within_their_ranges() {
        let a = draw(500, 1, 0.6, GAITS[1]);
        assert_eq!(a, draw(500, 1, 0.6, GAITS[1]));
        assert_ne!(a, draw(500, 2, 0.6, GAITS[1]));
        assert!(a.iter().all(|s| (0.0..360.0).contains(&s.deg)
            && (0.0..1.0).contains(&s.phase)
            && (0.0..=0.6).contains(&s.dv)
            && s.v == [0.2, 0.0, 0.0]));
        // Uniform: means near the middle of each range (σ/√n ≈ 4.7°, 0.013, 0.008).
        let mean = |f: fn(&TrialSpec) -> f64| a.iter().map(f).sum::<f64>() / a.len() as f64;
        assert!((mean(|s| s.deg) - 180.0).abs() < 20.0);
        assert!((mean(|s| s.phase) - 0.5).abs() < 0.05);
        assert!((mean(|s| s.dv) - 0.3).abs() < 0.03);
    }

    #[test]
    fn rate_table_bins_the_trials() {
        let specs = draw(8, 3, 0.6, GAITS[0]);
        let trials: Vec<RandomTrial> = specs
            .iter()
            .map(|s| RandomTrial {
                spec: *s,
                outcome: Some(TrialOutcome {
                    dv: s.dv,
                    fell: s.dv > 0.3,
                    push_at: Some(3.1),
                    momentum_change: None,
                    recovered: false,
                    steps_to_recover: None,
                    wall_s: 1.0,
                    sim_s: 8.0,
                }),
            })
            .collect();
        let survived = specs.iter().filter(|s| s.dv <= 0.3).count();
        let r = RandomPushes {
            launch_file: String::new(),
            commit: None,
            gait: GAITS[0],
            seed: 3,
            max_dv: 0.6,
            n: 8,
            survived,
            success_rate: survived as f64 / 8.0,
            recovered: 0,
            wall_s: 0.0,
            trials,
        };
        let t = markdown(&r);
        assert!(t.contains(&format!("{survived}/8 survived")), "{t}");
        // The upper two bins (Δv > 0.3) survive nothing.
        let upper: usize = specs.iter().filter(|s| s.dv >= 0.45).count();
        assert!(t.contains(&format!("| 0.45–0.60 | {upper} | 0 |")), "{t}");
        let rows: usize = t
            .lines()
            .filter(|l| l.starts_with("| 0."))
            .map(|l| {
                l.split('|')
                    .nth(2)
                    .unwrap()
                    .trim()
                    .parse::<usize>()
                    .unwrap()
            })
            .sum();
        assert_eq!(rows, 8);
    }
}

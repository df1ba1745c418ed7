//! `capstep experiment push-map`: for each gait × direction × phase, the
//! largest Δv survived (bisection, see [`super::bisect`]), each trial a real
//! lockstep run of the pipeline (see [`super::trial`]).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context};

use super::bisect::Bisection;
use super::map::{Cell, PushMap};
use super::pool::{default_jobs, parallel_map, progress};
use super::trial::{Direction, Gait, Runner, TrialOutcome, TrialSpec, DIRECTIONS, GAITS};

/// Phases of the full map, fractions of the step time.
pub const PHASES: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];
/// Phases of `--quick`.
pub const QUICK_PHASES: [f64; 2] = [0.3, 0.7];

/// Flags of `capstep experiment push-map`.
#[derive(Debug, Clone, clap::Args)]
pub struct PushMapArgs {
    /// Launch file whose parameters the trials use [default: ./launch.toml, else the built-in one].
    pub launch_file: Option<PathBuf>,
    /// Coarse map: phases 30 and 70 %, bisection to 0.08 m/s.
    #[arg(long)]
    pub quick: bool,
    /// Write the map as JSON here.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Draw the heat map (PNG) here.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// Trials run in parallel [default: the number of cores].
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Gaits: spot (V = 0), forward (V = 0.2 m/s) [default: both].
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub gaits: Vec<String>,
    /// Directions by name (forward, forward-left, left, ...) [default: all 8].
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub directions: Vec<String>,
    /// Phases, fractions of the step time in [0, 1) [default: 0.1,0.3,0.5,0.7,0.9].
    #[arg(long, value_delimiter = ',', value_name = "FRACTIONS")]
    pub phases: Vec<f64>,
    /// Upper end of the bisection bracket, m/s.
    #[arg(long, default_value_t = 1.28, value_name = "M/S")]
    pub max_dv: f64,
    /// Bisection resolution, m/s [default: 0.02, --quick 0.08].
    #[arg(long, value_name = "M/S")]
    pub resolution: Option<f64>,
}

/// The items the map is made of, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub gaits: Vec<Gait>,
    pub directions: Vec<Direction>,
    pub phases: Vec<f64>,
    pub max_dv: f64,
    pub resolution: f64,
}

fn pick<T: Copy>(
    names: &[String],
    all: &[T],
    name_of: impl Fn(&T) -> &str,
    what: &str,
) -> anyhow::Result<Vec<T>> {
    if names.is_empty() {
        return Ok(all.to_vec());
    }
    names
        .iter()
        .map(|n| {
            all.iter()
                .copied()
                .find(|x| name_of(x) == n.as_str())
                .with_context(|| {
                    let known: Vec<&str> = all.iter().map(&name_of).collect();
                    format!("--{what}: unknown \"{n}\" (one of {})", known.join(", "))
                })
        })
        .collect()
}

impl Plan {
    /// The plan of the flags (pure).
    pub fn from_args(a: &PushMapArgs) -> anyhow::Result<Self> {
        let phases = if !a.phases.is_empty() {
            a.phases.clone()
        } else if a.quick {
            QUICK_PHASES.to_vec()
        } else {
            PHASES.to_vec()
        };
        if let Some(p) = phases.iter().find(|p| !(0.0..1.0).contains(*p)) {
            bail!("--phases: {p} is not a fraction of the step in [0, 1)");
        }
        let resolution = a.resolution.unwrap_or(if a.quick { 0.08 } else { 0.02 });
        if Bisection::new(a.max_dv, resolution).is_none() {
            bail!(
                "--max-dv {} / --resolution {resolution}: expected 0 < resolution <= max-dv, both finite",
                a.max_dv
            );
        }
        Ok(Self {
            gaits: pick(&a.gaits, &GAITS, |g| g.name, "gaits")?,
            directions: pick(&a.directions, &DIRECTIONS, |d| d.name, "directions")?,
            phases,
            max_dv: a.max_dv,
            resolution,
        })
    }

    /// Every (gait, direction, phase), gaits outermost.
    pub fn cells(&self) -> Vec<(Gait, Direction, f64)> {
        let mut v = Vec::new();
        for &g in &self.gaits {
            for &d in &self.directions {
                for &p in &self.phases {
                    v.push((g, d, p));
                }
            }
        }
        v
    }
}

/// Bisects one cell with `trial` running each Δv (pure but for `trial`).
pub fn bisect_cell(
    plan: &Plan,
    (gait, direction, phase): (Gait, Direction, f64),
    mut trial: impl FnMut(&TrialSpec) -> anyhow::Result<TrialOutcome>,
) -> Cell {
    let mut b = Bisection::new(plan.max_dv, plan.resolution).unwrap_or(Bisection {
        lo: 0.0,
        hi: 0.0,
        resolution: 1.0,
        any_fell: false,
    });
    let mut trials = Vec::new();
    let mut errors = 0;
    while let Some(dv) = b.next() {
        let spec = TrialSpec {
            v: gait.v,
            deg: direction.deg,
            phase,
            dv,
        };
        let survived = match trial(&spec) {
            Ok(o) => {
                trials.push(o);
                o.survived()
            }
            Err(e) => {
                tracing::error!("{} {} {phase}: Δv {dv}: {e:#}", gait.name, direction.name);
                errors += 1;
                false
            }
        };
        b.record(dv, survived);
    }
    let best = trials.iter().find(|t| t.survived() && t.dv == b.lo);
    Cell {
        gait,
        direction,
        phase,
        max_dv: b.lo,
        capped: !b.any_fell,
        recovered: best.is_some_and(|t| t.recovered),
        steps_to_recover: best.and_then(|t| t.steps_to_recover),
        errors,
        trials,
    }
}

/// The current commit, best effort.
pub fn commit() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["describe", "--always", "--dirty"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

/// How the launch file is named in the output.
pub fn launch_name(f: &Option<PathBuf>) -> String {
    match f {
        Some(p) => p.display().to_string(),
        None if std::path::Path::new("launch.toml").is_file() => "./launch.toml".to_owned(),
        None => capstep_launch::EMBEDDED_NAME.to_owned(),
    }
}

/// Runs `capstep experiment push-map`.
pub fn run(args: PushMapArgs) -> anyhow::Result<ExitCode> {
    let plan = Plan::from_args(&args)?;
    if let Some(f) = &args.launch_file {
        if !f.is_file() {
            bail!("no such launch file: {}", f.display());
        }
    }
    let mass = capstep_model::robot::Robot::builtin().total_mass();
    let runner = Runner::new(args.launch_file.clone(), mass)?;
    let jobs = args.jobs.unwrap_or_else(default_jobs).max(1);
    let cells = plan.cells();
    let per_cell = Bisection::trials(plan.max_dv, plan.resolution);
    let pb = progress((cells.len() * per_cell) as u64, "push-map");
    let t0 = Instant::now();
    let results = parallel_map(&cells, jobs, |&c| {
        bisect_cell(&plan, c, |spec| {
            let r = runner.run(spec);
            pb.inc(1);
            r
        })
    });
    pb.finish_and_clear();
    let map = PushMap {
        launch_file: launch_name(&args.launch_file),
        commit: commit(),
        mass_kg: mass,
        bracket_max: plan.max_dv,
        resolution: plan.resolution,
        phases: plan.phases.clone(),
        jobs,
        wall_s: t0.elapsed().as_secs_f64(),
        cells: results,
    };
    print!("{}", super::table::markdown(&map));
    if let Some(p) = &args.json {
        let j = serde_json::to_string_pretty(&map)?;
        std::fs::write(p, j + "\n").with_context(|| format!("{}", p.display()))?;
        eprintln!("push-map: JSON written to {}", p.display());
    }
    if let Some(p) = &args.png {
        super::heatmap::draw(&map, p)?;
        eprintln!("push-map: heat map written to {}", p.display());
    }
    let all_failed = map.cells.iter().all(|c| c.trials.is_empty());
    Ok(ExitCode::from(if all_failed {
        capstep_interfaces::exit::BAD_INPUT
    } else {
        capstep_interfaces::exit::OK
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        a: PushMapArgs,
    }

    fn plan(args: &[&str]) -> anyhow::Result<Plan> {
        let cli = Cli::try_parse_from(std::iter::once("x").chain(args.iter().copied()))?;
        Plan::from_args(&cli.a)
    }

    #[test]
    fn full_and_quick_plans() {
        let p = plan(&[]).unwrap();
        assert_eq!(p.cells().len(), 2 * 8 * 5);
        assert_eq!(Bisection::trials(p.max_dv, p.resolution), 6);
        let q = plan(&["--quick"]).unwrap();
        assert_eq!(q.cells().len(), 2 * 8 * 2);
        assert_eq!(Bisection::trials(q.max_dv, q.resolution), 4);
        let one = plan(&[
            "--gaits",
            "spot",
            "--directions",
            "left,right",
            "--phases",
            "0.5",
        ])
        .unwrap();
        let c = one.cells();
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].0.v, c[0].1.deg, c[0].2), ([0.0; 3], 90.0, 0.5));
        assert_eq!(c[1].1.deg, 270.0);
    }

    #[test]
    fn bad_flags_are_errors() {
        assert!(plan(&["--phases", "1.0"]).is_err());
        assert!(plan(&["--phases", "-0.1"]).is_err());
        assert!(plan(&["--directions", "up"]).is_err());
        assert!(plan(&["--gaits", "run"]).is_err());
        assert!(plan(&["--resolution", "0"]).is_err());
        assert!(plan(&["--max-dv", "nan"]).is_err());
    }

    #[test]
    fn a_cell_bisects_to_the_survived_limit() {
        let p = plan(&["--gaits", "spot", "--directions", "left", "--phases", "0.3"]).unwrap();
        let mut tried = Vec::new();
        // A robot that survives Δv ≤ 0.31 m/s; 4 steps to recover near the limit.
        let cell = bisect_cell(&p, p.cells()[0], |s| {
            tried.push(s.dv);
            if s.dv > 0.9 {
                bail!("run failed");
            }
            Ok(TrialOutcome {
                dv: s.dv,
                fell: s.dv > 0.31,
                push_at: Some(3.3),
                momentum_change: None,
                recovered: s.dv <= 0.31,
                steps_to_recover: Some(if s.dv > 0.29 { 4 } else { 1 }),
                wall_s: 1.0,
                sim_s: 8.0,
            })
        });
        assert_eq!(tried.len(), 6);
        // 0.64 falls, 0.32 falls, 0.16, 0.24, 0.28, 0.30 survive.
        assert!((cell.max_dv - 0.30).abs() < 1e-12, "{cell:?}");
        assert_eq!(cell.steps_to_recover, Some(4));
        assert!(cell.recovered && !cell.capped);
        assert_eq!(cell.errors, 0);
        // A failing run counts as not survived.
        let p2 = plan(&[
            "--gaits",
            "spot",
            "--directions",
            "left",
            "--phases",
            "0.3",
            "--max-dv",
            "2.0",
            "--resolution",
            "1.0",
        ])
        .unwrap();
        let cell = bisect_cell(&p2, p2.cells()[0], |_| bail!("no bus"));
        assert_eq!((cell.max_dv, cell.errors, cell.capped), (0.0, 1, false));
    }
}

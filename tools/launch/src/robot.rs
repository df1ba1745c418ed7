//! `capstep launch --robot URDF`: the launch file's processes retargeted to
//! another robot.
//!
//! The launch file's parameters are the builtin robot's. The robot's own
//! figures come from its description ([`Profile`]): the simulator's `urdf`,
//! balance `C`, `zmp_x`, `zmp_y`, `step_x` and motion `com_height`. The other
//! dimensional keys are scaled by dynamic similarity with the standing CoM
//! heights' ratio λ = h / h₀ and the masses' ratio μ: lengths × λ, times and
//! speeds × √λ, rates × 1/√λ, forces × μ, servo gains × μ λ (kp) and μ λ^1.5
//! (kd). The control rate stays, and so do the estimator's `velocity_window`
//! (cycles) and ξ (per 10 ms, eq. 25): scaling them to the robot's time was
//! measured and not kept (BENCHMARKS.md, "Other robots"). The estimator,
//! motion and logger get `--robot URDF`; with a robot config, they also get
//! `--robot-config F` and the simulator its `robot_config`, so that every
//! process loads the same robot.

use std::path::Path;

use capstep_model::robot::profile::Profile;
use capstep_model::robot::{Robot, RobotConfig};
use serde_json::{json, Value};

use crate::config::LaunchConfig;

/// How a key follows the robot.
#[derive(Debug, Clone, Copy)]
enum Rule {
    /// From the robot's profile.
    Derived(fn(&Profile) -> Value),
    Length,
    /// Times and speeds (× √λ).
    Time,
    /// Rates (× 1/√λ).
    Rate,
    Force,
    /// kp: torque per radian (× μ λ).
    Stiffness,
    /// kd: torque per rad/s (× μ λ^1.5).
    Damping,
}

use Rule::*;

/// Every key that follows the robot, by process.
const RULES: &[(&str, &str, Rule)] = &[
    ("simulator", "kp", Stiffness),
    ("simulator", "kd", Damping),
    ("estimator", "touch_height", Length),
    ("estimator", "lift_height", Length),
    ("estimator", "lower_margin", Length),
    ("estimator", "contact_force", Force),
    ("estimator", "max_gap", Time),
    ("estimator", "accel_time", Time),
    ("estimator", "lip_position_std", Length),
    ("balance", "C", Derived(|p| json!(p.c))),
    ("balance", "zmp_x", Derived(|p| json!(p.zmp_x))),
    ("balance", "zmp_y", Derived(|p| json!(p.zmp_y))),
    ("balance", "step_x", Derived(|p| json!(p.step_x))),
    ("balance", "alpha", Length),
    ("balance", "delta", Length),
    ("balance", "omega", Length),
    ("balance", "step_y", Length),
    ("balance", "zmp_y_inhibit", Length),
    ("balance", "cp_margin", Length),
    ("balance", "vx_max", Time),
    ("balance", "vy_max", Time),
    ("balance", "vtheta_max", Rate),
    ("balance", "t_min", Time),
    ("balance", "t_max", Time),
    (
        "motion",
        "com_height",
        Derived(|p| json!(p.reference_height)),
    ),
    ("motion", "step_height", Length),
    ("motion", "touchdown_speed", Time),
    ("motion", "contact_force", Force),
    ("motion", "min_contact_phase", Time),
    ("motion", "fallback_step_time", Time),
];

/// The processes that take `--robot URDF`.
const TAKE_ROBOT: [&str; 3] = ["estimator", "motion", "logger"];
/// The processes that also take `--robot-config F` (the logger attaches it
/// to the log beside the URDF, for replay).
const TAKE_CONFIG: [&str; 3] = ["estimator", "motion", "logger"];

/// Retargets `cfg` (written for the builtin robot) to the robot of `urdf`.
pub fn retarget(
    cfg: &mut LaunchConfig,
    urdf: &Path,
    robot_config: Option<&Path>,
) -> anyhow::Result<Profile> {
    let rc = match robot_config {
        Some(p) => RobotConfig::load(p).map_err(|e| anyhow::anyhow!("--robot-config: {e}"))?,
        None => RobotConfig::default(),
    };
    let robot =
        Robot::from_urdf_file_with(urdf, &rc).map_err(|e| anyhow::anyhow!("--robot: {e}"))?;
    let to = Profile::of(&robot);
    let from = Profile::of(&Robot::builtin());
    let lambda = to.com_height / from.com_height;
    let mu = to.mass / from.mass;
    let factor = |r: Rule| match r {
        Length => lambda,
        Time => lambda.sqrt(),
        Rate => 1.0 / lambda.sqrt(),
        Force => mu,
        Stiffness => mu * lambda,
        Damping => mu * lambda.powf(1.5),
        Derived(_) => 1.0,
    };
    let absolute = |p: &Path| {
        std::fs::canonicalize(p)
            .unwrap_or_else(|_| p.to_owned())
            .display()
            .to_string()
    };
    let path = absolute(urdf);
    let config_path = robot_config.map(absolute);
    for p in cfg.processes.iter_mut() {
        let params = p.params.get_or_insert_with(|| json!({}));
        let Some(table) = params.as_object_mut() else {
            continue;
        };
        if p.name == "simulator" {
            table.insert("urdf".into(), json!(path));
            if let Some(c) = &config_path {
                table.insert("robot_config".into(), json!(c));
            }
        }
        for (_, key, rule) in RULES.iter().filter(|(n, _, _)| *n == p.name) {
            match rule {
                Derived(f) => {
                    table.insert((*key).into(), f(&to));
                }
                r => {
                    if let Some(v) = table.get_mut(*key) {
                        *v = scaled(v, factor(*r));
                    }
                }
            }
        }
        // A process with its own `program` keeps its command line.
        if p.program.is_none() && TAKE_ROBOT.contains(&p.name.as_str()) {
            p.args.extend(["--robot".to_owned(), path.clone()]);
            if let (Some(c), true) = (&config_path, TAKE_CONFIG.contains(&p.name.as_str())) {
                p.args.extend(["--robot-config".to_owned(), c.clone()]);
            }
        }
    }
    Ok(to)
}

/// A number or an array of numbers times `f`.
fn scaled(v: &Value, f: f64) -> Value {
    match v {
        Value::Number(n) => n.as_f64().map_or(v.clone(), |x| json!(x * f)),
        Value::Array(a) => Value::Array(a.iter().map(|x| scaled(x, f)).collect()),
        _ => v.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_robot_retargets_to_itself() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml"))
                .unwrap();
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
        let mut cfg = LaunchConfig::parse("launch.toml", dir, &text).unwrap();
        let before = cfg.clone();
        let urdf = dir.join("model/robot.urdf");
        retarget(&mut cfg, &urdf, None).unwrap();
        let get = |c: &LaunchConfig, n: &str, k: &str| {
            c.processes
                .iter()
                .find(|p| p.name == n)
                .unwrap()
                .params
                .as_ref()
                .unwrap()[k]
                .clone()
        };
        // Scaled keys keep their values (λ = μ = 1); derived ones are the
        // profile's, which the shipped values round.
        assert_eq!(
            get(&cfg, "simulator", "kp"),
            get(&before, "simulator", "kp")
        );
        assert_eq!(
            get(&cfg, "balance", "alpha"),
            get(&before, "balance", "alpha")
        );
        let c = get(&cfg, "balance", "C").as_f64().unwrap();
        assert!((c - get(&before, "balance", "C").as_f64().unwrap()).abs() < 1e-4);
        assert!(get(&cfg, "simulator", "urdf")
            .as_str()
            .unwrap()
            .ends_with("robot.urdf"));
        let motion = cfg.processes.iter().find(|p| p.name == "motion").unwrap();
        assert_eq!(motion.args[0], "--robot");
    }

    #[test]
    fn a_robot_config_reaches_every_process_that_loads_the_robot() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
        let text = std::fs::read_to_string(dir.join("launch.toml")).unwrap();
        let mut cfg = LaunchConfig::parse("launch.toml", dir, &text).unwrap();
        let tmp = std::env::temp_dir().join(format!("capstep-rc-{}.toml", std::process::id()));
        std::fs::write(
            &tmp,
            "[foot]\nsize = [0.2, 0.1, 0.03]\ncentre = [0.02, 0.0, -0.035]\n",
        )
        .unwrap();
        retarget(&mut cfg, &dir.join("model/robot.urdf"), Some(&tmp)).unwrap();
        let want = std::fs::canonicalize(&tmp).unwrap().display().to_string();
        let _ = std::fs::remove_file(&tmp);
        for p in &cfg.processes {
            let args = &p.args;
            let at = args.iter().position(|a| a == "--robot-config");
            match p.name.as_str() {
                "estimator" | "motion" | "logger" => {
                    assert_eq!(
                        at.map(|i| &args[i + 1]),
                        Some(&want),
                        "{}: {args:?}",
                        p.name
                    )
                }
                "simulator" => {
                    let params = p.params.as_ref().unwrap();
                    assert_eq!(params["robot_config"], json!(want));
                }
                _ => assert_eq!(at, None, "{}", p.name),
            }
        }
    }

    #[test]
    fn lengths_times_and_gains_scale_with_the_robot() {
        assert_eq!(scaled(&json!([0.06, 0.3]), 2.0), json!([0.12, 0.6]));
        assert_eq!(scaled(&json!("capstep"), 2.0), json!("capstep"));
    }
}

//! `capstep experiment push-map` through the real processes: a 1-cell,
//! 2-trial map (walking on the spot, pushed right at 50 % of the step,
//! bisection on [0, 0.4] m/s to 0.1 m/s), each trial a real lockstep run of
//! `capstep launch` with the repository's launch file.

use std::process::Command;

use capstep_experiment::trial::{DURATION, MARGIN, SETTLE};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_capstep");
const LAUNCH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch.toml");
/// Total mass of model/robot.urdf, kg.
const MASS: f64 = 13.5;

#[test]
fn a_one_cell_push_map_bisects_real_runs() {
    let json = std::env::temp_dir().join(format!("capstep-push-map-{}.json", std::process::id()));
    let out = Command::new(EXE)
        .args([
            "experiment",
            "push-map",
            LAUNCH,
            "--gaits",
            "spot",
            "--directions",
            "right",
            "--phases",
            "0.5",
            "--max-dv",
            "0.4",
            "--resolution",
            "0.1",
            "--jobs",
            "1",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let map: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let _ = std::fs::remove_file(&json);
    let cells = map["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 1);
    let cell = &cells[0];
    assert_eq!(cell["errors"], 0);
    let trials = cell["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 2, "0.4 / 2² = 0.1");
    let dv = |t: &Value| t["dv"].as_f64().unwrap();
    let survived = |t: &Value| t["push_at"].is_f64() && t["fell"] == false;
    // Bisection: 0.2 first, then 0.3 if it survived, else 0.1.
    assert!((dv(&trials[0]) - 0.2).abs() < 1e-12);
    let second = if survived(&trials[0]) { 0.3 } else { 0.1 };
    assert!((dv(&trials[1]) - second).abs() < 1e-12, "{trials:?}");
    // The result is the largest Δv survived (0 if none).
    let best = trials
        .iter()
        .filter(|t| survived(t))
        .map(dv)
        .fold(0.0, f64::max);
    assert!((cell["max_dv"].as_f64().unwrap() - best).abs() < 1e-12);
    assert!(
        trials
            .iter()
            .any(|t| t["recovered"] == true || t["fell"] == true),
        "a 0.1-0.3 m/s push is either recovered or a fall: {trials:?}"
    );
    for t in trials {
        // Applied after the settle, at the phase of a step (< 1 s later),
        // as a momentum change m · Δv (within 1 %) to the robot's right: −y
        // turned by the heading the robot has reached (within 0.3 rad).
        let at = t["push_at"].as_f64().unwrap();
        assert!((SETTLE..SETTLE + 1.0).contains(&at), "push at {at}");
        // The run ends at its outcome: a recovery (two good steps, then
        // MARGIN s more) or a fall come before the duration.
        let sim = t["sim_s"].as_f64().unwrap();
        if t["recovered"] == true {
            assert!(sim > at + MARGIN && sim < DURATION, "{t}");
        } else if t["fell"] == true {
            assert!(sim > at && sim < DURATION, "{t}");
        }
        let p: Vec<f64> = t["momentum_change"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let j = MASS * dv(t);
        let off_right = p[0].atan2(-p[1]);
        assert!(
            (p[0].hypot(p[1]) - j).abs() < 0.01 * j && off_right.abs() < 0.3,
            "{p:?} vs {j}"
        );
    }
    // The printed tables carry this run's result: the map's row and the
    // comparison with the references, min–max over the one phase.
    let max_dv = cell["max_dv"].as_f64().unwrap();
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| right (270°) |"))
        .unwrap_or_else(|| panic!("no map row: {stdout}"));
    assert!(
        row.ends_with(&format!("| {max_dv:.2} |")),
        "{row} vs {max_dv}"
    );
    let reference_row = format!("| right = outward | 0.22 | 0.60 | {max_dv:.2}–{max_dv:.2} |");
    assert!(stdout.contains(&reference_row), "{reference_row}: {stdout}");
}

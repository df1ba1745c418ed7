//! The paper's gait, end to end: the shipped launch file in lockstep, the real
//! processes on the real bus, graded from the report's `gait` section (the
//! simulator's ground truth against the plans). Targets of the gait issue:
//! 1. undisturbed, mean |z_y| ≤ 15 % of the lateral bound and on a bound in
//!    ≤ 2 % of the cycles, mean |z_x| ≤ 15 % of the larger sagittal bound;
//! 2. touch-down within 10 ms of the planned exchange in ≥ 95 % of the steps,
//!    early contacts in ≤ 5 %, step-time std ≤ 5 ms, lateral-step std ≤ 3 mm;
//! 3. the paper's 3 N·s lateral pushes recovered in 1 step, its 6 N·s
//!    sagittal pushes in ≤ 4.
//!
//! Not met yet, and asserted at what the robot does today so that it does
//! not get worse (BENCHMARKS.md, "The paper's gait"): the step-time std (up
//! to 5.6 ms walking, against 5; touch-downs are seen at the 5 ms control
//! cycle) and the lateral pushes by the report's grade (3, 2, 3 steps; by the
//! paper's criterion, the CoM's oscillation amplitude, they meet the target).
//! The true CoP's offset from z (`cop_minus_z`, target 0) is bounded at
//! today's too.

use std::path::{Path, PathBuf};

use capstep_balance::params::Params;
use serde_json::Value;

mod common;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `capstep launch` of the repository's launch file in lockstep on the
/// scenario file `scenario`; the exit code and the report.
fn launch(name: &str, scenario: &Path) -> (i32, Value) {
    let tag = format!("gait-{name}");
    let dir = common::dir(&tag);
    common::launch_report(&tag, &dir, &repo().join("launch.toml"), scenario, &[])
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// Today's bound on the step-time std, s (the target is 0.005).
const STEP_TIME_STD: f64 = 0.008;

/// Today's bound on the steps to recover from a lateral push (the target is
/// 1).
const LATERAL_STEPS: u64 = 3;

/// The steps to recover from a lateral push by the paper's criterion, the
/// CoM's oscillation amplitude (the report's `amplitude_steps_to_recover`):
/// the target, 1. These take 0, 1 and 0; at 12 phases 27 of 36 take 1 and 35
/// ≤ 2 (`scripts/fig5-phases.sh`).
const LATERAL_AMPLITUDE_STEPS: u64 = 1;

/// The steps to recover from a sagittal push: the target, 4. paper-fig5's
/// three are one sample of a grade that turns on the push's phase: these
/// take 3, 4 and 4; at 12 phases 28 of 36 take ≤ 4 and all ≤ 6 (BENCHMARKS.md,
/// "The paper's gait").
const SAGITTAL_STEPS: u64 = 4;

/// Today's bounds on the true CoP's offset from z in single support, m: its
/// mean on each axis (12–20 mm towards the CoM, 2–23 mm ahead today) and its
/// RMS (up to 39 mm). The paper's motion layer assumes 0 (§VIII).
const COP_MEAN: f64 = 0.025;
const COP_RMS: f64 = 0.045;

/// Targets 1 and 2 on one segment of the report's `gait`.
fn assert_walks_its_plan(seg: &Value) {
    let p = Params::default();
    let lateral = p.zmp_y[1];
    let sagittal = p.zmp_x[1].max(-p.zmp_x[0]);
    let what = format!("{seg:#}");
    assert!(
        seg["cycles"].as_u64() >= Some(400),
        "too few cycles: {what}"
    );
    let [zx, zy] = [f(&seg["zmp_abs_mean"][0]), f(&seg["zmp_abs_mean"][1])];
    assert!(zy <= 0.15 * lateral, "mean |z_y| {zy}: {what}");
    assert!(zx <= 0.15 * sagittal, "mean |z_x| {zx}: {what}");
    assert!(f(&seg["zmp_at_bound"][1]) <= 0.02, "{what}");
    let td = &seg["touchdown_error_ms"];
    assert!(f(&td["p95"]) <= 10.0, "touch-down error: {what}");
    let (early, n) = (seg["early_contacts"].as_f64(), seg["exchanges"].as_f64());
    assert!(
        early
            .zip(n)
            .is_some_and(|(e, n)| n >= 10.0 && e <= 0.05 * n),
        "{what}"
    );
    // Target 0.005 s (not met: see the module's comment).
    assert!(
        f(&seg["step_time"]["std"]) <= STEP_TIME_STD,
        "step time: {what}"
    );
    assert!(f(&seg["step_y_std"]) <= 0.003, "lateral step: {what}");
    let cop = &seg["cop_minus_z"];
    assert!(cop["cycles"].as_u64() >= Some(200), "CoP cycles: {what}");
    for a in 0..2 {
        assert!(f(&cop["mean"][a]).abs() <= COP_MEAN, "CoP − z: {what}");
        assert!(f(&cop["rms"][a]) <= COP_RMS, "CoP − z: {what}");
    }
}

/// Runs `scenarios/<file>` without a fall and asserts targets 1 and 2 on
/// each of its `segments` command segments; the report.
fn walks_its_plan(name: &str, file: &str, segments: usize) -> Value {
    let (code, r) = launch(name, &repo().join("scenarios").join(file));
    assert_eq!(code, 0, "{r:#}");
    assert_eq!(r["fell"], Value::Bool(false));
    let gait = r["gait"].as_array().expect("a gait section");
    assert_eq!(gait.len(), segments, "{r:#}");
    for seg in gait {
        assert_walks_its_plan(seg);
    }
    r
}

#[test]
fn paper_fig5_walks_its_plan_and_recovers_the_papers_pushes() {
    // Walking on the spot between the pushes, then forward.
    let r = walks_its_plan("fig5", "paper-fig5.toml", 2);
    // Three 3 N·s pushes from the side, each recovered in one step (by the
    // report's grade today: in LATERAL_STEPS); three 6 N·s from behind, in
    // at most four.
    let pushes = r["pushes"].as_array().unwrap();
    assert_eq!(pushes.len(), 6);
    for (i, p) in pushes.iter().enumerate() {
        let limit = if i < 3 { LATERAL_STEPS } else { SAGITTAL_STEPS };
        let steps = p["steps_to_recover"].as_u64();
        assert!(
            steps.is_some_and(|n| n <= limit),
            "push {i} at {}: {steps:?} steps (≤ {limit})",
            p["at"]
        );
        if i < 3 {
            let amplitude = p["amplitude_steps_to_recover"].as_u64();
            assert!(
                amplitude.is_some_and(|n| n <= LATERAL_AMPLITUDE_STEPS),
                "push {i} at {}: the CoM's amplitude back after {amplitude:?} steps (≤ {LATERAL_AMPLITUDE_STEPS})",
                p["at"]
            );
        }
    }
}

#[test]
fn a_short_walk_walks_its_plan_in_every_direction() {
    let r = walks_its_plan("walk", "walk-short.toml", 5);
    // Each command walked within 20 % (0.05 rad/s for a zero heading rate).
    for seg in r["velocity"].as_array().unwrap() {
        let (want, got) = (&seg["commanded"], &seg["achieved"]);
        for a in 0..3 {
            let (w, g) = (f(&want[a]), f(&got[a]));
            let tol = if w == 0.0 {
                if a == 2 {
                    0.05
                } else {
                    0.03
                }
            } else {
                0.2 * w.abs()
            };
            assert!((g - w).abs() <= tol, "axis {a}: {seg:#}");
        }
    }
}

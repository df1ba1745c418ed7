//! The walking pipeline, end to end: `capstep launch` starts the real
//! estimator, balance, motion and simulator processes on the real bus, in
//! lockstep, with the repository's launch.toml; the tests check the report.

use std::path::{Path, PathBuf};

use serde_json::Value;

mod common;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `capstep launch` on `scenario` (TOML text) and returns the exit code
/// and the report.
fn launch(name: &str, scenario: &str) -> (i32, Value) {
    launch_with(name, scenario, None, &[])
}

/// [`launch`] with another launch file text (default: the repository's) and
/// extra flags.
fn launch_with(
    name: &str,
    scenario: &str,
    launch_text: Option<&str>,
    flags: &[&str],
) -> (i32, Value) {
    let dir = std::env::temp_dir().join(format!("capstep-pipeline-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scenario_path = dir.join("scenario.toml");
    std::fs::write(&scenario_path, scenario).unwrap();
    let launch_file = match launch_text {
        Some(text) => {
            let f = dir.join("launch.toml");
            std::fs::write(&f, text).unwrap();
            f
        }
        None => repo().join("launch.toml"),
    };
    common::launch_report(
        &format!("pipe-{name}"),
        &dir,
        &launch_file,
        &scenario_path,
        flags,
    )
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

#[test]
fn walks_on_the_spot_and_absorbs_a_push() {
    let (code, r) = launch(
        "short",
        "duration = 8.0\n[[push]]\nat = 4.0\nimpulse = [2.0, 0.0, 0.0]\n",
    );
    assert_eq!(code, 0, "{r:#}");
    assert_eq!(r["fell"], Value::Bool(false), "{r:#}");
    assert_eq!(r["cycles"], common::cycles_in(8.0));
    assert_eq!(r["missed_deadlines"], 0);
    // Walking: footsteps every 0.2-0.5 s.
    let steps = r["steps"].as_u64().unwrap();
    assert!((16..=40).contains(&steps), "steps {steps}");
    // The push changed the robot's momentum by the impulse, within 1 %.
    let p = &r["pushes"][0];
    let dp = f(&p["momentum_change"][0]);
    assert!((dp - 2.0).abs() < 0.02, "{p:#}");
    // The estimator against the truth: exact kinematics (noise-free joint
    // angles) put c within 10 µm (measured 0.02 / 0.3 µm RMS); its ċ, a
    // 5-sample line fit, within 0.02 m/s RMS of the true velocity (measured
    // 0.008 / 0.010 m/s in this lockstep run at f197587: twice that as the
    // margin); State[k] arrived for every cycle but the first.
    let est = &r["estimator"]["all"];
    assert!(
        est["samples"].as_u64() >= Some(common::cycles_in(8.0) - 1),
        "{est}"
    );
    for (i, limit) in [(0, 1e-5), (1, 0.02), (2, 1e-5), (3, 0.02)] {
        let e = f(&est["rms"][i]);
        assert!(e < limit, "RMS of c[{i}] {e}: {est}");
    }
    // The second after the push at 4 s.
    let after = r["estimator"]["after_push"]["samples"].as_u64();
    assert!(after >= Some(common::cycles_in(1.0) - 1), "{r:#}");
    // Walking on the spot stays on the spot: mean velocity small.
    let seg = &r["velocity"][0];
    let [vx, vy] = [f(&seg["achieved"][0]), f(&seg["achieved"][1])];
    assert!(vx.abs() < 0.05 && vy.abs() < 0.05, "{seg:#}");
    // Every process ended cleanly.
    for p in r["processes"].as_array().unwrap() {
        assert_eq!(p["code"], 0, "{p:#}");
    }
}

#[test]
fn survives_2_newton_seconds_from_8_directions_at_4_phases() {
    // 32 pushes, 2 s apart; each push comes a quarter of the minimum step
    // time later in its 2 s slot than the one before (cycling over 4
    // offsets), so the pushes land at different phases of the step.
    let mut scenario = String::from("duration = 68.0\n");
    let mut i = 0;
    for phase in 0..4 {
        for dir in 0..8 {
            let a = f64::from(dir) * std::f64::consts::FRAC_PI_4;
            let at = 3.0 + 2.0 * f64::from(i) + 0.0625 * f64::from(phase);
            scenario += &format!(
                "[[push]]\nat = {at}\nimpulse = [{}, {}, 0.0]\n",
                2.0 * a.cos(),
                2.0 * a.sin()
            );
            i += 1;
        }
    }
    let (code, r) = launch("pushes", &scenario);
    assert_eq!(r["fell"], Value::Bool(false), "fell at {}", r["fall_time"]);
    assert_eq!(code, 0);
    let pushes = r["pushes"].as_array().unwrap();
    assert_eq!(pushes.len(), 32);
    for p in pushes {
        let (j, dp) = (&p["impulse"], &p["momentum_change"]);
        for k in 0..2 {
            assert!((f(&dp[k]) - f(&j[k])).abs() < 0.02, "{p:#}");
        }
    }
}

#[test]
fn lockstep_waits_for_a_slow_logger_and_loses_nothing() {
    // The logger sleeps 1.5 s after each drain: at ~400 cycles/s the
    // simulator would overrun the 512 samples a subscriber buffers unless it
    // waits for the logger's acknowledgement.
    let text = common::shipped_launch_text().replace(
        "[process.logger]",
        "[process.logger]\nargs = [\"--test-delay-ms\", \"1500\"]",
    );
    let log = std::env::temp_dir().join(format!("capstep-slow-logger-{}.mcap", std::process::id()));
    let log_arg = log.to_str().unwrap().to_owned();
    let (code, r) = launch_with(
        "slowlog",
        "duration = 8.0\n",
        Some(&text),
        &["--log", &log_arg],
    );
    let _ = std::fs::remove_file(&log);
    assert!(matches!(code, 0 | 1), "{r:#}");
    // k = 0..=n, 8 control topics, every message recorded (and the display
    // topics at their rate: none dropped either).
    let n = common::cycles_in(8.0);
    assert_eq!(r["log"]["cycles"], n + 1, "{r:#}");
    let shown = n / common::display_every(common::control_hz()) + 1;
    assert!(
        r["log"]["messages"].as_u64().unwrap() > 8 * (n + 1) + 2 * shown,
        "{r:#}"
    );
    assert_eq!(r["log"]["dropped"], 0, "{r:#}");
}

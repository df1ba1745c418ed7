//! `capstep node logger` on a real lockstep run of the pipeline: every cycle
//! of every topic is in the file (per-topic counts = cycles, no gaps), and an
//! independent reader, the Python `mcap` package, decodes every message by
//! its schema and finds the same counts, the zstd chunks, the metadata and
//! the Foxglove schemas.

mod common;

use std::process::Command;

use common::{dir, run_pipeline};
use serde_json::Value;

const CYCLE_TOPICS: [&str; 8] = [
    "/sensors",
    "/command",
    "/push",
    "/state",
    "/step_plan",
    "/joint_targets",
    "/motion_state",
    "/ground_truth",
];

/// `python3` with the `mcap` package (installed from PyPI when missing), or
/// `None` when there is no python3 at all.
fn python_with_mcap() -> Option<&'static str> {
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!(
            "\n*** SKIPPED: python3 is not installed, so the independent MCAP reader \
             (Python `mcap`) cannot check the log. Install python3 to run this test. ***\n"
        );
        return None;
    }
    let has = || {
        Command::new("python3")
            .args(["-c", "import mcap.reader"])
            .status()
            .is_ok_and(|s| s.success())
    };
    if !has() {
        let st = Command::new("python3")
            .args(["-m", "pip", "install", "--quiet", "mcap==1.6.0"])
            .status()
            .expect("run pip");
        assert!(
            st.success() && has(),
            "cannot install the Python mcap package"
        );
    }
    Some("python3")
}

#[test]
fn a_lockstep_run_logs_every_cycle_and_python_mcap_decodes_it() {
    let d = dir("python");
    let log = d.join("run.mcap");
    let counts = run_pipeline("py", &log, "2");
    // 2 s at 100 Hz: cycles k = 0..=200 are published.
    assert_eq!(counts["cycles"], 201, "{counts}");
    assert_eq!(counts["dropped"], 0, "{counts}");
    assert_eq!(counts["nonfinite"], 0, "{counts}");
    for t in CYCLE_TOPICS.iter().chain(&["/tf", "/markers"]) {
        assert_eq!(counts["topics"][t], 201, "{t}: {counts}");
    }
    assert_eq!(counts["topics"]["/cmd_request"], 0);

    let Some(py) = python_with_mcap() else { return };
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_log.py");
    let out = Command::new(py).arg(script).arg(&log).output().unwrap();
    assert!(
        out.status.success(),
        "python reader failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    for t in CYCLE_TOPICS.iter().chain(&["/tf", "/markers"]) {
        assert_eq!(r["counts"][t], 201, "{t}: {r}");
        assert_eq!(r["statistics"]["channels"][t], 201, "{t}");
    }
    for t in CYCLE_TOPICS {
        assert_eq!(r["first_k"][t], 0, "{t} starts at cycle 0");
    }
    assert_eq!(r["statistics"]["messages"], 201 * 10);
    assert_eq!(r["schemas"]["/sensors"], "capstep.Sensors");
    assert_eq!(r["schemas"]["/tf"], "foxglove.FrameTransforms");
    assert_eq!(r["schemas"]["/markers"], "foxglove.SceneUpdate");
    assert_eq!(r["compression"], serde_json::json!(["zstd"]));
    assert!(r["chunks"].as_u64().unwrap() >= 1);
    let m = &r["metadata"];
    assert_eq!(m["capstep"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["capstep"]["mode"], "lockstep");
    assert_eq!(m["capstep"]["control_hz"], "100");
    assert!(
        m["capstep"]["rapier3d"].as_str().unwrap().contains("0.36"),
        "{m}"
    );
    assert_eq!(m["capstep.params"]["balance"], common::BALANCE_PARAMS);
    assert_eq!(m["capstep.params"]["estimator"], "default");
    assert!(m["capstep.scenario"]["text"].as_str().is_some());
    assert_eq!(
        m["capstep.counts"]["/sensors"]
            .as_str()
            .map(|s| s.contains("\"messages\":201")),
        Some(true)
    );
    assert_eq!(r["attachments"], serde_json::json!(["robot.urdf"]));
}

#[test]
fn plot_draws_fig5_from_a_real_log_and_rejects_junk() {
    let d = dir("plot");
    let log = d.join("run.mcap");
    let counts = run_pipeline("plot", &log, "1");
    assert_eq!(counts["dropped"], 0);
    let png = d.join("fig5.png");
    let out = Command::new(common::EXE)
        .args(["plot", log.to_str().unwrap(), "-o", png.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 1 s at 100 Hz: 101 cycles, less those before the estimator's first
    // valid state.
    let cycles: u64 = stdout
        .split(" (")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!((95..=101).contains(&cycles), "{stdout}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // Width and height from the IHDR chunk: the default 1400 x 900.
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 1400);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 900);
    assert!(bytes.len() > 20_000, "{} bytes", bytes.len());
    // Not an MCAP file: a clear error, exit 2.
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, [0u8; 100]).unwrap();
    let out = Command::new(common::EXE)
        .args(["plot", junk.to_str().unwrap(), "-o", png.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not an MCAP file"));
}

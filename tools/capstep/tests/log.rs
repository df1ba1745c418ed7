//! `capstep node logger` on a real lockstep run of the pipeline: every cycle
//! of every topic is in the file (per-topic counts = cycles, no gaps; the
//! display topics at the display rate), and an independent reader, the
//! Python `mcap` package with its ROS 2 and protobuf decoders, decodes every
//! message by its schema and finds the same counts, the zstd chunks, the
//! metadata and the Foxglove schemas.

mod common;

use std::process::Command;

use common::{dir, run_pipeline, EXE};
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

/// `python3` with the `mcap` package and its decoders (installed from PyPI
/// when missing, pinned), or `None` when there is no python3 at all.
fn python_with_mcap() -> Option<&'static str> {
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!(
            "\n*** SKIPPED: python3 is not installed, so the independent MCAP reader \
             (Python `mcap`) cannot check the log. Install python3 to run this test. ***\n"
        );
        return None;
    }
    let req = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/clients/requirements.txt"
    );
    assert!(
        common::python_packages(
            "import mcap.reader, mcap_ros2.decoder, mcap_protobuf.decoder",
            req
        ),
        "cannot install the Python mcap package"
    );
    Some("python3")
}

/// The Python reader's summary of `log` (it validates every message against
/// its schema), or `None` without python3.
fn python_read(log: &std::path::Path) -> Option<Value> {
    let py = python_with_mcap()?;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_log.py");
    let out = Command::new(py).arg(script).arg(log).output().unwrap();
    assert!(
        out.status.success(),
        "python reader failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

#[test]
fn a_lockstep_run_logs_every_cycle_and_python_mcap_decodes_it() {
    let d = dir("python");
    let log = d.join("run.mcap");
    let counts = run_pipeline("py", &log, "2");
    // 2 s at 100 Hz: cycles k = 0..=200 are published; the display topics
    // have every n-th of them.
    let every = common::display_every(100.0);
    let shown = 200 / every + 1;
    assert_eq!(counts["cycles"], 201, "{counts}");
    assert_eq!(counts["dropped"], 0, "{counts}");
    assert_eq!(counts["nonfinite"], 0, "{counts}");
    for t in CYCLE_TOPICS {
        assert_eq!(counts["topics"][t], 201, "{t}: {counts}");
    }
    for t in ["/tf", "/markers"] {
        assert_eq!(counts["topics"][t], shown, "{t}: {counts}");
    }
    assert_eq!(counts["topics"]["/cmd_request"], 0);
    assert_eq!(counts["topics"]["/robot_description"], 1);

    let Some(r) = python_read(&log) else { return };
    // A clean run has no NaN or ±∞ (negative zeros are listed too).
    for (topic, list) in r["specials"].as_object().unwrap() {
        for e in list.as_array().unwrap() {
            assert_eq!(e[2], "8000000000000000", "{topic}: {e}");
        }
    }
    for t in CYCLE_TOPICS {
        assert_eq!(r["counts"][t], 201, "{t}: {r}");
        assert_eq!(r["statistics"]["channels"][t], 201, "{t}");
        assert_eq!(r["first_k"][t], 0, "{t} starts at cycle 0");
        assert_eq!(
            r["encodings"][t],
            serde_json::json!(["ros2msg", "cdr"]),
            "{t}"
        );
    }
    for t in ["/tf", "/markers"] {
        assert_eq!(r["counts"][t], shown, "{t}: {r}");
        assert_eq!(r["statistics"]["channels"][t], shown, "{t}");
        assert_eq!(
            r["encodings"][t],
            serde_json::json!(["protobuf", "protobuf"]),
            "{t}"
        );
    }
    // The cycle topics, the display topics and the URDF (this logger was
    // started by hand: no console lines).
    assert_eq!(r["statistics"]["messages"], 201 * 8 + 2 * shown + 1);
    assert_eq!(r["schemas"]["/sensors"], "capstep/msg/Sensors");
    assert_eq!(r["schemas"]["/tf"], "foxglove.FrameTransforms");
    assert_eq!(r["schemas"]["/markers"], "foxglove.SceneUpdate");
    assert_eq!(r["schemas"]["/robot_description"], "std_msgs/msg/String");
    assert_eq!(
        r["encodings"]["/log"],
        serde_json::json!(["protobuf", "protobuf"])
    );
    assert_eq!(r["compression"], serde_json::json!(["zstd"]));
    assert!(r["chunks"].as_u64().unwrap() >= 1);
    let m = &r["metadata"];
    assert_eq!(m["capstep"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["capstep"]["mode"], "lockstep");
    assert_eq!(m["capstep"]["control_hz"], "100");
    assert_eq!(m["capstep"]["display_hz"], "50");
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

/// The (cycle, field, bits) that `scenarios/sensor-faults.toml` puts into
/// Sensors: NaN, a NaN with a payload, ±∞ and -0.0 (see its comments).
fn injected() -> Vec<(u64, String, String)> {
    let legs = |name: &str| -> Vec<String> {
        ["left", "right"]
            .iter()
            .flat_map(|side| {
                capstep_interfaces::LegJoints::NAMES
                    .iter()
                    .map(move |j| format!("{name}.{side}.{j}"))
            })
            .collect()
    };
    let arr =
        |name: &str, n: usize| -> Vec<String> { (0..n).map(|i| format!("{name}[{i}]")).collect() };
    // The cycles of a fault `at` s lasting `n` cycles.
    let at = |t: f64, n: u64| common::cycles_in(t)..common::cycles_in(t) + n;
    let mut all = Vec::new();
    let mut add = |ks: std::ops::Range<u64>, fields: Vec<String>, bits: &str| {
        for k in ks {
            for f in &fields {
                all.push((k, f.clone(), bits.to_owned()));
            }
        }
    };
    add(at(1.0, 3), legs("q"), "7ff8000000000000");
    add(
        at(1.3, 2),
        [arr("imu_orientation", 4), arr("gyro", 3)].concat(),
        "fff8000000000001",
    );
    let every = [
        legs("q"),
        legs("qd"),
        arr("imu_orientation", 4),
        arr("gyro", 3),
        arr("accel", 3),
        arr("foot_force", 2),
        arr("foot_cop", 4),
    ]
    .concat();
    add(at(1.6, 2), every, "7ff0000000000000");
    add(
        at(1.9, 2),
        // The soles' load cells: forces and centres of pressure.
        [arr("accel", 3), arr("foot_force", 2), arr("foot_cop", 4)].concat(),
        "fff0000000000000",
    );
    add(at(2.2, 1), legs("qd"), "8000000000000000");
    all.sort();
    all
}

/// Part of issue 5 and issue 6 ("bad input") at once, on the real processes:
/// sensor faults publish NaN, a NaN payload, ±∞ and -0.0 in Sensors; the
/// layers hold their last valid output and the robot keeps walking; the
/// logger records every value bit-exactly (the independent Python reader
/// validates every message against its schema and finds exactly the bits
/// that were injected, and nowhere else); `replay --verify` re-runs every
/// layer on that log bit for bit.
#[test]
fn sensor_faults_are_logged_bit_exactly_held_by_the_layers_and_verified_by_replay() {
    let d = dir("faults");
    let log = d.join("faults.mcap");
    let r = d.join("r.json");
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let inst = format!("logtest-faults-{}", std::process::id());
    let out = Command::new(EXE)
        .arg("launch")
        .arg(repo.join("launch.toml"))
        .arg("--scenario")
        .arg(repo.join("scenarios/sensor-faults.toml"))
        .args(["--lockstep", "--instance", &inst, "--log"])
        .arg(&log)
        .arg("--report")
        .arg(&r)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let se = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(0),
        "the robot fell or a process failed:\n{se}"
    );
    let rep: Value = serde_json::from_str(&std::fs::read_to_string(&r).unwrap()).unwrap();
    assert_eq!(rep["fell"], false, "{rep}");
    assert_eq!(rep["outcome"], "completed", "{rep}");
    assert_eq!(rep["log"]["dropped"], 0, "{rep}");
    // Every layer kept running until the launcher stopped it.
    common::assert_layers_stopped_cleanly(&rep);
    // Each layer said it held (rate-limited warnings on stderr).
    assert!(se.contains("holding the last state"), "{se}");
    assert!(se.contains("NaN or infinite input"), "{se}");

    for layer in ["estimator", "balance", "motion"] {
        let v = Command::new(EXE)
            .args(["replay", log.to_str().unwrap(), "--verify", layer])
            .output()
            .unwrap();
        assert_eq!(
            v.status.code(),
            Some(0),
            "verify {layer}: {}{}",
            String::from_utf8_lossy(&v.stdout),
            String::from_utf8_lossy(&v.stderr)
        );
    }

    let Some(py) = python_read(&log) else { return };
    let sensors: Vec<(u64, String, String)> = py["specials"]["/sensors"]
        .as_array()
        .unwrap_or_else(|| panic!("no specials in /sensors: {}", py["specials"]))
        .iter()
        .map(|e| {
            (
                e[0].as_u64().unwrap(),
                e[1].as_str().unwrap().to_owned(),
                e[2].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    let want = injected();
    let mut got: Vec<_> = sensors
        .into_iter()
        .filter(|(k, _, bits)| bits != "8000000000000000" || *k == common::cycles_in(2.2))
        .collect();
    got.sort();
    assert_eq!(got, want);
    // No layer ever published a NaN or ±∞: the specials of every other
    // capstep topic are at most negative zeros.
    for (topic, list) in py["specials"].as_object().unwrap() {
        if topic == "/sensors" {
            continue;
        }
        for e in list.as_array().unwrap() {
            assert_eq!(e[2], "8000000000000000", "{topic}: {e}");
        }
    }
    // The logger counted the messages with non-finite values: 9 cycles of
    // Sensors; /tf left out the links of the displayed cycles among the 5
    // with bad joint angles.
    let counts = &py["metadata"]["capstep.counts"];
    let topic = |t: &str| -> Value { serde_json::from_str(counts[t].as_str().unwrap()).unwrap() };
    assert_eq!(topic("/sensors")["nonfinite"], 9, "{counts}");
    let every = common::display_every(common::control_hz());
    let mut bad_q: Vec<u64> = want
        .iter()
        .filter(|(_, f, bits)| f.starts_with("q.") && bits != "8000000000000000")
        .map(|(k, _, _)| *k)
        .collect();
    bad_q.dedup();
    assert_eq!(bad_q.len(), 5, "{bad_q:?}");
    let shown = bad_q.iter().filter(|k| *k % every == 0).count();
    assert_eq!(topic("/tf")["nonfinite"], shown, "{counts}");
    assert_eq!(topic("/state")["nonfinite"], 0, "{counts}");
    let _ = std::fs::remove_dir_all(&d);
}

/// The JSON log fixture, written by capstep main at b2ac1bb (jsonschema +
/// json, NaN and ±∞ as `<field>!` strings; its scenario is beside it).
const JSON_FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/json-log-b2ac1bb.mcap"
);

/// Logs written before the switch to ROS 2 CDR still work: `replay
/// --verify` reads every layer's inputs and outputs (it may find a layer
/// changed since, exit 1, but never fails to read: exit 2), `plot` draws
/// them, `replay` republishes them, and the Python reader finds the NaN
/// payload, ±∞ and -0.0 that the fixture's scenario injected.
#[test]
fn a_json_log_of_the_old_logger_still_replays_verifies_and_plots() {
    let d = dir("json-fixture");
    for layer in ["estimator", "balance", "motion"] {
        let v = Command::new(EXE)
            .args(["replay", JSON_FIXTURE, "--verify", layer])
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&v.stdout);
        assert!(
            matches!(v.status.code(), Some(0 | 1)),
            "verify {layer}: {out}{}",
            String::from_utf8_lossy(&v.stderr)
        );
        assert!(
            out.contains(&format!("{layer}: 51 cycles, 51 compared")),
            "{layer}: {out}"
        );
    }
    let png = d.join("fig5.png");
    let o = Command::new(EXE)
        .args(["plot", JSON_FIXTURE, "-o", png.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    let inst = format!("logtest-fixture-{}", std::process::id());
    let o = Command::new(EXE)
        .args(["replay", JSON_FIXTURE, "--speed", "0", "--linger", "0"])
        .args(["--topics", "sensors,state", "--instance", &inst])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert!(out.contains("replayed 102 messages"), "{out}");

    let Some(py) = python_read(std::path::Path::new(JSON_FIXTURE)) else {
        return;
    };
    let mut got: Vec<(u64, String)> = py["specials"]["/sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e[0].as_u64().unwrap(), e[2].as_str().unwrap().to_owned()))
        .collect();
    got.dedup();
    let want: Vec<(u64, String)> = [
        (20, "7ff8000000000000"),
        (24, "fff8000000000001"),
        (28, "7ff0000000000000"),
        (32, "fff0000000000000"),
        (36, "8000000000000000"),
    ]
    .iter()
    .map(|(k, b)| (*k, (*b).to_owned()))
    .collect();
    assert_eq!(got, want);
    let _ = std::fs::remove_dir_all(&d);
}

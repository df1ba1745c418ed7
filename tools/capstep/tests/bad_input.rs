//! Bad input through the real `capstep` binary (issue 6, "Bad input"):
//! launch and scenario files with unknown keys, wrong types, bad values
//! (rates ≤ 0, NaN, negative times and durations) or missing files exit 2
//! with file:line:key and start nothing; CLI values out of range are
//! rejected (non-finite numbers, pushes beyond 50 N·s: exit 2) or clamped
//! with a warning (velocities beyond the balance limits).
//!
//! Non-finite sensor values reaching the layers are in `tools/capstep/tests/log.rs`
//! (`sensor_faults_are_logged_bit_exactly_...`) and in each layer's tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const EXE: &str = env!("CARGO_BIN_EXE_capstep");

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("capstep-bad-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(d: &Path, args: &[&str]) -> Output {
    Command::new(EXE)
        .args(args)
        .current_dir(d)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A process that leaves a marker file if it ever starts.
fn marker(d: &Path) -> String {
    format!(
        "[process.marker]\nprogram = [\"sh\", \"-c\", \"touch '{}'; sleep 30\"]\n",
        d.join("started").display()
    )
}

/// Runs `capstep launch` on `launch_text` (written to `launch.toml`) with
/// `extra` flags; asserts exit 2, `want` (file:line: key 'k') in stderr, and
/// that nothing started.
fn rejected(d: &Path, launch_text: &str, extra: &[&str], want: &str) {
    let f = d.join("launch.toml");
    std::fs::write(&f, launch_text).unwrap();
    let inst = format!("bad-{}", std::process::id());
    let mut args = vec!["launch", f.to_str().unwrap(), "--instance", &inst];
    args.extend_from_slice(extra);
    let out = run(d, &args);
    let err = stderr(&out);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{launch_text}\n{extra:?}\n{err}"
    );
    assert!(err.contains(want), "want {want:?} in:\n{err}");
    assert!(
        !d.join("started").exists(),
        "a process started for:\n{launch_text}"
    );
    // Nothing of the instance is on the bus either.
    let i = capstep_interfaces::bus::InstanceName::new(&inst).unwrap();
    assert_eq!(capstep_interfaces::bus::nodes(&i).unwrap().len(), 0);
}

#[test]
fn bad_launch_files_exit_2_with_file_line_key_and_start_nothing() {
    let d = dir("launch");
    let m = marker(&d);
    let file = d.join("launch.toml").display().to_string();
    let cases = [
        (format!("{m}color = 3\n"), 3, "color"), // unknown key
        (format!("control_hz = \"fast\"\n{m}"), 1, "control_hz"), // wrong type
        (format!("control_hz = 0\n{m}"), 1, "control_hz"), // rate <= 0
        (format!("\nphysics_hz = nan\n{m}"), 2, "physics_hz"), // NaN rate
        (format!("duration = -3.0\n{m}"), 1, "duration"), // negative duration
        (format!("watchdog_cycles = 2.5\n{m}"), 1, "watchdog_cycles"), // not a count
        (format!("watchdog_cycles = 5000\n{m}"), 1, "watchdog_cycles"), // too many
        (
            format!("{m}[process.b]\nprogram = \"capstep-no-such-program\"\n"),
            4,
            "program",
        ),
        (format!("scenario = \"gone.toml\"\n{m}"), 1, "scenario"), // missing file
        (format!("log = \"no/such/dir/run.mcap\"\n{m}"), 1, "log"), // missing directory
        (
            format!("{m}[process.motion]\n[process.motion.params]\nxi = nan\n"),
            5,
            "xi",
        ),
    ];
    for (text, line, key) in cases {
        rejected(&d, &text, &[], &format!("{file}:{line}: key '{key}': "));
    }
    // The launch file itself missing.
    let out = run(&d, &["launch", "no-such-launch.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no-such-launch.toml"),
        "{}",
        stderr(&out)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_scenarios_exit_2_naming_the_scenario_file_line_and_key() {
    let d = dir("scenario");
    let m = marker(&d);
    let scn = d.join("s.toml");
    let cases = [
        ("duration = 5\nwind = 3\n", 2, "wind"),
        ("duration = \"long\"\n", 1, "duration"),
        ("duration = -5\n", 1, "duration"),
        ("duration = nan\n", 1, "duration"),
        (
            "duration = 5\n[[push]]\nat = -0.5\nimpulse = [0, 3, 0]\n",
            3,
            "at",
        ),
        (
            "duration = 5\n[[push]]\nat = nan\nimpulse = [0, 3, 0]\n",
            3,
            "at",
        ),
        (
            "duration = 5\n[[push]]\nat = 1\nimpulse = [0, nan, 0]\n",
            4,
            "impulse",
        ),
        (
            "duration = 5\n[[push]]\nat = 1\nimpulse = [inf, 0, 0]\n",
            4,
            "impulse",
        ),
        (
            "duration = 5\n[[velocity]]\nat = 1\nv = [0.1, nan, 0]\n",
            4,
            "v",
        ),
        (
            "duration = 5\n[[velocity]]\nat = 9\nv = [0.1, 0, 0]\n",
            3,
            "at",
        ),
        (
            "duration = 5\n[[sensor_fault]]\nat = 1\ncycles = -2\nvalue = nan\n",
            4,
            "cycles",
        ),
        (
            "duration = 5\n[[sensor_fault]]\nat = 1\ncycles = 2\nvalue = \"x\"\n",
            5,
            "value",
        ),
        (
            "duration = 5\n[[process_fault]]\nat = 1\nprocess = \"planner\"\nkind = \"kill\"\n",
            4,
            "process",
        ),
        (
            "duration = 5\n[[process_fault]]\nat = 1\nprocess = \"balance\"\nkind = \"pause\"\n",
            5,
            "kind",
        ),
        (
            "duration = 5\n[[process_fault]]\nat = 1\nprocess = \"balance\"\nkind = \"stall\"\nduration = -1\n",
            6,
            "duration",
        ),
        (
            "duration = 5\n[[process_fault]]\nat = 1\nprocess = \"logger\"\nkind = \"delay\"\nduration = 1\ndelay_ms = 5\n",
            5,
            "kind",
        ),
        (
            "duration = 5\n[[process_fault]]\nat = 1\nprocess = \"motion\"\nkind = \"kill\"\nwhen = 2\n",
            6,
            "when",
        ),
    ];
    let want = |line: usize, key: &str| format!("{}:{line}: key '{key}': ", scn.display());
    for (i, (text, line, key)) in cases.iter().enumerate() {
        std::fs::write(&scn, text).unwrap();
        // Named by the launch file, or by --scenario (alternating).
        if i % 2 == 0 {
            rejected(
                &d,
                &format!("scenario = \"s.toml\"\n{m}"),
                &[],
                &want(*line, key),
            );
        } else {
            rejected(
                &d,
                &m,
                &["--scenario", scn.to_str().unwrap()],
                &want(*line, key),
            );
        }
    }
    rejected(
        &d,
        &m,
        &["--scenario", "gone.toml"],
        "--scenario: no such file",
    );
    rejected(&d, &m, &["--duration=-1"], "--duration");
    rejected(
        &d,
        &m,
        &["--log", "no/such/dir/x.mcap"],
        "--log: no such directory",
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn cli_values_out_of_range_are_rejected_or_clamped_with_a_warning() {
    let d = dir("cli");
    let none = format!("bad-cli-{}", std::process::id());
    // Non-finite or malformed numbers: rejected before anything is sent.
    for (tool, flag, value, want) in [
        ("cmd", "--v", "nan,0,0", "not finite"),
        ("cmd", "--v", "0,inf,0", "not finite"),
        ("cmd", "--v", "0.1,0", "three"),
        ("push", "--impulse", "0,-inf,0", "not finite"),
        ("push", "--impulse", "0,1e999,0", "not finite"),
        ("push", "--impulse", "100,0,0", "beyond the largest push"),
        ("push", "--impulse", "0,30,-45", "beyond the largest push"),
    ] {
        let out = run(&d, &[tool, flag, value, "--instance", &none]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{tool} {value}: {err}");
        assert!(err.contains(want), "{tool} {value}: {err}");
        assert!(!err.contains("no running instance"), "sent anyway: {err}");
    }
    // A velocity beyond the limits is clamped, with a warning, and sent (to
    // an instance that does not run here: that is the exit-2 error).
    let out = run(&d, &["cmd", "--v", "5,0,-9", "--instance", &none]);
    let err = stderr(&out);
    assert!(
        err.contains("Vx = 5 m/s is beyond the balance limit vx_max"),
        "{err}"
    );
    assert!(err.contains("Vθ = -9 rad/s"), "{err}");
    assert!(err.contains("no running instance"), "{err}");
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&d);
}

/// `--foxglove` with an address that is not HOST:PORT is refused before
/// anything starts; one whose port is taken fails the logger at start-up
/// with the address in the message (exit 2), before the simulator runs.
#[test]
fn a_bad_or_busy_live_view_address_exits_2_and_says_why() {
    let d = dir("foxglove");
    let m = marker(&d);
    for addr in ["8765", "localhost:port", "host:70000", ":8765"] {
        rejected(
            &d,
            &m,
            &["--foxglove", addr],
            "--foxglove: expected HOST:PORT",
        );
    }
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let text = "[process.logger]\n[process.simulator]\n";
    let f = d.join("busy.toml");
    std::fs::write(&f, text).unwrap();
    let inst = format!("bad-busy-{}", std::process::id());
    let out = run(
        &d,
        &[
            "launch",
            f.to_str().unwrap(),
            "--lockstep",
            "--duration",
            "1",
            "--instance",
            &inst,
            "--foxglove",
            &addr,
        ],
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("--foxglove: cannot serve on {addr}")),
        "{err}"
    );
    drop(taken);
}

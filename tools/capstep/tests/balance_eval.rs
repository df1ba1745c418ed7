//! `capstep balance-eval` as a real process: JSON lines in, JSON lines out,
//! errors by line number, exit code 2 when a line failed.

use std::io::Write;
use std::process::{Command, Stdio};

fn run(input: &str) -> (Option<i32>, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_capstep"))
        .arg("balance-eval")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn capstep");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("write stdin");
    let out = child.wait_with_output().expect("wait");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn evaluates_lines_and_reports_bad_ones() {
    // C = 4, α = 0.05, δ = 0.08: the nominal start of a right-support step
    // (c_y = δ, ċ_y = −C sqrt(δ² − α²)) has z = 0, T = 2τ and F_y = δ.
    let c = 4.0f64;
    let sd = c * (0.08f64 * 0.08 - 0.05 * 0.05).sqrt();
    let good = format!(
        r#"{{"params": {{"C": 4.0, "alpha": 0.05, "delta": 0.08, "law": "paper"}}, "v": [0, 0, 0], "lambda": 1, "com": [0, 0, 0.08, {}]}}"#,
        -sd
    );
    let input = format!(
        "{good}\n{}\n{}\n{good}\n",
        r#"{"params": {"bogus": 1}, "lambda": 1, "com": [0, 0, 0.08, 0]}"#,
        r#"{"lambda": 1, "com": [0, 0, 0.02, -1.5]}"#,
    );
    let (code, out, err) = run(&input);
    assert_eq!(code, Some(2), "stderr: {err}");
    assert!(err.contains("line 2") && err.contains("bogus"), "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON output"))
        .collect();
    assert_eq!(lines.len(), 3, "{out}");
    let tau = (0.08f64 / 0.05).acosh() / c;
    for v in [&lines[0], &lines[2]] {
        assert!((v["T"].as_f64().unwrap() - 2.0 * tau).abs() < 1e-9, "{v}");
        assert!(v["zmp"][1].as_f64().unwrap().abs() < 1e-12, "{v}");
        assert!((v["F"][1].as_f64().unwrap() - 0.08).abs() < 1e-9, "{v}");
        assert!((v["s"][2].as_f64().unwrap() - 0.08).abs() < 1e-15, "{v}");
    }
    // falling fast over the support foot: no support exchange
    assert!(lines[1]["T"].is_null(), "{}", lines[1]);

    let (code, _, _) = run(&format!("{good}\n"));
    assert_eq!(code, Some(0));
}

//! `capstep balance-eval`: the balance controller's debugging window. Reads
//! JSON lines from stdin and writes one JSON line per input line with one
//! cycle of the control law (see `capstep_balance::eval` for the format).
//! A malformed line gets an error on stderr naming its line number; the
//! remaining lines go on. Exit code 2 if any line failed, else 0.

use std::io::{BufRead, Write};
use std::process::ExitCode;

use capstep_balance::eval::eval_line;

/// Command line of `capstep balance-eval` (input on stdin).
#[derive(Debug, clap::Args)]
pub struct BalanceEvalArgs {}

/// Evaluates every line of `input`, writing results to `out` and errors to
/// `err`. Returns the number of failed lines. Blank lines are skipped.
pub fn eval_stream(
    input: impl BufRead,
    mut out: impl Write,
    mut err: impl Write,
) -> std::io::Result<usize> {
    let mut failed = 0;
    for (i, line) in input.lines().enumerate() {
        let n = i + 1;
        let line = match line {
            Ok(l) => l,
            Err(e) => {
                writeln!(err, "capstep balance-eval: line {n}: {e}")?;
                failed += 1;
                continue;
            }
        };
        if line.trim().is_empty() {
            continue;
        }
        match eval_line(&line) {
            Ok(reply) => {
                writeln!(out, "{reply}")?;
                out.flush()?;
            }
            Err(e) => {
                writeln!(err, "capstep balance-eval: line {n}: {e}")?;
                failed += 1;
            }
        }
    }
    Ok(failed)
}

pub fn run(_args: BalanceEvalArgs) -> anyhow::Result<ExitCode> {
    let stdin = std::io::stdin();
    let failed = eval_stream(
        stdin.lock(),
        std::io::stdout().lock(),
        std::io::stderr().lock(),
    )?;
    Ok(if failed > 0 {
        ExitCode::from(capstep_interfaces::exit::BAD_INPUT)
    } else {
        ExitCode::from(capstep_interfaces::exit::OK)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_lines_are_reported_by_number_and_the_rest_go_on() {
        let input = concat!(
            // The nominal exchange state of V = 0, eqs. (10), (11): T = 2τ.
            r#"{"lambda": 1, "com": [0, 0, 0.09, -0.20910655978232723]}"#,
            "\n",
            r#"{"lambda": 1, "com": [0, 0, 0.09], "v": [0, 0, 0]}"#,
            "\n\n",
            // σ is derived (`Params::sigma`), not a key.
            r#"{"params": {"sigma": 1}, "lambda": -1, "com": [0, 0, -0.09, 0.21]}"#,
            "\n",
            r#"{"lambda": -1, "com": [0, 0, -0.09, 0.20910655978232723]}"#,
            "\n",
        );
        let (mut out, mut err) = (Vec::new(), Vec::new());
        let failed = eval_stream(input.as_bytes(), &mut out, &mut err).unwrap();
        assert_eq!(failed, 2);
        let out = String::from_utf8(out).unwrap();
        let err = String::from_utf8(err).unwrap();
        assert_eq!(out.lines().count(), 2, "{out}");
        assert!(err.contains("line 2") && err.contains("`com`"), "{err}");
        assert!(
            err.contains("line 4") && err.contains("params.sigma"),
            "{err}"
        );
        for l in out.lines() {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            assert!(
                v["T"].as_f64().is_some_and(|t| (t - 0.2961).abs() < 1e-4),
                "{l}"
            );
        }
    }
}

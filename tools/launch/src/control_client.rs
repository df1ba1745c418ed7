//! `capstep swap` and `capstep status`: requests to a running launcher over
//! its control socket (see `launch::control`).

use std::process::ExitCode;

use capstep_interfaces::bus::DEFAULT_INSTANCE;
use capstep_interfaces::exit;
use serde_json::Value;

use crate::control::{ask, Request};

/// `capstep swap motion [--instance NAME] [-- PROGRAM ARGS…]`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
The launcher starts the new process as its supervised child; it initializes \
from the running process's MotionState, shadows it, and takes over at a cycle \
boundary; then the old one exits. With no PROGRAM: the same program and \
arguments (plus --takeover). With only PROGRAM (e.g. a rebuilt capstep): \
that program with the same arguments. With PROGRAM ARGS: exactly that.

Exit status: 0 the new process took over; 2 it did not (the old one keeps \
running) or no launcher runs the instance.")]
pub struct SwapArgs {
    /// The process to replace (only `motion`).
    pub process: String,
    /// Bus instance of the run.
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// Motion parameters of the new process, as JSON (default: the launch file's).
    #[arg(long, value_name = "JSON")]
    pub params_json: Option<String>,
    /// Longest time for the new process to take over, s.
    #[arg(long, default_value_t = 20.0)]
    pub timeout: f64,
    /// The new process's program and arguments.
    #[arg(last = true, value_name = "PROGRAM ARGS")]
    pub argv: Vec<String>,
}

/// `capstep status [--instance NAME] [--json]`.
#[derive(Debug, Clone, clap::Args)]
pub struct StatusArgs {
    /// Bus instance of the run.
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// Print the launcher's answer as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn swap(args: SwapArgs) -> anyhow::Result<ExitCode> {
    if !(args.timeout.is_finite() && args.timeout > 0.0 && args.timeout <= 240.0) {
        anyhow::bail!("--timeout: expected 0 < s <= 240, found {}", args.timeout);
    }
    let request = Request::Swap {
        process: args.process.clone(),
        argv: (!args.argv.is_empty()).then(|| args.argv.clone()),
        params_json: args.params_json.clone(),
        timeout_s: args.timeout,
    };
    let answer = ask(&args.instance, &request).map_err(anyhow::Error::msg)?;
    if answer["ok"].as_bool() == Some(true) {
        let s = &answer["swap"];
        println!(
            "swapped {}: pid {} took over from pid {} at cycle {} ({} cycles shadowed, {} exact, max |dq| {:.2e} rad, {:.2} s)",
            args.process,
            s["new_pid"],
            s["old_pid"],
            s["k"],
            s["shadowed"],
            s["matched"],
            s["dq_max"].as_f64().unwrap_or(f64::NAN),
            s["wall_s"].as_f64().unwrap_or(f64::NAN),
        );
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "capstep swap: {} was not swapped: {}",
            args.process,
            answer["error"].as_str().unwrap_or("no reason given")
        );
        Ok(ExitCode::from(exit::BAD_INPUT))
    }
}

pub fn status(args: StatusArgs) -> anyhow::Result<ExitCode> {
    let answer = ask(&args.instance, &Request::Status).map_err(anyhow::Error::msg)?;
    if args.json {
        println!("{answer}");
        return Ok(ExitCode::SUCCESS);
    }
    print!("{}", table(&answer));
    Ok(ExitCode::SUCCESS)
}

/// The status as a table, one process a line.
fn table(a: &Value) -> String {
    let mut s = format!(
        "instance {}: sim {} | swaps {} | restarts {}\n",
        a["instance"].as_str().unwrap_or("?"),
        match (a["sim"]["t"].as_f64(), a["sim"]["k"].as_u64()) {
            (Some(t), Some(k)) => format!("{t:.2} s (cycle {k})"),
            _ => "-".to_owned(),
        },
        a["swaps"],
        a["restarts"],
    );
    s += &format!(
        "{:<10} {:>8}  {:<28} {:>9} {:>8} {:>10}\n",
        "PROCESS", "PID", "STATE", "UPTIME", "RESTARTS", "LAST CYCLE"
    );
    for p in a["processes"].as_array().into_iter().flatten() {
        s += &format!(
            "{:<10} {:>8}  {:<28} {:>7.1} s {:>8} {:>10}\n",
            p["name"].as_str().unwrap_or("?"),
            p["pid"],
            p["state"].as_str().unwrap_or("?"),
            p["uptime_s"].as_f64().unwrap_or(0.0),
            p["restarts"],
            p["last_cycle"]
                .as_u64()
                .map_or_else(|| "-".to_owned(), |k| k.to_string()),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_lists_every_process() {
        let a = serde_json::json!({
            "instance": "x", "sim": {"t": 1.5, "k": 150}, "swaps": 2, "restarts": 1,
            "processes": [
                {"name": "motion", "pid": 42, "state": "running", "uptime_s": 3.25,
                 "restarts": 1, "last_cycle": 149},
                {"name": "logger", "pid": 43, "state": "running", "uptime_s": 9.0,
                 "restarts": 0, "last_cycle": null}
            ]
        });
        let t = table(&a);
        let lines: Vec<_> = t.lines().collect();
        assert_eq!(
            lines[0],
            "instance x: sim 1.50 s (cycle 150) | swaps 2 | restarts 1"
        );
        assert!(
            lines[2].starts_with("motion") && lines[2].contains("    3.2 s"),
            "{t}"
        );
        assert!(lines[2].trim_end().ends_with("149"), "{t}");
        assert!(lines[3].trim_end().ends_with('-'), "{t}");
        assert_eq!(lines.len(), 4);
    }
}

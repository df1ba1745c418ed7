//! `capstep replay LOG`: republish a log on the bus at the logged timing, or
//! (`--verify LAYER`) re-run a layer's pure core on the logged inputs and
//! compare its outputs bit for bit.
//!
//! Exit status: 0 replayed, or verified identical; 1 the verification found a
//! difference; 2 a bad log (unreadable, wrong schema, missing topics) or
//! flags. A damaged log (truncated, corrupted, not finalized) replays what is
//! readable and says where it ends.

pub mod balance_eval;
pub mod compare;
pub mod plot;
pub mod publish;
pub mod read;
pub mod verify;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use capstep_interfaces::bus::{Bus, InstanceName, DEFAULT_INSTANCE};
use capstep_interfaces::exit;

use read::Log;
use verify::Layer;

/// Command line of `capstep replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// The MCAP log (written by `capstep node logger`).
    pub log: PathBuf,
    /// Playback speed, × the logged rate; 0 publishes as fast as possible.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Topics to republish, comma-separated [default: every capstep topic in the log].
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
    /// Bus instance to publish on.
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// Instead of publishing, re-run this layer's core on the logged inputs and compare.
    #[arg(long, value_enum)]
    pub verify: Option<Layer>,
    /// --verify: passes over the log, for the throughput measurement.
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// How long to keep the publishers after the last message, s (subscribers
    /// take the last samples from the publisher's memory).
    #[arg(long, default_value_t = 0.5)]
    pub linger: f64,
}

pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    let log = Log::read(&args.log)?;
    if let Some(note) = log.end_note() {
        eprintln!("capstep replay: {note}");
    }
    match args.verify {
        Some(layer) => verify_cmd(&log, layer, args.repeat),
        None => publish_cmd(&log, &args),
    }
}

fn verify_cmd(log: &Log, layer: Layer, repeat: u32) -> anyhow::Result<ExitCode> {
    let o = verify::verify(log, layer, repeat)?;
    let compared: u64 = o.compares.iter().map(|c| c.compared).max().unwrap_or(0);
    if compared == 0 {
        bail!(
            "{}: no cycle has both the logged input and output of {layer:?}",
            log.path.display()
        );
    }
    let name = format!("{:?}", o.layer).to_lowercase();
    let rate = o.rate;
    let summary = format!(
        "{name}: {} cycles, {compared} compared, {} without a logged output; {:.3} M cycles/s (core step + compare, {:.3} ms{}), decoding {:.1} ms",
        o.cycles,
        o.missing,
        rate * 1e-6,
        o.elapsed.as_secs_f64() * 1e3,
        if repeat > 1 { format!(" per pass, {repeat} passes") } else { String::new() },
        o.decode.as_secs_f64() * 1e3
    );
    let mut lines: Vec<String> = o.notes.iter().map(|n| format!("note: {n}")).collect();
    let identical = o.identical();
    if identical {
        lines.push(format!("identical: {summary}"));
    } else {
        lines.push(format!("DIFFERENT: {summary}"));
        lines.extend(o.compares.iter().flat_map(|c| c.report()));
    }
    print_lines(&lines)?;
    Ok(ExitCode::from(if identical {
        exit::OK
    } else {
        exit::FAILED
    }))
}

/// Writes `lines` to stdout; a closed pipe (`| head`) is not an error.
fn print_lines(lines: &[String]) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    for l in lines {
        match writeln!(out, "{l}") {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}

fn publish_cmd(log: &Log, args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    if !(args.speed.is_finite() && args.speed >= 0.0) {
        bail!("--speed: expected a finite number >= 0, got {}", args.speed);
    }
    let linger = Duration::try_from_secs_f64(args.linger)
        .map_err(|_| anyhow::anyhow!("--linger: expected seconds >= 0, got {}", args.linger))?;
    let speed = (args.speed > 0.0).then_some(args.speed);
    let instance = InstanceName::new(&args.instance)?;
    let bus = Bus::open(&instance, "replay")?;
    let r = publish::replay(log, &bus, &args.topics, speed, linger)?;
    println!(
        "replayed {} messages of {} on instance '{}' in {:.3} s{}",
        r.messages,
        r.topics.join(", "),
        instance.as_str(),
        r.wall.as_secs_f64(),
        if r.stopped {
            " (stopped by a signal)"
        } else {
            ""
        }
    );
    Ok(ExitCode::SUCCESS)
}

//! `capstep echo <TOPIC>`: print each message of a topic as one JSON line, like
//! `ros2 topic echo`. Wakes on the topic's events; never polls.

use std::io::Write;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use capstep_interfaces::bus::{
    visit_topic, Bus, InstanceName, TopicVisitor, Wake, DEFAULT_INSTANCE,
};
use capstep_interfaces::{exit, Message, TOPICS};

use capstep_logger::exact;

#[derive(clap::Args)]
pub struct EchoArgs {
    /// Topic to print: sensors, command, push, state, step_plan, joint_targets,
    /// motion_state, ground_truth, cmd_request, push_request.
    pub topic: String,
    /// Instance whose bus to listen to.
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: InstanceName,
    /// Exit after this many messages.
    #[arg(long)]
    pub count: Option<u64>,
    /// Exit after this many seconds; with --count, exit code 1 if fewer
    /// messages arrived.
    #[arg(long, value_parser = parse_seconds)]
    pub timeout: Option<Duration>,
}

/// Parses a non-negative, finite number of seconds.
pub fn parse_seconds(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number of seconds"))?;
    Duration::try_from_secs_f64(v)
        .map_err(|_| format!("{s:?} is not a non-negative, finite number of seconds"))
}

pub fn run(args: EchoArgs) -> anyhow::Result<ExitCode> {
    if !TOPICS.contains(&args.topic.as_str()) {
        anyhow::bail!(
            "unknown topic {:?}; known topics: {}",
            args.topic,
            TOPICS.join(", ")
        );
    }
    let bus = Bus::open(&args.instance, "echo")?;
    visit_topic(
        &args.topic,
        Echo {
            bus: &bus,
            args: &args,
        },
    )?
}

struct Echo<'a> {
    bus: &'a Bus,
    args: &'a EchoArgs,
}

impl TopicVisitor for Echo<'_> {
    type Output = anyhow::Result<ExitCode>;

    fn visit<T: Message>(self) -> Self::Output {
        let sub = self.bus.subscriber::<T>()?;
        let ws = self.bus.waitset()?;
        let waiter = ws.waiter(&[&sub])?;
        let deadline = self
            .args
            .timeout
            .and_then(|t| Instant::now().checked_add(t));
        let mut out = std::io::stdout().lock();
        let mut printed = 0u64;
        let mut line = Vec::new();
        loop {
            while let Some(msg) = sub.try_recv()? {
                // The log's encoding: a NaN or ±∞ is `<field>!` with its exact
                // string (serde_json alone would print null).
                exact::to_json(&msg, &mut line).context("encode message as JSON")?;
                line.push(b'\n');
                if let Err(e) = out.write_all(&line).and_then(|()| out.flush()) {
                    if e.kind() == std::io::ErrorKind::BrokenPipe {
                        return Ok(ExitCode::SUCCESS); // e.g. `capstep echo state | head`
                    }
                    return Err(e).context("write to stdout");
                }
                printed += 1;
                if self.args.count.is_some_and(|n| printed >= n) {
                    return Ok(ExitCode::SUCCESS);
                }
            }
            let timeout = match deadline {
                Some(d) => d.saturating_duration_since(Instant::now()),
                None => Duration::MAX,
            };
            if deadline.is_some() && timeout.is_zero() {
                return Ok(match self.args.count {
                    Some(n) if printed < n => {
                        eprintln!(
                            "capstep echo: {printed} of {n} messages on {:?} before the timeout",
                            T::TOPIC
                        );
                        ExitCode::from(exit::FAILED)
                    }
                    _ => ExitCode::SUCCESS,
                });
            }
            if waiter.wait(timeout)? == Wake::Stop {
                return Ok(ExitCode::SUCCESS);
            }
        }
    }
}

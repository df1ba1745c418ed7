//! `capstep bus-probe`: end-to-end checks of the bus between real processes
//! (used by `tools/capstep/tests/bus.rs`). `publish` sends one deterministic sample of
//! every type ([`ProbeSamples`]); `receive` prints everything that arrives;
//! `ring` measures the floor of the bus (see [`ring`]).

mod ring;

use std::io::{Read, Write};
use std::process::ExitCode;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Context;
use capstep_interfaces::bus::probe::{ProbeSamples, SampleVisitor};
use capstep_interfaces::bus::{
    visit_topic, Bus, BusError, InstanceName, Publisher, Subscriber, TopicVisitor, Wake, Wakeable,
    DEFAULT_INSTANCE,
};
use capstep_interfaces::{exit, Message, TOPICS};

use crate::echo::parse_seconds;

#[derive(clap::Subcommand)]
pub enum ProbeCmd {
    /// Publish one sample of every message type, print "published", then keep
    /// the publishers alive for --hold seconds or until stdin closes, handing
    /// late subscribers the samples.
    Publish {
        #[arg(long, default_value = DEFAULT_INSTANCE)]
        instance: InstanceName,
        /// Shifts every number of the samples (see ProbeSamples::new).
        #[arg(long, default_value_t = 0)]
        variant: u64,
        #[arg(long, value_parser = parse_seconds, default_value = "0")]
        hold: Duration,
    },
    /// Subscribe to every topic, print "ready", then print each message as a
    /// JSON line {"topic", "origin", "msg"}. Exit code 1 if fewer than --count
    /// messages arrive before --timeout.
    Receive {
        #[arg(long, default_value = DEFAULT_INSTANCE)]
        instance: InstanceName,
        #[arg(long)]
        count: Option<u64>,
        #[arg(long, value_parser = parse_seconds, default_value = "10")]
        timeout: Duration,
        /// After --count messages, keep printing for this many seconds (to
        /// show that nothing else arrives).
        #[arg(long, value_parser = parse_seconds, default_value = "0")]
        linger: Duration,
    },
    /// The floor of the bus: a ring of processes passes one message around
    /// at a fixed rate with no compute; prints the round-trip percentiles.
    Ring(ring::RingArgs),
    /// One relay of a `ring` (started by it).
    #[command(hide = true)]
    RingRelay(ring::RelayArgs),
}

pub fn run(cmd: ProbeCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        ProbeCmd::Publish {
            instance,
            variant,
            hold,
        } => publish(&instance, variant, hold),
        ProbeCmd::Receive {
            instance,
            count,
            timeout,
            linger,
        } => receive(&instance, count, timeout, linger),
        ProbeCmd::Ring(args) => ring::ring(args),
        ProbeCmd::RingRelay(args) => ring::relay(args),
    }
}

/// Opens a publisher per sample, publishes, and keeps the publishers.
struct PublishAll<'a> {
    bus: &'a Bus,
    keep: Vec<Box<dyn Connect>>,
}

impl SampleVisitor for PublishAll<'_> {
    type Error = BusError;
    fn visit<T: Message>(&mut self, sample: &T) -> Result<(), BusError> {
        let publisher = self.bus.publisher::<T>()?;
        let delivered = publisher.publish(sample)?;
        tracing::debug!(topic = T::TOPIC, delivered, "published probe sample");
        self.keep.push(Box::new(publisher));
        Ok(())
    }
}

/// A publisher of any type, kept alive while holding.
trait Connect {
    fn connect_late_subscribers(&self) -> Result<(), BusError>;
}

impl<T: Message> Connect for Publisher<T> {
    fn connect_late_subscribers(&self) -> Result<(), BusError> {
        Publisher::connect_late_subscribers(self)
    }
}

fn publish(instance: &InstanceName, variant: u64, hold: Duration) -> anyhow::Result<ExitCode> {
    let bus = Bus::open(instance, "bus-probe")?;
    let mut all = PublishAll {
        bus: &bus,
        keep: Vec::new(),
    };
    ProbeSamples::new(variant).for_each(&mut all)?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "published")
        .and_then(|()| out.flush())
        .context("write to stdout")?;
    if !hold.is_zero() {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let _ = std::io::stdin().read_to_end(&mut Vec::new());
            let _ = tx.send(());
        });
        let deadline = Instant::now() + hold;
        // Every 100 ms while holding: hands late subscribers the samples
        // (history) and checks for SIGINT/SIGTERM.
        while !bus.should_stop() {
            for p in &all.keep {
                p.connect_late_subscribers()?;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left.min(Duration::from_millis(100))) {
                Err(mpsc::RecvTimeoutError::Timeout) if !left.is_zero() => {}
                _ => break,
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A subscriber of any type that prints what it receives.
trait Printer {
    fn print(&self, out: &mut dyn Write) -> anyhow::Result<u64>;
    fn wakeable(&self) -> &dyn Wakeable;
}

impl<T: Message> Printer for Subscriber<T> {
    fn print(&self, out: &mut dyn Write) -> anyhow::Result<u64> {
        let mut n = 0;
        while let Some((msg, origin)) = self.try_recv_from()? {
            let line = serde_json::json!({
                "topic": T::TOPIC,
                "origin": origin.to_string(),
                "msg": msg,
            });
            writeln!(out, "{line}")
                .and_then(|()| out.flush())
                .context("write to stdout")?;
            n += 1;
        }
        Ok(n)
    }
    fn wakeable(&self) -> &dyn Wakeable {
        self
    }
}

struct Subscribe<'a>(&'a Bus);

impl TopicVisitor for Subscribe<'_> {
    type Output = Result<Box<dyn Printer>, BusError>;
    fn visit<T: Message>(self) -> Self::Output {
        Ok(Box::new(self.0.subscriber::<T>()?))
    }
}

fn receive(
    instance: &InstanceName,
    count: Option<u64>,
    timeout: Duration,
    linger: Duration,
) -> anyhow::Result<ExitCode> {
    let bus = Bus::open(instance, "bus-probe")?;
    let subs = TOPICS
        .iter()
        .map(|t| visit_topic(t, Subscribe(&bus))?)
        .collect::<Result<Vec<_>, BusError>>()?;
    let ws = bus.waitset()?;
    let wakeables: Vec<&dyn Wakeable> = subs.iter().map(|s| s.wakeable()).collect();
    let waiter = ws.waiter(&wakeables)?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready")
        .and_then(|()| out.flush())
        .context("write to stdout")?;

    let start = Instant::now();
    let mut deadline = start + timeout;
    let mut received = 0;
    let mut lingering = false;
    loop {
        for s in &subs {
            received += s.print(&mut out)?;
        }
        if !lingering && count.is_some_and(|n| received >= n) {
            lingering = true;
            deadline = Instant::now() + linger;
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || waiter.wait(left)? == Wake::Stop {
            break;
        }
    }
    Ok(match count {
        Some(n) if received < n => {
            eprintln!("capstep bus-probe: {received} of {n} messages within {timeout:?}");
            ExitCode::from(exit::FAILED)
        }
        _ => ExitCode::SUCCESS,
    })
}

//! One-hop latency of the bus: publish → wake-up of a subscriber blocked in a
//! WaitSet, in another process and in another thread.
//!
//! The ping side publishes `Sensors[k]` stamped with the wall clock
//! (CLOCK_REALTIME, the one clock std shares across processes); the pong side
//! wakes in its WaitSet, takes the time, and answers with `JointTargets[k]`
//! carrying the one-hop latency in `generation` (ns). The ping side waits for
//! the answer before the next ping, so no sample ever queues.
//!
//! `cargo bench -p capstep-interfaces --bench bus_latency` prints p50/p99/max.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use capstep_interfaces::bus::{Bus, BusError, InstanceName};
use capstep_interfaces::{JointTargets, Sensors};

const WARMUP: u64 = 500;
const ROUNDS: u64 = 10_000;
const ROLE_ENV: &str = "CAPSTEP_BUS_BENCH_PONG";

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Answers every ping until the ping with k = u64::MAX or a stop request.
fn pong(instance: &InstanceName) -> Result<(), BusError> {
    let bus = Bus::open(instance, "pong")?;
    let ping = bus.subscriber::<Sensors>()?;
    let answer = bus.publisher::<JointTargets>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&ping])?;
    while !bus.should_stop() {
        let Some(s) = waiter.recv(&ping, Duration::from_secs(10))? else {
            break;
        };
        let one_hop = wall_ns().saturating_sub(s.header.stamp_ns);
        if s.header.k == u64::MAX {
            break;
        }
        answer.publish(&JointTargets {
            header: s.header,
            generation: one_hop,
            ..JointTargets::default()
        })?;
    }
    Ok(())
}

struct Stats {
    one_hop: Vec<u64>,
    round_trip: Vec<u64>,
}

fn ping(instance: &InstanceName) -> Result<Stats, Box<dyn std::error::Error>> {
    let bus = Bus::open(instance, "ping")?;
    let out = bus.publisher::<Sensors>()?;
    let back = bus.subscriber::<JointTargets>()?;
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&back])?;
    // Set-up only: wait for the pong side to connect.
    let t0 = Instant::now();
    while out.subscriber_count() < 1 || back.publisher_count() < 1 {
        if t0.elapsed() > Duration::from_secs(10) {
            return Err("the pong side did not connect within 10 s".into());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut stats = Stats {
        one_hop: Vec::new(),
        round_trip: Vec::new(),
    };
    for k in 0..WARMUP + ROUNDS {
        let mut s = Sensors::default();
        s.header.k = k;
        let start = Instant::now();
        s.header.stamp_ns = wall_ns();
        out.publish(&s)?;
        let reply = waiter
            .recv_cycle(&back, k, Duration::from_secs(5))?
            .ok_or(format!("no answer to ping {k} within 5 s"))?;
        if k >= WARMUP {
            stats.round_trip.push(start.elapsed().as_nanos() as u64);
            stats.one_hop.push(reply.generation);
        }
    }
    let mut last = Sensors::default();
    last.header.k = u64::MAX;
    out.publish(&last)?;
    Ok(stats)
}

fn report(what: &str, name: &str, v: &mut [u64]) {
    v.sort_unstable();
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize] as f64 / 1000.0;
    println!(
        "{what:<22} {name:<10} n={} p50={:7.1} µs  p90={:7.1} µs  p99={:7.1} µs  max={:8.1} µs",
        v.len(),
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    if let Ok(name) = std::env::var(ROLE_ENV) {
        return Ok(pong(&InstanceName::new(&name)?)?);
    }
    // `cargo bench` passes --bench; `cargo test --benches` passes nothing
    // and must stay fast.
    if !std::env::args().any(|a| a == "--bench") {
        println!("bus_latency: run with `cargo bench` to measure");
        return Ok(());
    }
    let pid = std::process::id();

    let inst = InstanceName::new(&format!("bench-proc-{pid}"))?;
    let mut child = std::process::Command::new(std::env::current_exe()?)
        .env(ROLE_ENV, inst.as_str())
        .spawn()?;
    let mut s = ping(&inst)?;
    child.wait()?;
    report("other process", "one-hop", &mut s.one_hop);
    report("other process", "rtt / 2", &mut half(&s.round_trip));

    let inst = InstanceName::new(&format!("bench-thread-{pid}"))?;
    let pong_inst = inst.clone();
    let t = std::thread::spawn(move || pong(&pong_inst));
    let mut s = ping(&inst)?;
    t.join().map_err(|_| "pong thread panicked")??;
    report("other thread", "one-hop", &mut s.one_hop);
    report("other thread", "rtt / 2", &mut half(&s.round_trip));
    Ok(())
}

fn half(v: &[u64]) -> Vec<u64> {
    v.iter().map(|x| x / 2).collect()
}

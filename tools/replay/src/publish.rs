//! Republishing a log on the bus at the logged timing: each message at
//! t₀ + (log_time − first_log_time)/speed of wall time, in log-time order
//! (file order within a cycle), so that live processes consume a recorded run.

use std::time::{Duration, Instant};

use anyhow::bail;
use capstep_interfaces::bus::{visit_topic, Bus, Publisher, TopicVisitor};
use capstep_interfaces::{Message, TOPICS};

use super::read::Log;

/// Publishes one topic's logged messages.
trait Republish {
    fn publish(&self, i: usize) -> anyhow::Result<()>;
    fn connect(&self) -> anyhow::Result<()>;
}

struct Typed<T: Message> {
    publisher: Publisher<T>,
    messages: Vec<T>,
}

impl<T: Message> Republish for Typed<T> {
    fn publish(&self, i: usize) -> anyhow::Result<()> {
        self.publisher.publish(&self.messages[i])?;
        Ok(())
    }
    fn connect(&self) -> anyhow::Result<()> {
        self.publisher.connect_late_subscribers()?;
        Ok(())
    }
}

struct Make<'a> {
    bus: &'a Bus,
    log: &'a Log,
}

impl TopicVisitor for Make<'_> {
    type Output = anyhow::Result<(Box<dyn Republish>, Vec<u64>)>;
    fn visit<T: Message>(self) -> Self::Output {
        let messages = self.log.messages::<T>()?;
        let topic = capstep_logger::schema::mcap_topic(T::TOPIC);
        let times = self.log.channels[&topic]
            .messages
            .iter()
            .map(|m| m.log_time)
            .collect();
        Ok((
            Box::new(Typed {
                publisher: self.bus.publisher::<T>()?,
                messages,
            }),
            times,
        ))
    }
}

/// What a replay did.
#[derive(Debug, Clone, Default)]
pub struct Replayed {
    pub messages: u64,
    pub topics: Vec<String>,
    pub wall: Duration,
    pub stopped: bool,
}

/// Publishes `topics` (bus names; empty: every capstep topic in the log) at
/// `speed` × the logged rate (`None`: as fast as possible), then keeps the
/// publishers `linger` long so that subscribers take the last samples.
pub fn replay(
    log: &Log,
    bus: &Bus,
    topics: &[String],
    speed: Option<f64>,
    linger: Duration,
) -> anyhow::Result<Replayed> {
    let wanted: Vec<&str> = if topics.is_empty() {
        TOPICS
            .iter()
            .copied()
            .filter(|t| {
                log.channels
                    .contains_key(&capstep_logger::schema::mcap_topic(t))
            })
            .collect()
    } else {
        for t in topics {
            if !TOPICS.contains(&t.as_str()) {
                bail!(
                    "--topics: unknown topic {t:?}; known: {}",
                    TOPICS.join(", ")
                );
            }
            if !log
                .channels
                .contains_key(&capstep_logger::schema::mcap_topic(t))
            {
                bail!("--topics: the log has no {t:?} topic");
            }
        }
        // Cycle order, whatever the order on the command line.
        TOPICS
            .iter()
            .copied()
            .filter(|t| topics.iter().any(|w| w == t))
            .collect()
    };
    if wanted.is_empty() {
        bail!("{}: no capstep topics to replay", log.path.display());
    }
    let mut pubs = Vec::new();
    // (log time, publisher, index in its topic): within one log time, the
    // topics in cycle order (TOPICS), each topic in file order.
    let mut order: Vec<(u64, usize, usize)> = Vec::new();
    for t in &wanted {
        let (p, times) = visit_topic(t, Make { bus, log })??;
        for (i, lt) in times.into_iter().enumerate() {
            order.push((lt, pubs.len(), i));
        }
        pubs.push(p);
    }
    order.sort_unstable();
    let first = order.first().map_or(0, |o| o.0);
    let t0 = Instant::now();
    let mut out = Replayed {
        topics: wanted.iter().map(|t| (*t).to_owned()).collect(),
        ..Default::default()
    };
    for (lt, p, i) in order {
        if capstep_interfaces::bus::stop_requested() {
            out.stopped = true;
            break;
        }
        if let Some(s) = speed {
            let due = t0 + Duration::from_secs_f64((lt - first) as f64 * 1e-9 / s);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        pubs[p].publish(i)?;
        out.messages += 1;
    }
    out.wall = t0.elapsed();
    let until = Instant::now() + linger;
    while Instant::now() < until && !capstep_interfaces::bus::stop_requested() {
        for p in &pubs {
            p.connect()?;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(out)
}

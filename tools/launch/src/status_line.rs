//! The live status line: sim time, steps, speed (sim s per wall s) and
//! pushes, read from the bus (GroundTruth, State, Push) by a subscriber of
//! the launcher's own. Subscribers never slow a publisher down (safe
//! overflow: a full buffer drops its oldest sample), so watching does not
//! disturb the pipeline.

use std::time::Duration;

use capstep_interfaces::bus::{Bus, InstanceName, Subscriber};
use capstep_interfaces::{GroundTruth, Push, State};

struct Ports {
    /// Kept alive for the subscribers' sake.
    _bus: Bus,
    truth: Subscriber<GroundTruth>,
    state: Subscriber<State>,
    push: Subscriber<Push>,
}

/// What the status line has seen so far.
pub struct StatusLine {
    ports: Result<Ports, String>,
    /// Latest sim time, s, and cycle.
    sim: Option<(f64, u64)>,
    steps: Option<u32>,
    pushes: u32,
    fallen: bool,
    /// (wall s, sim s) of the previous update, for the speed.
    prev: Option<(f64, f64)>,
    speed: Option<f64>,
}

impl StatusLine {
    pub fn new(instance: &str) -> Self {
        let ports = InstanceName::new(instance)
            .map_err(|e| e.to_string())
            .and_then(|i| open(&i).map_err(|e| e.to_string()));
        Self {
            ports,
            sim: None,
            steps: None,
            pushes: 0,
            fallen: false,
            prev: None,
            speed: None,
        }
    }

    /// Drains what arrived since the last call and renders the line.
    pub fn line(&mut self, wall: Duration) -> String {
        if let Ok(p) = &self.ports {
            if let Ok(Some(g)) = p.truth.latest() {
                self.sim = Some((g.header.t, g.header.k));
                self.fallen |= g.fallen;
            }
            if let Ok(Some(s)) = p.state.latest() {
                self.steps = Some(s.steps);
            }
            if let Ok(Some(x)) = p.push.latest() {
                self.pushes = self.pushes.max(x.count);
            }
        }
        let w = wall.as_secs_f64();
        if let Some((t, _)) = self.sim {
            if let Some((w0, t0)) = self.prev {
                if w - w0 >= 0.5 {
                    self.speed = Some((t - t0) / (w - w0));
                    self.prev = Some((w, t));
                }
            } else {
                self.prev = Some((w, t));
            }
        }
        render(
            w,
            self.sim,
            self.steps,
            self.speed,
            self.pushes,
            self.fallen,
            self.ports.as_ref().err(),
        )
    }
}

/// Polled subscribers: the status line reads them when it is drawn, and a
/// listener would cost each publish a notification.
fn open(i: &InstanceName) -> Result<Ports, capstep_interfaces::bus::BusError> {
    let bus = Bus::open(i, "launcher")?;
    Ok(Ports {
        truth: bus.polled_subscriber()?,
        state: bus.polled_subscriber()?,
        push: bus.polled_subscriber()?,
        _bus: bus,
    })
}

/// The status text.
fn render(
    wall: f64,
    sim: Option<(f64, u64)>,
    steps: Option<u32>,
    speed: Option<f64>,
    pushes: u32,
    fallen: bool,
    bus_error: Option<&String>,
) -> String {
    let mut s = format!("wall {wall:.1} s");
    match sim {
        Some((t, k)) => s += &format!(" | sim {t:.2} s (cycle {k})"),
        None => s += " | sim -",
    }
    match steps {
        Some(n) => s += &format!(" | steps {n}"),
        None => s += " | steps -",
    }
    match speed {
        Some(v) => s += &format!(" | speed {v:.2}x"),
        None => s += " | speed -",
    }
    s += &format!(" | pushes {pushes}");
    if fallen {
        s += " | FALLEN";
    }
    if let Some(e) = bus_error {
        s += &format!(" | bus: {e}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_shows_every_field() {
        let s = render(4.04, Some((2.5, 250)), Some(7), Some(0.994), 2, false, None);
        assert_eq!(
            s,
            "wall 4.0 s | sim 2.50 s (cycle 250) | steps 7 | speed 0.99x | pushes 2"
        );
        let s = render(1.0, None, None, None, 0, true, None);
        assert_eq!(
            s,
            "wall 1.0 s | sim - | steps - | speed - | pushes 0 | FALLEN"
        );
    }
}

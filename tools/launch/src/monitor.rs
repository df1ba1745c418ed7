//! What the supervisor reads and writes on the bus: the last cycle each
//! layer published (for `capstep status`), the last MotionState (a restarted
//! motion layer takes over from it), the hot-swap handshake, and the
//! process events it publishes for the log.

use std::collections::BTreeMap;

use capstep_interfaces::bus::{Bus, BusError, InstanceName, Publisher, Subscriber};
use capstep_interfaces::{
    Handover, Header, JointTargets, LogAck, MotionState, ProcessEvent, Sensors, State, StepPlan,
};

/// The supervisor's bus ports. Every subscriber is polled ([`Monitor::poll`]):
/// a listener would have the chain's publishers notify the launcher, a
/// syscall per message on the chain's critical path.
pub struct Monitor {
    _bus: Bus,
    sensors: Subscriber<Sensors>,
    state: Subscriber<State>,
    plan: Subscriber<StepPlan>,
    targets: Subscriber<JointTargets>,
    motion: Subscriber<MotionState>,
    log_ack: Subscriber<LogAck>,
    handover: Subscriber<Handover>,
    events: Publisher<ProcessEvent>,
    /// Last cycle seen per process name.
    pub last_cycle: BTreeMap<&'static str, u64>,
    /// Header of the last Sensors seen: the run's current cycle.
    pub now: Option<Header>,
    /// The last MotionState published.
    pub motion_state: Option<MotionState>,
    /// Generation of the last JointTargets.
    pub generation: Option<u64>,
}

impl Monitor {
    pub fn open(instance: &str) -> Result<Self, BusError> {
        let i = InstanceName::new(instance)?;
        let bus = Bus::open(&i, "launcher-monitor")?;
        Ok(Self {
            sensors: bus.polled_subscriber()?,
            state: bus.polled_subscriber()?,
            plan: bus.polled_subscriber()?,
            targets: bus.polled_subscriber()?,
            motion: bus.polled_subscriber()?,
            log_ack: bus.polled_subscriber()?,
            handover: bus.polled_subscriber()?,
            events: bus.publisher()?,
            _bus: bus,
            last_cycle: BTreeMap::new(),
            now: None,
            motion_state: None,
            generation: None,
        })
    }

    /// Drains every subscriber; returns the handover messages that arrived.
    pub fn poll(&mut self) -> Vec<Handover> {
        if let Ok(Some(s)) = self.sensors.latest() {
            self.last_cycle.insert("simulator", s.header.k);
            self.now = Some(s.header);
        }
        if let Ok(Some(s)) = self.state.latest() {
            self.last_cycle.insert("estimator", s.header.k);
        }
        if let Ok(Some(p)) = self.plan.latest() {
            self.last_cycle.insert("balance", p.header.k);
        }
        if let Ok(Some(t)) = self.targets.latest() {
            self.last_cycle.insert("motion", t.header.k);
            self.generation = Some(t.generation);
        }
        if let Ok(Some(m)) = self.motion.latest() {
            self.motion_state = Some(m);
        }
        if let Ok(Some(a)) = self.log_ack.latest() {
            self.last_cycle.insert("logger", a.k);
        }
        let mut out = Vec::new();
        while let Ok(Some(h)) = self.handover.try_recv() {
            out.push(h);
        }
        out
    }

    /// Publishes `e` stamped with the current cycle.
    pub fn event(&self, mut e: ProcessEvent) {
        e.header = self.now.unwrap_or_default();
        if let Err(err) = self.events.publish(&e) {
            tracing::warn!("cannot publish a process event: {err}");
        }
    }
}

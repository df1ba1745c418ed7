//! The node runner on a real bus, in its own test process (a stop request
//! is process-wide): each input is processed and its output published in
//! order; a stop request ends the loop within [`node::RECHECK`] and calls
//! `stop`. A delay fault holds the outputs of its window back.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use capstep_interfaces::bus::node::{self, Task};
use capstep_interfaces::bus::{
    monotonic_ns, request_stop, Bus, BusError, InstanceName, Subscriber,
};
use capstep_interfaces::scenario::DelayFaults;
use capstep_interfaces::{Command, Header, Sensors, State};

/// Cycles at t = k · 10 ms; cycles 3 and 4 are answered 30 ms late.
const DELAY: &str = "0.03,1.0,30";

/// Sensors[k] → State[k] with the cycle's commanded V in `c`.
struct Echo {
    ready: mpsc::Sender<()>,
    processed: u32,
    stopped: bool,
}

impl Task for Echo {
    type Input = Sensors;
    type Output = State;
    type Ports = Subscriber<Command>;

    fn start(&mut self, bus: &Bus) -> Result<Self::Ports, BusError> {
        bus.polled_subscriber()
    }

    fn ready(&self, _: &Bus) {
        self.ready.send(()).unwrap();
    }

    fn process(&mut self, command: &Self::Ports, s: &Sensors) -> State {
        self.processed += 1;
        let v = command.take_cycle(s.header.k).unwrap().unwrap().v;
        State {
            header: s.header,
            c: [v[0], v[1], v[2], 0.0],
            ..State::default()
        }
    }

    fn stop(&mut self, _: &Self::Ports) {
        self.stopped = true;
    }
}

#[test]
fn runs_every_cycle_in_order_and_stops() {
    let instance = InstanceName::new(&format!("node-{}", std::process::id())).unwrap();
    let (tx, rx) = mpsc::channel();
    let runner = {
        let instance = instance.clone();
        std::thread::spawn(move || {
            let bus = Bus::open(&instance, "runner").unwrap();
            let mut task = Echo {
                ready: tx,
                processed: 0,
                stopped: false,
            };
            let delay = DelayFaults::decode(DELAY).unwrap();
            node::run(&bus, &mut task, &delay).map(|()| (task.processed, task.stopped))
        })
    };
    let bus = Bus::open(&instance, "test").unwrap();
    let state = bus.subscriber::<State>().unwrap();
    let sensors = bus.publisher::<Sensors>().unwrap();
    let command = bus.publisher::<Command>().unwrap();
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&state]).unwrap();
    rx.recv_timeout(Duration::from_secs(10)).expect("ready");
    for k in 0..5u64 {
        let header = Header {
            k,
            t: k as f64 * 0.01,
            stamp_ns: monotonic_ns(),
        };
        let v = [k as f64, 1.0, 2.0];
        command.publish(&Command { header, v }).unwrap();
        sensors
            .publish(&Sensors {
                header,
                ..Sensors::default()
            })
            .unwrap();
        let out = waiter
            .recv_cycle(&state, k, Duration::from_secs(5))
            .unwrap();
        let late_ms = (monotonic_ns() - header.stamp_ns) as f64 * 1e-6;
        assert_eq!(out.expect("State[k]").c, [k as f64, 1.0, 2.0, 0.0]);
        if k >= 3 {
            assert!(late_ms >= 30.0, "cycle {k} answered after {late_ms} ms");
        }
    }
    let t0 = Instant::now();
    request_stop();
    let (processed, stopped) = runner.join().unwrap().unwrap();
    assert!(t0.elapsed() < node::RECHECK + Duration::from_millis(500));
    assert_eq!((processed, stopped), (5, true));
}

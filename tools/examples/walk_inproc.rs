//! Tuning harness: the whole pipeline's pure cores in one process (no bus),
//! driving the rapier simulator. `cargo run --release --example walk_inproc -- [open|closed] [vx vy vθ] [seconds]`
use capstep_balance::controller::Balance;
use capstep_balance::layer::BalanceLayer;
use capstep_balance::params::Params as BalanceParams;
use capstep_estimator::{Estimator, Params as EstParams};
use capstep_interfaces::messages::Command;
use capstep_model::robot::Robot;
use capstep_motion::{MotionCore, MotionInput, MotionParams};
use capstep_simulator::config::SimConfig;
use capstep_simulator::sim::{default_standing, CycleInput, Sim};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let open = a.get(1).map(|s| s == "open").unwrap_or(true);
    let v = [
        a.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0),
        a.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0),
        a.get(4).and_then(|s| s.parse().ok()).unwrap_or(0.0),
    ];
    let secs: f64 = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let bp = BalanceParams::default();
    let xi: f64 = std::env::var("XI")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.1);
    let mp = MotionParams {
        open_loop: open,
        xi: if open { 0.0 } else { xi },
        ..MotionParams::default()
    };
    let mut sim = Sim::new(SimConfig::default(), default_standing()).unwrap();
    let mut est = Estimator::new(Robot::builtin(), EstParams::default()).unwrap();
    let mut bal = BalanceLayer::new(Balance::new(bp).unwrap());
    let mut mot = MotionCore::new(
        mp,
        Balance::new(bp).unwrap(),
        sim.period(),
        Robot::builtin(),
    );
    let mut obs = sim.observe();
    let n = (secs / sim.period()) as u64;
    for k in 0..n {
        let state = est.step(&obs.sensors);
        let cmd = Command {
            header: obs.sensors.header,
            v,
        };
        let plan = bal.step(&state, Some(&cmd));
        let out = mot.step(&MotionInput {
            header: obs.sensors.header,
            plan: Some(plan),
            measured: Some(state),
            v,
            foot_force: obs.sensors.foot_force,
        });
        obs = sim
            .step(&CycleInput {
                q: out.targets.q,
                qd: out.targets.qd,
                push: None,
            })
            .unwrap();
        let g = obs.truth;
        if k % 10 == 0 || g.fallen {
            println!("t={:.2} com=[{:.3} {:.3} {:.3}] trunk_quat=[{:.3} {:.3} {:.3}] ms.l={} st.l={} steps m={} e={} c_m=[{:.3} {:.3}] c_e=[{:.3} {:.3}] ff=[{:.0} {:.0}]",
                g.header.t, g.com[0], g.com[1], g.com[2], g.trunk_quat[1], g.trunk_quat[2], g.trunk_quat[3], out.state.lambda, state.lambda, out.state.steps, state.steps, out.state.c[0], out.state.c[2], state.c[0], state.c[2], obs.sensors.foot_force[0], obs.sensors.foot_force[1]);
        }
        if g.fallen {
            println!("FELL at {:.2}", g.header.t);
            break;
        }
    }
}

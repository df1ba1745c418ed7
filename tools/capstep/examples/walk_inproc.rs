//! Tuning harness: the pipeline's pure cores (estimator, balance layer,
//! motion) driving the rapier simulator in one process, without the bus, for
//! quick parameter sweeps. It is not the pipeline: the real thing is
//! `capstep launch`.
//!
//! `cargo run --release --example walk_inproc -- [open|closed] [VX VY VTHETA] [SECONDS]`
//!
//! Knobs (environment): simulator `KP`, `KD`, `MU` (friction), `ITER`
//! (solver iterations); balance `C`, `ALPHA`, `DELTA`, `TMIN`, `ZY` (lateral
//! ZMP bound), `ZXB`/`ZXF` (sagittal ZMP bounds); motion `XI`, `SH` (step
//! height), `H` (CoM height), `CF` (early-contact force), `GOAL_FROM_MOTION`
//! (place the swing foot from the motion pendulum); `FWD` (forward the
//! measured state by this latency, s); `PUSHES="t,x,y,z;..."` (N·s in W).
//! Output: `STEPS=1` prints one line per support exchange, else every
//! `EVERY` cycles (default 10); the last line sums up tracking errors, foot
//! tilt and slip, and λ disagreements.
use capstep_balance::controller::Balance;
use capstep_balance::layer::BalanceLayer;
use capstep_balance::params::Params as BalanceParams;
use capstep_estimator::{Estimator, Params as EstParams};
use capstep_interfaces::messages::Command;
use capstep_model::angle::yaw;
use capstep_model::robot::Robot;
use capstep_motion::{MotionCore, MotionInput, MotionParams};
use capstep_simulator::config::SimConfig;
use capstep_simulator::estimate_error::EstimateError;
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
    let envf = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let d0 = BalanceParams::default();
    let bp = BalanceParams {
        c: envf("C", d0.c),
        alpha: envf("ALPHA", d0.alpha),
        delta: envf("DELTA", d0.delta),
        t_min: envf("TMIN", d0.t_min),
        zmp_y: [-envf("ZY", 0.035), envf("ZY", 0.035)],
        zmp_x: [-envf("ZXB", 0.05), envf("ZXF", 0.07)],
        ..d0
    };
    let xi: f64 = std::env::var("XI")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.1);
    let mp = MotionParams {
        open_loop: open,
        xi: if open { 0.0 } else { xi },
        goal_from_measured: std::env::var("GOAL_FROM_MOTION").is_err(),
        step_height: envf("SH", 0.035),
        com_height: envf("H", 0.585),
        contact_force: envf("CF", 40.0),
        ..MotionParams::default()
    };
    let env = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let cfg = SimConfig {
        kp: env("KP", 400.0),
        kd: env("KD", 4.0),
        friction: env("MU", 1.0),
        solver_iterations: env("ITER", 4.0) as usize,
        ..SimConfig::default()
    };
    let mut sim = Sim::new(cfg, default_standing()).unwrap();
    let mut est = Estimator::new(
        Robot::builtin(),
        EstParams {
            velocity_window: envf("VW", 5.0) as usize,
            ..EstParams::default()
        },
    )
    .unwrap();
    let mut bal = BalanceLayer::new(Balance::new(bp).unwrap());
    let mut mot = MotionCore::new(
        mp,
        Balance::new(bp).unwrap(),
        sim.period(),
        Robot::builtin(),
    );
    let mut obs = sim.observe();
    let mut last_steps = 0;
    let mut prev_truth = obs.truth;
    let mut prev_true: Option<[f64; 2]> = None;
    let mut truth_c = [0.0f64; 4];
    let mut estimate = EstimateError::default();
    // PUSHES="t,x,y,z;t,x,y,z": impulses on the trunk, N·s in W.
    let pushes: Vec<(f64, [f64; 3])> = std::env::var("PUSHES")
        .unwrap_or_default()
        .split(';')
        .filter_map(|p| {
            let v: Vec<f64> = p.split(',').filter_map(|x| x.parse().ok()).collect();
            (v.len() == 4).then(|| (v[0], [v[1], v[2], v[3]]))
        })
        .collect();
    let mut err = [0.0f64; 4];
    let mut nerr = 0.0;
    let mut tilt_max: f64 = 0.0;
    let mut slip = [0.0f64; 2];
    let (mut mismatch, mut inner) = (0u32, 0u32);
    let mut prev_foot: Option<[[f64; 3]; 2]> = None;
    let n = (secs / sim.period()) as u64;
    for k in 0..n {
        let mut state = est.step(&obs.sensors);
        // FWD=L: forward the measured state by L s along the LIP (latency).
        let fwd = envf("FWD", 0.0);
        if fwd > 0.0 {
            for a in [0, 2] {
                let (x, v) = capstep_model::lip::propagate(bp.c, state.c[a], state.c[a + 1], fwd);
                state.c[a] = x;
                state.c[a + 1] = v;
            }
        }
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
        let t = obs.sensors.header.t;
        let push = pushes
            .iter()
            .find(|(at, _)| (t - at).abs() < 0.5 * sim.period())
            .map(|p| p.1);
        obs = sim
            .step(&CycleInput {
                q: out.targets.q,
                qd: out.targets.qd,
                tau: out.targets.tau,
                push,
            })
            .unwrap();
        let g = obs.truth;
        let prev_foot_now = Some(g.foot_pos);
        // Estimator error against cycle k's truth (the report's grade).
        estimate.observe(&prev_truth, Some(&state), None, sim.period());
        // The true hip centre in the estimator's support frame, for the trace.
        {
            let gt = &prev_truth;
            let sup = if state.lambda == -1 { 0 } else { 1 };
            let (sn, cs) = yaw(&gt.foot_quat[sup]).sin_cos();
            let d = [
                gt.trunk_pos[0] - gt.foot_pos[sup][0],
                gt.trunk_pos[1] - gt.foot_pos[sup][1],
            ];
            let c_true = [cs * d[0] + sn * d[1], -sn * d[0] + cs * d[1]];
            if let Some(prev) = prev_true {
                truth_c = [
                    c_true[0],
                    (c_true[0] - prev[0]) / sim.period(),
                    c_true[1],
                    (c_true[1] - prev[1]) / sim.period(),
                ];
            }
            prev_true = Some(c_true);
        }
        prev_truth = g;
        if out.state.lambda != state.lambda {
            mismatch += 1;
        }
        if out.inner_loop {
            inner += 1;
        }
        if out.state.lambda == state.lambda && g.header.t > 2.0 {
            for ((e, m), c) in err.iter_mut().zip(out.state.c).zip(state.c) {
                *e += m - c;
            }
            nerr += 1.0;
            let sup = if state.lambda == -1 { 0 } else { 1 };
            let q = g.foot_quat[sup];
            tilt_max = tilt_max.max(2.0 * (q[1] * q[1] + q[2] * q[2]).sqrt().asin());
            if let Some(prev) = prev_foot {
                slip[0] += g.foot_pos[sup][0] - prev[sup][0];
                slip[1] += g.foot_pos[sup][1] - prev[sup][1];
            }
        }
        prev_foot = prev_foot_now;
        if std::env::var("STEPS").is_ok() {
            if out.state.steps != last_steps {
                last_steps = out.state.steps;
                println!(
                    "t={:.2} step {} λ={} feet L=[{:.3} {:.3}] R=[{:.3} {:.3}] com=[{:.3} {:.3}] vel=[{:.3} {:.3}] c_e=[{:.3} {:.3} {:.3} {:.3}] λe={} F=[{:.3} {:.3}] z=[{:.3} {:.3}] T={:.3}",
                    g.header.t, out.state.steps, out.state.lambda, g.foot_pos[0][0], g.foot_pos[0][1], g.foot_pos[1][0], g.foot_pos[1][1],
                    g.com[0], g.com[1], g.com_vel[0], g.com_vel[1], state.c[0], state.c[1], state.c[2], state.c[3], state.lambda,
                    plan.f[0], plan.f[1], plan.z[0], plan.z[1], plan.t_step
                );
            }
            if g.fallen {
                println!("FELL at {:.2}", g.header.t);
                break;
            }
            continue;
        }
        if k % std::env::var("EVERY")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(10)
            == 0
            || g.fallen
        {
            println!("t={:.2} com=[{:.3} {:.3} {:.3}] trunk_quat=[{:.3} {:.3} {:.3}] ms.l={} st.l={} steps m={} e={} c_m=[{:.3} {:.3} {:.3} {:.3}] c_e=[{:.3} {:.3} {:.3} {:.3}] ff=[{:.0} {:.0}] T={:.3} z=[{:.3} {:.3}] pl={} c_t=[{:.3} {:.3} {:.3} {:.3}]",
                g.header.t, g.com[0], g.com[1], g.com[2], g.trunk_quat[1], g.trunk_quat[2], g.trunk_quat[3], out.state.lambda, state.lambda, out.state.steps, state.steps, out.state.c[0], out.state.c[1], out.state.c[2], out.state.c[3], state.c[0], state.c[1], state.c[2], state.c[3], obs.sensors.foot_force[0], obs.sensors.foot_force[1], plan.t_step, plan.z[0], plan.z[1], plan.lambda, truth_c[0], truth_c[1], truth_c[2], truth_c[3]);
        }
        if g.fallen {
            println!("FELL at {:.2}", g.header.t);
            break;
        }
    }
    let rms = estimate.finish().all.rms.unwrap_or([f64::NAN; 4]);
    println!(
        "estimator RMS error vs ground truth: cx {:.4} m, cy {:.4} m, ċx {:.4} m/s, ċy {:.4} m/s",
        rms[0], rms[2], rms[1], rms[3]
    );
    println!(
        "mean c_motion - c_measured = [{:.4} {:.4} {:.4} {:.4}], max support-foot tilt {:.3} rad, support-foot slip velocity [{:.4} {:.4}] m/s, λ mismatch {} cycles, inner loop {} cycles, steps {}",
        err[0] / nerr, err[1] / nerr, err[2] / nerr, err[3] / nerr, tilt_max, slip[0] / (nerr * sim.period()), slip[1] / (nerr * sim.period()), mismatch, inner, last_steps
    );
}

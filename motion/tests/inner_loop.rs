//! The paper's inner loop (Fig. 3) without physics: the motion core feeds its
//! own pendulum state to the balance law. It must walk: steps at the nominal
//! period, odometry following V, continuous joint targets within reach.

use capstep_balance::controller::Balance;
use capstep_balance::nominal::nominal;
use capstep_balance::params::Params;
use capstep_interfaces::messages::Header;
use capstep_model::robot::Robot;
use capstep_motion::{MotionCore, MotionInput, MotionParams};

const DT: f64 = 0.01;

/// The CoM in W from the motion state: support-foot odometry plus c.
fn com_world(s: &capstep_interfaces::messages::MotionState) -> [f64; 2] {
    let [x, y, yaw] = s.support_pose;
    let (sn, cs) = yaw.sin_cos();
    [x + cs * s.c[0] - sn * s.c[2], y + sn * s.c[0] + cs * s.c[2]]
}

struct Run {
    steps: u32,
    exchange_times: Vec<f64>,
    max_dq: f64,
    /// Largest CoM displacement in W from one cycle to the next, m.
    max_com_jump: f64,
    clamped: usize,
    support_pose: [f64; 3],
}

fn walk(v: [f64; 3], seconds: f64) -> Run {
    let params = MotionParams {
        open_loop: true,
        ..MotionParams::default()
    };
    let balance = Balance::new(Params::default()).unwrap();
    let mut core = MotionCore::new(params, balance, DT, Robot::builtin());
    let mut last_q: Option<[f64; 12]> = None;
    let mut last_com: Option<[f64; 2]> = None;
    let mut run = Run {
        steps: 0,
        exchange_times: vec![],
        max_dq: 0.0,
        max_com_jump: 0.0,
        clamped: 0,
        support_pose: [0.0; 3],
    };
    let n = (seconds / DT).round() as u64;
    for k in 0..n {
        let t = k as f64 * DT;
        let out = core.step(&MotionInput {
            header: Header { k, t, stamp_ns: 0 },
            v,
            ..MotionInput::default()
        });
        assert!(out.inner_loop);
        let q = out.targets.q.to_array();
        assert!(q.iter().all(|x| x.is_finite()), "cycle {k}: {q:?}");
        if let Some(prev) = last_q {
            let dq = q
                .iter()
                .zip(prev)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            run.max_dq = run.max_dq.max(dq);
        }
        last_q = Some(q);
        run.clamped += out.ik_clamped as usize;
        let com = com_world(&out.state);
        if let Some(prev) = last_com {
            let jump = (com[0] - prev[0]).hypot(com[1] - prev[1]);
            run.max_com_jump = run.max_com_jump.max(jump);
        }
        last_com = Some(com);
        if out.state.steps > run.steps {
            run.steps = out.state.steps;
            run.exchange_times.push(t);
        }
        run.support_pose = out.state.support_pose;
    }
    run
}

#[test]
fn walks_on_the_spot_at_the_nominal_step_period() {
    let run = walk([0.0; 3], 10.0);
    // Nominal step time 2τ, eq. (15): ≈ 0.5 s with the default α, δ, C.
    let t_step = nominal(&Params::default(), 1.0, [0.0; 3]).t_step;
    let periods: Vec<f64> = run.exchange_times.windows(2).map(|w| w[1] - w[0]).collect();
    // From standing, the first steps are transients; then the limit cycle,
    // seen at the 10 ms resolution of the control cycle.
    for p in &periods[3..] {
        assert!(
            (p - t_step).abs() <= 0.0101,
            "2τ = {t_step}, step periods {periods:?}"
        );
    }
    assert!(
        run.steps as f64 >= 10.0 / t_step - 2.0,
        "steps {}",
        run.steps
    );
    assert_eq!(run.clamped, 0, "IK clamped in the nominal walk");
    // Walking on the spot stays on the spot.
    assert!(
        run.support_pose[0].abs() < 0.05,
        "drift {:?}",
        run.support_pose
    );
    // Joint targets are continuous: no jump beyond a normal cycle's motion.
    assert!(run.max_dq < 0.08, "largest joint step {} rad", run.max_dq);
    // The CoM is continuous in W across support exchanges (re-expressed in
    // the new support frame, not moved): at most |ċ|·Δt per cycle.
    assert!(
        run.max_com_jump < 0.5 * DT,
        "CoM jump {} m",
        run.max_com_jump
    );
}

#[test]
fn odometry_follows_the_commanded_velocity() {
    for v in [[0.2, 0.0, 0.0], [-0.15, 0.0, 0.0], [0.0, 0.08, 0.0]] {
        let seconds = 10.0;
        let run = walk(v, seconds);
        let (x, y) = (run.support_pose[0], run.support_pose[1]);
        // Mean velocity after the start-up transient, within 20 %.
        let (vx, vy) = (x / seconds, y / seconds);
        let tol = |c: f64| 0.2 * c.abs() + 0.02;
        assert!((vx - v[0]).abs() < tol(v[0]), "V {v:?}: vx {vx}");
        assert!((vy - v[1]).abs() < tol(v[1]), "V {v:?}: vy {vy}");
        assert_eq!(run.clamped, 0, "V {v:?}: IK clamped");
        assert!(
            run.max_com_jump < 0.6 * DT,
            "V {v:?}: CoM jump {}",
            run.max_com_jump
        );
    }
}

#[test]
fn turning_changes_the_heading_at_the_commanded_rate() {
    let run = walk([0.0, 0.0, 0.3], 10.0);
    let rate = run.support_pose[2] / 10.0;
    assert!((rate - 0.3).abs() < 0.06, "heading rate {rate}");
}

/// Runs a core for 137 cycles, hands its published state to a new core, and
/// returns the largest joint-target difference between the two afterwards.
fn handover_difference(v: [f64; 3]) -> f64 {
    let params = MotionParams {
        open_loop: true,
        ..MotionParams::default()
    };
    let balance = || Balance::new(Params::default()).unwrap();
    let input = |k: u64| MotionInput {
        header: Header {
            k,
            t: k as f64 * DT,
            stamp_ns: 0,
        },
        v,
        ..MotionInput::default()
    };
    let mut a = MotionCore::new(params, balance(), DT, Robot::builtin());
    let mut published = None;
    for k in 0..137 {
        published = Some(a.step(&input(k)).state);
    }
    let mut b =
        MotionCore::from_state(params, balance(), DT, Robot::builtin(), &published.unwrap());
    let mut max_dq: f64 = 0.0;
    for k in 137..400 {
        let (qa, qb) = (a.step(&input(k)), b.step(&input(k)));
        assert_eq!(qb.targets.generation, qa.targets.generation + 1);
        let d = qa
            .targets
            .q
            .to_array()
            .iter()
            .zip(qb.targets.q.to_array())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        max_dq = max_dq.max(d);
        assert_eq!(qa.state.steps, qb.state.steps, "cycle {k}");
    }
    max_dq
}

#[test]
fn a_core_taking_over_from_the_published_state_continues_the_same_motion() {
    // Without turning the successor follows the same trajectory exactly.
    let d = handover_difference([0.15, 0.05, 0.0]);
    assert!(d < 1e-9, "largest joint difference {d} rad");
    // Turning: the balance law remembers the last step durations, which the
    // MotionState does not carry, so the successor differs slightly.
    let d = handover_difference([0.15, 0.0, 0.2]);
    assert!(d < 2e-3, "largest joint difference {d} rad");
}

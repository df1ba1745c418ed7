//! Open loop: started on the nominal state, the undisturbed walk in the
//! pendulum world is an exact limit cycle (z = 0, F = nominal, the same T
//! every step).

use capstep_balance::nominal::nominal;
use capstep_balance::pendulum_world::{nominal_start, PendulumWorld, Tick};
use capstep_balance::{Balance, Law, Params};

fn walk(p: &Params, v: [f64; 3], steps: usize) -> PendulumWorld {
    let b = Balance::new(*p).unwrap();
    let mut w = PendulumWorld::new(b, 0.01, 1, nominal_start(p, 1, v));
    assert_eq!(w.run_steps(v, steps), Tick::Walking);
    w
}

fn assert_exact_cycle(p: &Params, v: [f64; 3]) {
    let w = walk(p, v, 12);
    for (i, r) in w.steps.iter().enumerate() {
        let n = nominal(p, f64::from(r.lambda), v);
        let ctx = format!("{:?} V {v:?} step {i}: {r:?}", p.law);
        assert!((r.duration - n.t_step).abs() < 1e-9, "T {ctx}");
        assert!((r.f[0] - n.s[0]).abs() < 1e-9, "F_x {ctx}");
        assert!((r.f[1] - n.s[2]).abs() < 1e-9, "F_y {ctx}");
        assert!(r.z_max[0] < 1e-9 && r.z_max[1] < 1e-9, "z {ctx}");
        // the exchange happens at s
        assert!((r.c_exchange[0] - n.s[0]).abs() < 1e-9, "s_x {ctx}");
        assert!((r.c_exchange[1] - n.s[1]).abs() < 1e-9, "ṡ_x {ctx}");
        assert!((r.c_exchange[2] - n.s[2]).abs() < 1e-9, "s_y {ctx}");
        assert!((r.c_exchange[3] - n.s[3]).abs() < 1e-9, "ṡ_y {ctx}");
    }
}

#[test]
fn capstep_limit_cycle_sagittal_and_lateral() {
    let p = Params::default();
    for v in [
        [0.0, 0.0, 0.0],
        [0.3, 0.0, 0.0],
        [-0.15, 0.0, 0.0],
        [0.0, 0.05, 0.0],
        [0.0, -0.08, 0.0],
        [0.2, 0.04, 0.0],
    ] {
        assert_exact_cycle(&p, v);
    }
}

#[test]
fn paper_limit_cycle_without_lateral_velocity() {
    let p = Params {
        law: Law::Paper,
        ..Params::default()
    };
    for v in [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [-0.1, 0.0, 0.0]] {
        assert_exact_cycle(&p, v);
    }
}

#[test]
fn paper_sagittal_nominal_is_inconsistent_with_lateral_velocity() {
    // Eq. (15) takes τ from ξ, but the steps last τ_δ + τ_ξ: the paper's
    // nominal is not a z = 0 cycle when V_y ≠ 0 (capstep fixes this).
    let p = Params {
        law: Law::Paper,
        ..Params::default()
    };
    let v = [0.2, 0.1, 0.0];
    let w = walk(&p, v, 6);
    assert!(w.steps.iter().any(|r| r.z_max[0] > 1e-4));
}

#[test]
fn turning_converges_to_a_two_step_cycle_at_the_commanded_rate() {
    for law in [Law::Capstep, Law::Paper] {
        let p = Params {
            law,
            ..Params::default()
        };
        for v in [[0.0, 0.0, 0.3], [0.15, 0.0, -0.4], [0.1, 0.0, 0.2]] {
            let w = walk(&p, v, 40);
            let r = &w.steps;
            let k = r.len() - 4;
            // period 2: step k and k+2 alike, to the jitter of the 10 ms
            // control period (z is held over a tick). The paper law's
            // sagittal step (24) converges too slowly for 40 steps.
            let cycle_steps = if law == Law::Capstep { k..k + 2 } else { k..k };
            for i in cycle_steps {
                let (a, b) = (&r[i], &r[i + 2]);
                let ctx = format!("{law:?} {v:?} {a:?} {b:?}");
                assert!((a.duration - b.duration).abs() < 0.01 * a.duration, "{ctx}");
                assert!((a.f[0] - b.f[0]).abs() < 1e-3, "{ctx}");
                assert!((a.f[1] - b.f[1]).abs() < 0.01 * a.f[1].abs(), "{ctx}");
                assert!((a.f_theta - b.f_theta).abs() < 0.01 * v[2].abs(), "{ctx}");
            }
            // heading rate over the last 20 steps
            let a = &r[r.len() - 21];
            let b = &r[r.len() - 1];
            let t: f64 = r[r.len() - 20..].iter().map(|s| s.duration).sum();
            let rate = (b.foot[2] - a.foot[2]) / t;
            assert!(
                (rate - v[2]).abs() < 0.03 * v[2].abs(),
                "{law:?} {v:?}: rate {rate}"
            );
        }
    }
}

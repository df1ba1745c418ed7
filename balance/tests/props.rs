//! Property tests: any input, however invalid, never panics and never yields
//! a non-finite output; valid input respects the robot's bounds.

use capstep_balance::eval::eval_line;
use capstep_balance::{Balance, BalanceInput, Law, Params};
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -2.0..2.0f64,
        1 => -1e6..1e6f64,
        1 => prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::MAX),
            Just(-f64::MAX),
            Just(f64::MIN_POSITIVE),
            Just(0.0),
            Just(-0.0),
            Just(1e300),
        ],
    ]
}

fn input() -> impl Strategy<Value = BalanceInput> {
    (
        prop::array::uniform4(any_f64()),
        prop_oneof![4 => prop_oneof![Just(1i8), Just(-1i8)], 1 => any::<i8>()],
        prop::array::uniform3(any_f64()),
        prop::option::of(any_f64()),
    )
        .prop_map(|(c, lambda, v, elapsed)| BalanceInput {
            c,
            lambda,
            v,
            elapsed,
        })
}

/// Valid parameter sets over wide ranges, both laws.
fn params() -> impl Strategy<Value = Params> {
    (
        (1e-2..1e3f64, 1e-4..1.0f64, 1e-3..10.0f64, 0.0..10.0f64),
        (0.0..1.0f64, 0.0..1.0f64, 1e-3..1.0f64, 1e-3..10.0f64),
        (0.0..2.0f64, any::<bool>(), 1e-3..5.0f64),
    )
        .prop_map(
            |((c, alpha, kd, ko), (zi, zo, reach, sep), (t_min, paper, t_max))| {
                let delta = alpha * (1.0 + kd);
                Params {
                    c,
                    alpha,
                    delta,
                    omega: delta * (1.0 + ko),
                    zmp_y: [-zo * alpha, zi * alpha * 0.99],
                    step_x: [-reach, reach],
                    step_y: [0.0, sep],
                    t_min,
                    t_max,
                    law: if paper { Law::Paper } else { Law::Capstep },
                    ..Params::default()
                }
            },
        )
}

fn finite(o: &capstep_balance::BalanceOutput) -> bool {
    o.is_finite()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn any_input_gives_finite_output(inputs in prop::collection::vec(input(), 1..6)) {
        for law in [Law::Paper, Law::Capstep] {
            let mut b = Balance::new(Params { law, ..Params::default() }).unwrap();
            for i in &inputs {
                let o = b.step(*i);
                prop_assert!(finite(&o), "{i:?} -> {o:?}");
                prop_assert!(o.t_used >= 0.0);
                prop_assert!(o.lambda == 1 || o.lambda == -1);
            }
        }
    }

    #[test]
    fn valid_input_respects_the_bounds(
        c in prop::array::uniform4(-1.0..1.0f64),
        lambda in prop_oneof![Just(1i8), Just(-1i8)],
        v in prop::array::uniform3(-1.0..1.0f64),
        elapsed in prop::option::of(0.0..2.0f64),
        p in params(),
    ) {
        p.validate().unwrap();
        let mut b = Balance::new(p).unwrap();
        let o = b.step(BalanceInput { c, lambda, v, elapsed });
        prop_assert!(o.valid && finite(&o), "{o:?}");
        let eps = 1e-9;
        prop_assert!(o.z[0] >= p.zmp_x[0] - eps && o.z[0] <= p.zmp_x[1] + eps);
        // lateral bound mirrored by λ
        let zy = f64::from(lambda) * o.z[1];
        prop_assert!(zy >= p.zmp_y[0] - eps && zy <= p.zmp_y[1] + eps, "{o:?}");
        prop_assert!(o.f[0] >= p.step_x[0] - eps && o.f[0] <= p.step_x[1] + eps);
        prop_assert!(o.f_theta.abs() <= p.theta_max + eps);
        prop_assert!(o.v[0].abs() <= p.vx_max && o.v[1].abs() <= p.vy_max);
        if let Some(e) = elapsed {
            prop_assert!(o.t_used >= p.t_min - e - eps);
        }
        if let Some(t) = o.t {
            prop_assert!(t >= 0.0);
        }
    }

    #[test]
    fn eval_line_never_panics(s in ".{0,200}") {
        let _ = eval_line(&s);
    }

    #[test]
    fn eval_line_numbers_never_panic(
        c in prop::array::uniform4(-1e300..1e300f64),
        v in prop::array::uniform3(-1e300..1e300f64),
        alpha in -1.0..1.0f64,
    ) {
        let line = format!(
            r#"{{"params": {{"alpha": {alpha}}}, "v": {v:?}, "lambda": 1, "com": {c:?}}}"#
        );
        if let Ok(out) = eval_line(&line) {
            prop_assert!(!out.contains("NaN") && !out.contains("inf"), "{out}");
        }
    }
}

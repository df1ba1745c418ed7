//! One balance cycle: `Balance::step` (the nominal state cached across
//! cycles with the same λ and V, as in the running pipeline) and the pure
//! `controller::cycle` (everything recomputed), for a pushed CoM state while
//! walking with V = (0.2, 0.05, 0.2).

use std::hint::black_box;

use capstep_balance::controller::cycle;
use capstep_balance::pendulum_world::nominal_start;
use capstep_balance::{Balance, BalanceInput, Law, Params};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    for law in [Law::Capstep, Law::Paper] {
        let p = Params {
            law,
            ..Params::default()
        };
        let v = [0.2, 0.05, 0.2];
        let mut com = nominal_start(&p, 1, v);
        com[3] -= 0.1; // a push: no exchange at z_y = 0 shortcut
        com[2] -= 0.01;
        let mut b = Balance::new(p).expect("default parameters are valid");
        let input = BalanceInput {
            c: com,
            lambda: 1,
            v,
            elapsed: Some(0.1),
        };
        c.bench_function(&format!("balance_cycle/{law:?}"), |bch| {
            bch.iter(|| b.step(black_box(input)))
        });
        c.bench_function(&format!("balance_cycle_uncached/{law:?}"), |bch| {
            bch.iter(|| cycle(black_box(&p), black_box(&input)))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

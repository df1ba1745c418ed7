//! Cost of the held robot's simulation: one physics step (rapier, 4 solver
//! substeps by default) and one control cycle (10 physics steps at 1 kHz /
//! 100 Hz plus the sensor and ground-truth readout).

use capstep_simulator::{sim::default_standing, CycleInput, Sim, SimConfig};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn held_sim(solver_iterations: usize) -> Sim {
    let cfg = SimConfig {
        solver_iterations,
        ..SimConfig::default()
    };
    let mut sim = Sim::new(cfg, default_standing()).expect("the shared robot loads");
    // Settle on the ground first.
    let hold = CycleInput {
        q: sim.standing(),
        ..Default::default()
    };
    for _ in 0..50 {
        sim.step(&hold).expect("finite targets");
    }
    sim
}

fn physics(c: &mut Criterion) {
    for iterations in [4, 1] {
        let mut sim = held_sim(iterations);
        c.bench_function(&format!("physics_step_{iterations}_substeps"), |b| {
            b.iter(|| sim.physics_step())
        });
    }
    let mut sim = held_sim(4);
    let hold = CycleInput {
        q: sim.standing(),
        ..Default::default()
    };
    c.bench_function("control_cycle_10_steps", |b| {
        b.iter(|| black_box(sim.step(black_box(&hold)).expect("finite targets")))
    });
}

criterion_group!(benches, physics);
criterion_main!(benches);

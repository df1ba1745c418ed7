//! Solver settings against cost and contact fidelity (the speed issue's
//! ablation). For each `physics_hz:substeps:pgs` given on the command line
//! (default: a fixed list) it prints, as one JSON line:
//! - `step_us`: median wall time of one physics step, held standing;
//! - `cost_per_sim_s_ms`: that times the physics rate;
//! - `slide_mm`, `turn_mrad`, `sink_mm`: a sole carrying the whole robot
//!   (the maneuver of `a_loaded_sole_neither_sinks_nor_slides_nor_turns`),
//!   worst over 4 s after 1 s of settling;
//! - `drift_mm`: trunk drift of a 30 s held stand.
//!
//! `cargo run --release -p capstep-simulator --example solver_sweep -- 1000:4:4 1000:1:16`

use std::time::Instant;

use capstep_interfaces::Legs;
use capstep_simulator::{sim::default_standing, CycleInput, Sim, SimConfig};

fn cfg(physics_hz: f64, substeps: usize, pgs: usize) -> SimConfig {
    SimConfig {
        kp: 1500.0,
        kd: 10.0,
        control_hz: 200.0,
        physics_hz,
        solver_iterations: substeps,
        pgs_iterations: pgs,
        ..SimConfig::default()
    }
}

fn held(q: Legs) -> CycleInput {
    CycleInput {
        q,
        ..Default::default()
    }
}

fn step_cost(c: &SimConfig) -> f64 {
    let mut sim = Sim::new(c.clone(), default_standing()).expect("robot");
    let h = held(sim.standing());
    for _ in 0..100 {
        sim.step(&h).expect("finite");
    }
    let mut t: Vec<f64> = (0..3000)
        .map(|_| {
            let s = Instant::now();
            sim.physics_step();
            s.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn loaded_sole(c: &SimConfig) -> (f64, f64, f64) {
    let mut sim = Sim::new(c.clone(), default_standing()).expect("robot");
    let end = capstep_simulator::stance::onto_left_sole(&mut sim).expect("finite");
    let d = capstep_simulator::stance::hold_left_sole(&mut sim, end, 800).expect("finite");
    (d.slide * 1e3, d.turn * 1e3, d.sink * 1e3)
}

fn stand_drift(c: &SimConfig) -> f64 {
    let mut sim = Sim::new(c.clone(), default_standing()).expect("robot");
    let h = held(sim.standing());
    let p0 = sim.observe().truth.trunk_pos;
    let mut worst = 0.0f64;
    for _ in 0..(30.0 * c.control_hz) as usize {
        let p = sim.step(&h).expect("finite").truth.trunk_pos;
        worst = worst.max(((p[0] - p0[0]).powi(2) + (p[1] - p0[1]).powi(2)).sqrt());
    }
    worst * 1e3
}

fn main() {
    let mut specs: Vec<String> = std::env::args().skip(1).collect();
    if specs.is_empty() {
        specs = [
            "1000:4:4",
            "1000:1:4",
            "1000:1:8",
            "1000:1:16",
            "1000:2:4",
            "500:2:4",
            "500:1:8",
        ]
        .map(String::from)
        .to_vec();
    }
    for s in specs {
        let v: Vec<&str> = s.split(':').collect();
        let (hz, sub, pgs) = (
            v[0].parse::<f64>().expect("hz"),
            v[1].parse::<usize>().expect("substeps"),
            v[2].parse::<usize>().expect("pgs"),
        );
        let c = cfg(hz, sub, pgs);
        let us = step_cost(&c);
        let (slide, turn, sink) = loaded_sole(&c);
        let drift = stand_drift(&c);
        println!(
            "{{\"physics_hz\":{hz},\"substeps\":{sub},\"pgs\":{pgs},\"step_us\":{us:.1},\
             \"cost_per_sim_s_ms\":{:.1},\"slide_mm\":{slide:.3},\"turn_mrad\":{turn:.3},\
             \"sink_mm\":{sink:.3},\"drift_mm\":{drift:.2}}}",
            us * hz / 1e3
        );
    }
}

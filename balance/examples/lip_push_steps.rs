//! Steps each push of the closed-loop test needs to return to the limit
//! cycle (F and T within 1 % of nominal; the pushed step counts as the
//! first), capstep law, pendulum world, walking on the spot, right-foot
//! support. Push magnitude by direction: the ellipse through 0.4 m/s
//! sagittal, 0.3 m/s outward, 0.2 m/s inward. In brackets: steps until the
//! lateral footstep F_y alone is nominal. "fell" when not absorbed.
//!
//! `cargo run --release -p capstep-balance --example lip_push_steps [vx vy vθ]`

use capstep_balance::push::{directions, phases, run, Trial};
use capstep_balance::Params;

fn magnitude(dir: f64) -> f64 {
    let lateral = if dir.sin() >= 0.0 { 0.3 } else { 0.2 };
    1.0 / ((dir.cos() / 0.4).powi(2) + (dir.sin() / lateral).powi(2)).sqrt()
}

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let v = [0, 1, 2].map(|i| args.get(i).copied().unwrap_or(0.0));
    let p = Params::default();
    println!("\n### Steps to recover, law `capstep`, V = {v:?}\n");
    print!("| direction | Δv m/s |");
    for ph in phases() {
        print!(" {ph:.1} |");
    }
    println!("\n|---|---|{}", "---|".repeat(phases().len()));
    for (i, dir) in directions().into_iter().enumerate() {
        let dv = magnitude(dir);
        print!("| {:.1}° | {dv:.3} |", i as f64 * 22.5);
        for phase in phases() {
            let o = run(
                &p,
                &Trial {
                    v,
                    lambda: 1,
                    phase,
                    dir,
                    dv,
                },
            );
            match (o.steps, o.lateral_steps) {
                (Some(s), Some(l)) if !o.fallen => print!(" {s} ({l}) |"),
                _ => print!(" fell |"),
            }
        }
        println!();
    }
}

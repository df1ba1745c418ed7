//! The ideal pendulum's grades of paper-fig5's pushes: the ceiling of the
//! gait issue's target 3 for this balance law and these parameters.
//!
//! paper-fig5 pushes the 13.5 kg robot by 3 N·s sideways and 6 N·s forward
//! while it walks on the spot; `scripts/fig5-phases.sh` shifts each push over
//! 12 phases of the step and the simulator grades it: the steps after the
//! push until two consecutive footsteps are within 10 % of the last ones
//! before it, in step vector and step time (`simulator/src/evaluate.rs`).
//! Here the same pushes (Δv = J / m) hit the pendulum world (`PendulumWorld`:
//! the LIP of eq. (9), exact, instant exchange) at 12 phases of a step on
//! either foot, and are graded by the same rule. Lateral pushes are outward
//! on one foot and inward on the other.
//!
//! `cargo run --release -p capstep-balance --example lip_fig5_grades [mass_kg]`

use capstep_balance::grade::{fig5_grade, What};
use capstep_balance::nominal::nominal;
use capstep_balance::Params;

fn main() {
    let mass: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(13.5);
    let p = Params::default();
    let v = [0.0; 3];
    let t_step = nominal(&p, 1.0, v).t_step;
    let cases = [
        ("lateral outward", 3.0, std::f64::consts::FRAC_PI_2),
        ("lateral inward", 3.0, -std::f64::consts::FRAC_PI_2),
        ("sagittal forward", 6.0, 0.0),
    ];
    println!("pendulum world, Params::default(), m = {mass} kg, nominal step {t_step:.3} s");
    println!("| push | Δv m/s | graded by | steps at 12 phases (0, 1/12, ... of the step) |");
    println!("| --- | --- | --- | --- |");
    let whats = [
        ("step and time", What::Both),
        ("step only", What::Footstep),
        ("time only", What::Time),
        ("apex (the paper's)", What::Apex),
    ];
    for ((name, impulse, dir), (by, what)) in cases
        .iter()
        .flat_map(|c| whats.iter().map(move |w| (*c, *w)))
    {
        let dv = impulse / mass;
        let grades: Vec<String> = (0..12)
            .map(
                |i| match fig5_grade(&p, i as f64 / 12.0 * t_step, dir, dv, what) {
                    Ok(g) => g.map_or("–".to_owned(), |g| g.to_string()),
                    Err(_) => "fell".to_owned(),
                },
            )
            .collect();
        println!("| {name} | {dv:.3} | {by} | {} |", grades.join(", "));
    }
}

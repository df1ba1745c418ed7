//! Push maps of both laws in the pendulum world: for 16 directions × 10
//! phases of a step, the largest CoM velocity change (m/s) absorbed, by
//! bisection to 0.01 m/s, capped at 1.5 m/s. Walking on the spot (V = 0),
//! right-foot support (λ = +1), ZMP bounded to the foot, steps to the reach.
//!
//! `cargo run --release -p capstep-balance --example lip_push_map [vx vy vθ]`
//!
//! `LIP_PUSH_PARAMS='{"t_max": 0.6}'` overrides parameters (JSON, config
//! names); `LIP_PUSH_LAWS=capstep` restricts the laws.

mod common;

use capstep_balance::push::{directions, largest_absorbed, phases, Trial};
use capstep_balance::{Law, Params};

fn direction_name(i: usize) -> String {
    let deg = i as f64 * 22.5;
    let name = match i {
        0 => " forward",
        4 => " outward",
        8 => " backward",
        12 => " inward",
        _ => "",
    };
    format!("{deg:.1}°{name}")
}

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let v = [
        args.first().copied().unwrap_or(0.0),
        args.get(1).copied().unwrap_or(0.0),
        args.get(2).copied().unwrap_or(0.0),
    ];
    let base: Params = common::params_from_env();
    let laws = std::env::var("LIP_PUSH_LAWS").unwrap_or_else(|_| "paper,capstep".into());
    for law in [Law::Paper, Law::Capstep] {
        if !laws.contains(&format!("{law:?}").to_lowercase()) {
            continue;
        }
        let p = Params { law, ..base };
        if let Err(e) = p.validate() {
            eprintln!("{e}");
            std::process::exit(2);
        }
        println!("\n### Push map, law `{law:?}`, V = {v:?}\n");
        print!("| direction \\ phase |");
        for ph in phases() {
            print!(" {ph:.1} |");
        }
        println!(" min |");
        print!("|---|");
        for _ in phases() {
            print!("---|");
        }
        println!("---|");
        let mut overall = f64::INFINITY;
        for (i, dir) in directions().into_iter().enumerate() {
            print!("| {} |", direction_name(i));
            let mut row_min = f64::INFINITY;
            for phase in phases() {
                let base = Trial {
                    v,
                    lambda: 1,
                    phase,
                    dir,
                    dv: 0.0,
                };
                let dv = largest_absorbed(&p, base, 1.5, 0.01);
                row_min = row_min.min(dv);
                print!(" {dv:.2} |");
            }
            overall = overall.min(row_min);
            println!(" {row_min:.2} |");
        }
        println!("\nSmallest over all directions and phases: {overall:.2} m/s");
    }
}

//! The lateral capturability bound (`capturability`) at the push map's
//! phases, walking on the spot, against what capstep's law absorbs in the
//! pendulum world: the largest lateral push, m/s, inward and outward.
//!
//! `cargo run --release -p capstep-balance --example lip_lateral_limit`
//!
//! `LIP_PUSH_PARAMS='{"t_min": 0.2}'` overrides parameters (JSON, config names).

mod common;

use capstep_balance::capturability::{lateral_limit, Side, MAX_STEPS};
use capstep_balance::nominal::nominal;
use capstep_balance::push::{largest_absorbed, pushed_world, Trial};
use capstep_balance::Params;
use std::f64::consts::FRAC_PI_2;

const PHASES: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

fn main() {
    let p: Params = common::params_from_env();
    if let Err(e) = p.validate() {
        eprintln!("{e}");
        std::process::exit(2);
    }
    let t_step = nominal(&p, 1.0, [0.0; 3]).t_step;
    println!(
        "t_min {} s, zmp_y {:?} m, step_y {:?} m, C {} 1/s, nominal step {:.3} s\n",
        p.t_min, p.zmp_y, p.step_y, p.c, t_step
    );
    print!("| push | bound |");
    for ph in PHASES {
        print!(" {:.0} % |", ph * 100.0);
    }
    println!(" min |\n|---|---|---|---|---|---|---|---|");
    for (side, dir) in [(Side::Inward, -FRAC_PI_2), (Side::Outward, FRAC_PI_2)] {
        let trial = |phase| Trial {
            v: [0.0; 3],
            lambda: 1,
            phase,
            dir,
            dv: 0.0,
        };
        // The world pushes at its first tick at or after phase × T: each
        // bound is taken at that time since the exchange.
        let at =
            PHASES.map(|ph| pushed_world(&p, &trial(ph)).map_or(ph * t_step, |(w, _)| w.elapsed));
        let rows = [
            "any law, 1 step",
            "any law, any steps",
            "capstep's law (pendulum world)",
        ];
        let value = |row: usize, i: usize| match row {
            0 => lateral_limit(&p, at[i], side, 1, 2.0, 1e-3),
            1 => lateral_limit(&p, at[i], side, MAX_STEPS, 2.0, 1e-3),
            _ => largest_absorbed(&p, trial(PHASES[i]), 1.5, 0.005),
        };
        for (row, name) in rows.iter().enumerate() {
            print!("| {side:?} | {name} |");
            let mut min = f64::INFINITY;
            for i in 0..PHASES.len() {
                let v = value(row, i);
                min = min.min(v);
                print!(" {v:.2} |");
            }
            println!(" {min:.2} |");
        }
    }
}

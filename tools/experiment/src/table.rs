//! The push map as markdown tables (pure), and the references it is set
//! against.
//!
//! Inward/outward: every push comes while the **left** foot supports (see
//! [`super::trial`]), so "left" (+y) pushes the CoM towards and over the
//! support foot — **inward** — and "right" (−y) away from it, to the side of
//! the swinging right foot — **outward**.

use std::fmt::Write;

use super::map::{Cell, PushMap};

/// One reference: a direction of the map and what the paper and IHMC's
/// Atlas tests survived, m/s.
pub struct Reference {
    pub direction: &'static str,
    pub label: &'static str,
    /// The paper (§IX): 3 N·s lateral, 6 N·s sagittal, on its 13.5 kg robot.
    pub paper: f64,
    /// Atlas in IHMC's push-recovery tests.
    pub atlas: f64,
}

pub const REFERENCES: [Reference; 4] = [
    Reference {
        direction: "forward",
        label: "forward",
        paper: 6.0 / 13.5,
        atlas: 0.8,
    },
    Reference {
        direction: "backward",
        label: "backward",
        paper: 6.0 / 13.5,
        atlas: 0.8,
    },
    Reference {
        direction: "left",
        label: "left = inward",
        paper: 3.0 / 13.5,
        atlas: 0.3,
    },
    Reference {
        direction: "right",
        label: "right = outward",
        paper: 3.0 / 13.5,
        atlas: 0.6,
    },
];

/// A cell as text: "Δv (steps to recover)"; "–" when the survived push was
/// not graded recovered within the run; "≥" when nothing tried fell.
pub fn cell_text(c: &Cell) -> String {
    if c.trials.is_empty() && c.errors > 0 {
        return "error".to_owned();
    }
    let ge = if c.capped { "≥" } else { "" };
    let steps = match (c.max_dv > 0.0, c.steps_to_recover) {
        (false, _) => String::new(),
        (true, Some(n)) if c.recovered => format!(" ({n})"),
        (true, _) => " (–)".to_owned(),
    };
    let err = if c.errors > 0 {
        format!(" [{} err]", c.errors)
    } else {
        String::new()
    };
    format!("{ge}{:.2}{steps}{err}", c.max_dv)
}

fn cells_of<'a>(map: &'a PushMap, gait: &'a str) -> impl Iterator<Item = &'a Cell> + 'a {
    map.cells.iter().filter(move |c| c.gait.name == gait)
}

/// Smallest and largest Δv over the phases of one gait and direction.
pub fn range(map: &PushMap, gait: &str, direction: &str) -> Option<(f64, f64)> {
    cells_of(map, gait)
        .filter(|c| c.direction.name == direction)
        .map(|c| c.max_dv)
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((f64::min(lo, v), f64::max(hi, v))),
        })
}

/// The map's tables (one per gait, directions × phases) and the references.
pub fn markdown(map: &PushMap) -> String {
    let mut out = String::new();
    let mut gaits: Vec<_> = map.cells.iter().map(|c| c.gait).collect();
    gaits.dedup();
    for g in &gaits {
        let [vx, vy, vt] = g.v;
        let _ = writeln!(
            out,
            "\n#### Gait `{}`: V = ({vx}, {vy}, {vt}) — largest Δv survived, m/s (steps to recover)\n",
            g.name
        );
        let _ = write!(out, "| direction \\ phase |");
        for p in &map.phases {
            let _ = write!(out, " {:.0} % |", p * 100.0);
        }
        let _ = writeln!(out, " min |");
        let _ = writeln!(out, "|---|{}---|", "---|".repeat(map.phases.len()));
        let mut dirs: Vec<_> = cells_of(map, g.name).map(|c| c.direction).collect();
        dirs.dedup();
        for d in dirs {
            let row: Vec<&Cell> = cells_of(map, g.name).filter(|c| c.direction == d).collect();
            let _ = write!(out, "| {} ({:.0}°) |", d.name, d.deg);
            for c in &row {
                let _ = write!(out, " {} |", cell_text(c));
            }
            let min = row.iter().map(|c| c.max_dv).fold(f64::INFINITY, f64::min);
            let _ = writeln!(out, " {min:.2} |");
        }
    }
    let _ = writeln!(
        out,
        "\n#### Against the references (Δv, m/s; min–max over the phases; pushes during left-foot support)\n"
    );
    let _ = write!(out, "| direction | paper | Atlas (IHMC) |");
    for g in &gaits {
        let _ = write!(out, " `{}` |", g.name);
    }
    let _ = writeln!(out, "\n|---|---|---|{}", "---|".repeat(gaits.len()));
    for r in &REFERENCES {
        let _ = write!(out, "| {} | {:.2} | {:.2} |", r.label, r.paper, r.atlas);
        for g in &gaits {
            match range(map, g.name, r.direction) {
                Some((lo, hi)) => {
                    let _ = write!(out, " {lo:.2}–{hi:.2} |");
                }
                None => {
                    let _ = write!(out, " — |");
                }
            }
        }
        let _ = writeln!(out);
    }
    let trials: usize = map.cells.iter().map(|c| c.trials.len()).sum();
    let _ = writeln!(
        out,
        "\n{} cells, {trials} trials, bisection on [0, {}] m/s to {} m/s, m = {} kg, {} jobs, {:.0} s wall; launch file {}{}.",
        map.cells.len(),
        map.bracket_max,
        map.resolution,
        map.mass_kg,
        map.jobs,
        map.wall_s,
        map.launch_file,
        map.commit.as_deref().map(|c| format!(", commit {c}")).unwrap_or_default()
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trial::{TrialOutcome, DIRECTIONS, GAITS};

    fn cell(d: usize, phase: f64, max_dv: f64, steps: Option<usize>) -> Cell {
        Cell {
            gait: GAITS[0],
            direction: DIRECTIONS[d],
            phase,
            max_dv,
            capped: false,
            recovered: steps.is_some(),
            steps_to_recover: steps,
            errors: 0,
            trials: vec![TrialOutcome {
                dv: max_dv,
                fell: false,
                push_at: Some(3.2),
                momentum_change: None,
                recovered: steps.is_some(),
                steps_to_recover: steps,
                wall_s: 1.0,
                sim_s: 8.0,
            }],
        }
    }

    fn map(cells: Vec<Cell>) -> PushMap {
        PushMap {
            launch_file: "launch.toml".into(),
            commit: Some("abc".into()),
            mass_kg: 13.5,
            bracket_max: 1.28,
            resolution: 0.02,
            phases: vec![0.3, 0.7],
            jobs: 2,
            wall_s: 10.0,
            cells,
        }
    }

    #[test]
    fn tables_list_every_cell_and_the_per_direction_range() {
        let m = map(vec![
            cell(2, 0.3, 0.24, Some(2)),
            cell(2, 0.7, 0.36, None),
            cell(6, 0.3, 0.50, Some(1)),
            cell(6, 0.7, 0.62, Some(3)),
        ]);
        let t = markdown(&m);
        assert!(
            t.contains("| direction \\ phase | 30 % | 70 % | min |"),
            "{t}"
        );
        assert!(
            t.contains("| left (90°) | 0.24 (2) | 0.36 (–) | 0.24 |"),
            "{t}"
        );
        assert!(
            t.contains("| right (270°) | 0.50 (1) | 0.62 (3) | 0.50 |"),
            "{t}"
        );
        // Paper lateral 3 / 13.5 = 0.22, Atlas inward 0.3 / outward 0.6.
        assert!(
            t.contains("| left = inward | 0.22 | 0.30 | 0.24–0.36 |"),
            "{t}"
        );
        assert!(
            t.contains("| right = outward | 0.22 | 0.60 | 0.50–0.62 |"),
            "{t}"
        );
        assert!(t.contains("| forward | 0.44 | 0.80 | — |"), "{t}");
        assert_eq!(range(&m, "spot", "right"), Some((0.50, 0.62)));
    }

    #[test]
    fn cell_text_marks_caps_and_errors() {
        let mut c = cell(0, 0.5, 1.26, Some(4));
        c.capped = true;
        assert_eq!(cell_text(&c), "≥1.26 (4)");
        let mut c = cell(0, 0.5, 0.0, None);
        assert_eq!(cell_text(&c), "0.00");
        c.trials.clear();
        c.errors = 2;
        assert_eq!(cell_text(&c), "error");
    }
}

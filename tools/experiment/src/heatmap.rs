//! The push map as a heat-map PNG: one panel per gait, directions × phases,
//! each cell coloured by the largest Δv survived (red 0 → yellow → green at
//! the map's largest value) and labelled with it.

use std::path::Path;

use anyhow::anyhow;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::map::{Cell, PushMap};

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSansMono.ttf");
const FAMILY: &str = "sans-serif";

/// Pixel size of one panel's cell and margins.
const CELL: (i32, i32) = (84, 44);
const LEFT: i32 = 150;
const TOP: i32 = 60;

fn register_font() -> anyhow::Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    ok.then_some(())
        .ok_or_else(|| anyhow!("the built-in font does not load"))
}

/// Red (0) → yellow (0.5) → green (1) for `x` in [0, 1].
pub fn colour(x: f64) -> RGBColor {
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp =
        |a: u8, b: u8, t: f64| (f64::from(a) + (f64::from(b) - f64::from(a)) * t).round() as u8;
    let (a, b, t) = if x < 0.5 {
        ((215, 48, 39), (254, 224, 139), 2.0 * x)
    } else {
        ((254, 224, 139), (26, 152, 80), 2.0 * x - 1.0)
    };
    RGBColor(lerp(a.0, b.0, t), lerp(a.1, b.1, t), lerp(a.2, b.2, t))
}

/// The picture's size for `map`, pixels.
pub fn size(map: &PushMap) -> (u32, u32) {
    let (gaits, dirs) = shape(map);
    let w = panel_width(map) * gaits.max(1) as i32;
    let h = TOP + CELL.1 * dirs as i32 + 80;
    (w as u32, h as u32)
}

fn shape(map: &PushMap) -> (usize, usize) {
    let mut g: Vec<&str> = map.cells.iter().map(|c| c.gait.name).collect();
    g.dedup();
    let mut d: Vec<&str> = map.cells.iter().map(|c| c.direction.name).collect();
    d.sort_unstable();
    d.dedup();
    (g.len(), d.len())
}

/// The scale's top: the largest Δv of the map (at least its resolution).
pub fn scale_max(map: &PushMap) -> f64 {
    map.cells
        .iter()
        .map(|c| c.max_dv)
        .fold(map.resolution, f64::max)
}

/// Width of one gait's panel, pixels (room for its title).
fn panel_width(map: &PushMap) -> i32 {
    (LEFT + CELL.0 * map.phases.len() as i32 + 30).max(560)
}

/// Top-left pixel of the cell of direction row `row`, phase column `col`, in panel `panel`.
pub fn cell_origin(map: &PushMap, panel: usize, row: usize, col: usize) -> (i32, i32) {
    let pw = panel_width(map);
    (
        panel as i32 * pw + LEFT + CELL.0 * col as i32,
        TOP + CELL.1 * row as i32,
    )
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draws `map` on `root` (of [`size`]).
pub fn draw_on<DB: DrawingBackend>(map: &PushMap, root: &DrawingArea<DB, Shift>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    register_font()?;
    root.fill(&WHITE)?;
    let top = scale_max(map);
    let mut gaits: Vec<_> = map.cells.iter().map(|c| c.gait).collect();
    gaits.dedup();
    let text = |s: u32| (FAMILY, s).into_font().color(&BLACK);
    for (panel, g) in gaits.iter().enumerate() {
        let cells: Vec<&Cell> = map.cells.iter().filter(|c| c.gait == *g).collect();
        let mut dirs: Vec<_> = cells.iter().map(|c| c.direction).collect();
        dirs.dedup();
        let (x0, _) = cell_origin(map, panel, 0, 0);
        root.draw(&Text::new(
            format!(
                "{}: V = ({}, {}, {}), largest Δv survived, m/s",
                g.name, g.v[0], g.v[1], g.v[2]
            ),
            (x0 - LEFT + 10, 14),
            text(15),
        ))?;
        for (row, d) in dirs.iter().enumerate() {
            let (_, y) = cell_origin(map, panel, row, 0);
            root.draw(&Text::new(
                format!("{} {:.0}°", d.name, d.deg),
                (x0 - LEFT + 6, y + CELL.1 / 2 - 7),
                text(13),
            ))?;
            for (col, p) in map.phases.iter().enumerate() {
                let (x, y) = cell_origin(map, panel, row, col);
                let Some(c) = cells.iter().find(|c| c.direction == *d && c.phase == *p) else {
                    continue;
                };
                root.draw(&Rectangle::new(
                    [(x, y), (x + CELL.0 - 2, y + CELL.1 - 2)],
                    colour(c.max_dv / top).filled(),
                ))?;
                let label = super::table::cell_text(c);
                root.draw(&Text::new(label, (x + 6, y + CELL.1 / 2 - 7), text(13)))?;
            }
        }
        let (_, yb) = cell_origin(map, panel, dirs.len(), 0);
        for (col, p) in map.phases.iter().enumerate() {
            let (x, _) = cell_origin(map, panel, 0, col);
            root.draw(&Text::new(
                format!("{:.0} %", p * 100.0),
                (x + 24, yb + 4),
                text(13),
            ))?;
        }
        root.draw(&Text::new(
            "phase of the step, left-foot support (left = inward, right = outward)",
            (x0 - LEFT + 10, yb + 26),
            text(12),
        ))?;
        root.draw(&Text::new(
            format!("(n): steps to recover; colour: 0 red, {top:.2} m/s green"),
            (x0 - LEFT + 10, yb + 44),
            text(12),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Writes the heat map of `map` to `path` (PNG).
pub fn draw(map: &PushMap, path: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, size(map)).into_drawing_area();
    draw_on(map, &root).map_err(|e| anyhow!("heat map {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trial::{DIRECTIONS, GAITS};

    fn cell(g: usize, d: usize, phase: f64, max_dv: f64) -> Cell {
        Cell {
            gait: GAITS[g],
            direction: DIRECTIONS[d],
            phase,
            max_dv,
            capped: false,
            recovered: false,
            steps_to_recover: None,
            errors: 0,
            trials: Vec::new(),
        }
    }

    #[test]
    fn colour_scale_ends() {
        assert_eq!(colour(0.0), RGBColor(215, 48, 39));
        assert_eq!(colour(0.5), RGBColor(254, 224, 139));
        assert_eq!(colour(1.0), RGBColor(26, 152, 80));
        assert_eq!(colour(f64::NAN), colour(0.0));
        assert_eq!(colour(7.0), colour(1.0));
    }

    #[test]
    fn each_cell_is_filled_with_its_value_colour() {
        let map = PushMap {
            launch_file: String::new(),
            commit: None,
            mass_kg: 13.5,
            bracket_max: 1.28,
            resolution: 0.02,
            phases: vec![0.3, 0.7],
            jobs: 1,
            wall_s: 0.0,
            cells: vec![
                cell(0, 0, 0.3, 0.8),
                cell(0, 0, 0.7, 0.0),
                cell(0, 2, 0.3, 0.4),
                cell(0, 2, 0.7, 0.8),
                cell(1, 0, 0.3, 0.0),
                cell(1, 0, 0.7, 0.8),
                cell(1, 2, 0.3, 0.8),
                cell(1, 2, 0.7, 0.4),
            ],
        };
        let (w, h) = size(&map);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            draw_on(&map, &root).unwrap();
        }
        let px = |(x, y): (i32, i32)| {
            let i = ((y as u32 * w + x as u32) * 3) as usize;
            RGBColor(buf[i], buf[i + 1], buf[i + 2])
        };
        // A corner pixel inside each cell (clear of its label).
        let at = |panel, row, col| {
            let (x, y) = cell_origin(&map, panel, row, col);
            px((x + CELL.0 - 5, y + 3))
        };
        let green = colour(1.0);
        let red = colour(0.0);
        let mid = colour(0.5);
        assert_eq!(at(0, 0, 0), green);
        assert_eq!(at(0, 0, 1), red);
        assert_eq!(at(0, 1, 0), mid);
        assert_eq!(at(1, 0, 0), red);
        assert_eq!(at(1, 0, 1), green);
        assert_eq!(at(1, 1, 1), mid);
        assert_eq!(px((2, (h - 2) as i32)), WHITE);
    }
}

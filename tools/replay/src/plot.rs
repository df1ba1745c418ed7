//! `capstep plot LOG -o FIG.png`: the paper's Fig. 5 from a log — the CoM,
//! ZMP and footstep coordinates over time, sagittal (x) and lateral (y), in
//! the support frame S, with the pushes marked.
//!
//! - CoM: the estimator's c (State, cx and cy in S).
//! - ZMP: the balance layer's offset z (StepPlan, eqs. (16), (22)).
//! - Footstep: the balance layer's F (StepPlan, relative to the CoM at the
//!   support exchange, eqs. (21), (24)).
//! - Pushes: a vertical line at each Push with `active`, labelled with its
//!   impulse in W, N·s.
//!
//! Drawn with plotters' bitmap backend and the DejaVu Sans Mono font built
//! into the binary (tools/assets, Bitstream Vera licence), so it needs no
//! system fonts.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};
use capstep_interfaces::{Push, State, StepPlan};
use plotters::prelude::*;

use crate::read::Log;

/// Command line of `capstep plot`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    /// The MCAP log.
    pub log: PathBuf,
    /// The PNG to write.
    #[arg(short = 'o', long = "output", value_name = "FIG.png")]
    pub output: PathBuf,
    /// Width and height of the picture, pixels.
    #[arg(long, default_value_t = 1400)]
    pub width: u32,
    #[arg(long, default_value_t = 900)]
    pub height: u32,
}

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSansMono.ttf");
const FAMILY: &str = "sans-serif";

/// One coordinate's series over time: (t, value) in s and m.
pub type Series = Vec<(f64, f64)>;

/// The data of Fig. 5.
#[derive(Debug, Clone, Default)]
pub struct Fig5 {
    /// CoM (cx, cy) in S.
    pub com: [Series; 2],
    /// ZMP offset (zx, zy) in S.
    pub zmp: [Series; 2],
    /// Footstep (Fx, Fy).
    pub step: [Series; 2],
    /// Time (s) and impulse (N·s, W) of each push.
    pub pushes: Vec<(f64, [f64; 3])>,
}

impl Fig5 {
    /// Collects the series from the logged messages (any may be empty).
    pub fn new(states: &[State], plans: &[StepPlan], pushes: &[Push]) -> Self {
        let mut f = Fig5::default();
        for s in states.iter().filter(|s| s.valid) {
            f.com[0].push((s.header.t, s.c[0]));
            f.com[1].push((s.header.t, s.c[2]));
        }
        for p in plans.iter().filter(|p| p.valid) {
            for i in 0..2 {
                f.zmp[i].push((p.header.t, p.z[i]));
                f.step[i].push((p.header.t, p.f[i]));
            }
        }
        f.pushes = pushes
            .iter()
            .filter(|p| p.active)
            .map(|p| (p.header.t, p.impulse))
            .collect();
        f
    }

    fn t_range(&self) -> (f64, f64) {
        let all = self.com.iter().chain(&self.zmp).chain(&self.step).flatten();
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (t, _)| {
            (lo.min(*t), hi.max(*t))
        });
        if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (0.0, 1.0)
        }
    }

    fn v_range(&self, axis: usize) -> (f64, f64) {
        let all = [&self.com[axis], &self.zmp[axis], &self.step[axis]];
        let (lo, hi) = all
            .iter()
            .flat_map(|s| s.iter())
            .map(|(_, v)| *v)
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        if lo.is_finite() && hi > lo {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            (-0.1, 0.1)
        }
    }
}

/// Colours of the series and the push markers.
pub const COM: RGBColor = RGBColor(200, 30, 30);
pub const ZMP: RGBColor = RGBColor(20, 150, 40);
pub const STEP: RGBColor = RGBColor(30, 70, 200);
pub const PUSH: RGBColor = RGBColor(240, 140, 0);

fn register_font() -> anyhow::Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if !ok {
        bail!("the built-in font does not load");
    }
    Ok(())
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draws `fig` on `root`: sagittal on top, lateral below.
pub fn draw<DB: DrawingBackend>(
    fig: &Fig5,
    root: &DrawingArea<DB, plotters::coord::Shift>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    register_font()?;
    root.fill(&WHITE)?;
    let root = root.titled(
        "CoM, ZMP and footstep coordinates (support frame S), pushes marked",
        (FAMILY, 22),
    )?;
    let panels = root.split_evenly((2, 1));
    let (t0, t1) = fig.t_range();
    for (axis, area) in panels.iter().enumerate() {
        let (lo, hi) = fig.v_range(axis);
        let name = ["sagittal x", "lateral y"][axis];
        let mut chart = ChartBuilder::on(area)
            .caption(name, (FAMILY, 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(t0..t1, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(format!("{} [m]", &name[name.len() - 1..]))
            .label_style((FAMILY, 14))
            .draw()?;
        for (i, &(t, impulse)) in fig.pushes.iter().enumerate() {
            let line =
                chart.draw_series(LineSeries::new([(t, lo), (t, hi)], PUSH.stroke_width(3)))?;
            if i == 0 {
                line.label("push, impulse (x, y) N·s in W")
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], PUSH.stroke_width(3)));
            }
            if axis == 0 {
                chart.draw_series(std::iter::once(Text::new(
                    format!("({:.0}, {:.0})", impulse[0], impulse[1]),
                    (t, hi),
                    (FAMILY, 13).into_font().color(&BLACK),
                )))?;
            }
        }
        for (series, color, label) in [
            (&fig.com[axis], COM, "CoM c"),
            (&fig.zmp[axis], ZMP, "ZMP z"),
            (&fig.step[axis], STEP, "footstep F"),
        ] {
            if series.is_empty() {
                continue;
            }
            chart
                .draw_series(LineSeries::new(
                    series.iter().copied(),
                    // 1 px: plotters draws wide lines with near-vertical
                    // segments (the jumps at a support exchange) as spikes.
                    color.stroke_width(1),
                ))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// Writes the figure of `log` to `out` (PNG).
pub fn plot(log: &Log, out: &Path, size: (u32, u32)) -> anyhow::Result<Fig5> {
    let fig = Fig5::new(
        &log.messages::<State>()?,
        &log.messages::<StepPlan>()?,
        &log.messages::<Push>()?,
    );
    if fig.com[0].is_empty() && fig.zmp[0].is_empty() {
        bail!(
            "{}: no valid /state or /step_plan messages: nothing to plot (a held simulator run has none)",
            log.path.display()
        );
    }
    let root = BitMapBackend::new(out, size).into_drawing_area();
    draw(&fig, &root).map_err(|e| anyhow::anyhow!("draw {}: {e}", out.display()))?;
    Ok(fig)
}

pub fn run(args: PlotArgs) -> anyhow::Result<ExitCode> {
    if !(200..=8000).contains(&args.width) || !(200..=8000).contains(&args.height) {
        bail!("--width and --height must be within 200..=8000 pixels");
    }
    let log = Log::read(&args.log)?;
    if let Some(note) = log.end_note() {
        eprintln!("capstep plot: {note}");
    }
    let fig = plot(&log, &args.output, (args.width, args.height))
        .with_context(|| format!("plot {}", args.log.display()))?;
    println!(
        "wrote {} ({} cycles, {} pushes)",
        args.output.display(),
        fig.com[0].len().max(fig.zmp[0].len()),
        fig.pushes.len()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn synthetic() -> Fig5 {
        let mut f = Fig5::default();
        for k in 0..400 {
            let t = k as f64 * 0.01;
            let ph = (t * std::f64::consts::PI * 2.0).sin();
            f.com[0].push((t, 0.02 * ph));
            f.com[1].push((t, 0.05 * ph));
            f.zmp[0].push((t, 0.01));
            f.zmp[1].push((t, -0.02));
            f.step[0].push((t, 0.05));
            f.step[1].push((t, 0.1 * ph.signum()));
        }
        f.pushes.push((2.0, [0.0, 3.0, 0.0]));
        f
    }

    fn count(buf: &[u8], c: RGBColor, cols: std::ops::Range<usize>, w: usize) -> usize {
        buf.chunks(3)
            .enumerate()
            .filter(|(i, p)| cols.contains(&(i % w)) && p[0] == c.0 && p[1] == c.1 && p[2] == c.2)
            .count()
    }

    #[test]
    fn every_series_and_the_push_are_drawn_where_they_belong() {
        let (w, h) = (800usize, 600usize);
        let mut buf = vec![0u8; w * h * 3];
        {
            let root =
                BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
            draw(&synthetic(), &root).unwrap();
        }
        for (c, name) in [
            (COM, "CoM"),
            (ZMP, "ZMP"),
            (STEP, "footstep"),
            (PUSH, "push"),
        ] {
            assert!(count(&buf, c, 0..w, w) > 200, "{name} not drawn");
        }
        // The push at t = 2 s of 0..3.99 s: the plot area spans about
        // x = 76..788; its line is near the middle, not at the edges.
        let mid = count(&buf, PUSH, 380..460, w);
        let left = count(&buf, PUSH, 80..300, w);
        assert!(mid > 300, "push line at mid-time: {mid} px");
        assert!(
            mid > 4 * left,
            "push line is where t = 2 s is: mid {mid}, left {left}"
        );
    }

    #[test]
    fn data_comes_from_valid_messages_and_active_pushes() {
        let s = State {
            valid: true,
            header: capstep_interfaces::Header {
                t: 0.5,
                ..Default::default()
            },
            c: [0.1, 0.0, -0.03, 0.0],
            ..Default::default()
        };
        let held = State { valid: false, ..s };
        let p = StepPlan {
            valid: true,
            z: [0.01, 0.02],
            f: [0.2, -0.1],
            ..Default::default()
        };
        let push = Push {
            active: true,
            header: capstep_interfaces::Header {
                t: 0.7,
                ..Default::default()
            },
            impulse: [6.0, 0.0, 0.0],
            ..Default::default()
        };
        let f = Fig5::new(&[s, held], &[p], &[push, Push::default()]);
        assert_eq!(f.com[0], vec![(0.5, 0.1)]);
        assert_eq!(f.com[1], vec![(0.5, -0.03)]);
        assert_eq!(f.zmp[1], vec![(0.0, 0.02)]);
        assert_eq!(f.step[0], vec![(0.0, 0.2)]);
        assert_eq!(f.pushes, vec![(0.7, [6.0, 0.0, 0.0])]);
    }
}

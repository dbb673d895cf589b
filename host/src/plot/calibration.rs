//! The calibration figures (the seed paper's Fig. 9), as SVG:
//!
//! * `ellipses.svg`: per swivel leg, every sensor's image points `(tan θ, tan φ)` with its fitted
//!   conic drawn over them (Graph C) — a bad fit or a reflection shows at a glance;
//! * `angles-<leg>.svg`: θ and φ of every sensor over the samples of that run (Graph A), where
//!   the turns and the reversals of the swivel motion can be counted.
//!
//! Text uses plotters' built-in font metrics and SVG `<text>`, so no font library is needed.

use super::{err, legend, padded};
use crate::calibrate::{Calibration, Track};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// At most this many points per sensor and run are drawn (the figure stays small).
const MAX_POINTS: usize = 400;

fn step(n: usize) -> usize {
    n.div_ceil(MAX_POINTS).max(1)
}

fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    C[i % C.len()]
}

fn sensor_name(cal: &Calibration, channel: u8) -> String {
    cal.frame
        .sensor(channel)
        .and_then(|s| s.name.clone())
        .unwrap_or_else(|| format!("ch {channel}"))
}

fn sensor_index(cal: &Calibration, channel: u8) -> usize {
    cal.frame
        .sensors
        .iter()
        .position(|s| s.channel == channel)
        .unwrap_or(0)
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    padded(values, 1e-6, (-1.0, 1.0))
}

/// The legs that have a run, in run order.
fn run_legs(cal: &Calibration) -> Vec<usize> {
    cal.runs
        .iter()
        .filter_map(|r| cal.leg_names.iter().position(|n| n == &r.leg))
        .collect()
}

/// Projected ellipses per leg with their fitted conics (Fig. 9, Graph C).
pub fn ellipses_svg(cal: &Calibration) -> Result<String> {
    let legs = run_legs(cal);
    let cols = legs.len().clamp(1, 2);
    let rows = legs.len().div_ceil(cols).max(1);
    let mut buf = String::new();
    {
        let root =
            SVGBackend::with_string(&mut buf, (520 * cols as u32, 440 * rows as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let panels = root.split_evenly((rows, cols));
        for (panel, &leg) in panels.iter().zip(&legs) {
            let tracks: Vec<&Track> = cal.tracks.iter().filter(|t| t.leg == leg).collect();
            let all = || tracks.iter().flat_map(|t| &t.points);
            let (x0, x1) = bounds(all().map(|p| p.x));
            let (y0, y1) = bounds(all().map(|p| p.y));
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("swivel about leg {}", cal.leg_names[leg]),
                    ("sans-serif", 18),
                )
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("tan θ")
                .y_desc("tan φ")
                .light_line_style(WHITE)
                .draw()
                .map_err(err)?;
            for t in &tracks {
                let c = colour(sensor_index(cal, t.channel));
                let k = step(t.points.len());
                chart
                    .draw_series(
                        t.points
                            .iter()
                            .step_by(k)
                            .map(|p| Circle::new((p.x, p.y), 1, c.mix(0.6).filled())),
                    )
                    .map_err(err)?
                    .label(sensor_name(cal, t.channel))
                    .legend(move |(x, y)| Circle::new((x, y), 3, c.filled()));
                if let Ok(fit) = &t.conic {
                    let e = fit.ellipse;
                    let curve = (0..=360).map(|i| {
                        let p = e.point(i as f64 * std::f64::consts::PI / 180.0);
                        (p.x, p.y)
                    });
                    chart
                        .draw_series(LineSeries::new(curve, BLACK.stroke_width(1)))
                        .map_err(err)?;
                }
            }
            legend(&mut chart)?;
        }
        root.present().map_err(err)?;
    }
    Ok(buf)
}

/// θ and φ of every sensor over the samples of one run (Fig. 9, Graph A).
pub fn angles_svg(cal: &Calibration, leg: usize) -> Result<String> {
    let tracks: Vec<&Track> = cal.tracks.iter().filter(|t| t.leg == leg).collect();
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let halves = root.split_evenly((2, 1));
        for (axis, panel) in halves.iter().enumerate() {
            let series = |t: &Track| if axis == 0 { t.theta.clone() } else { t.phi.clone() };
            let n = tracks.iter().map(|t| t.theta.len()).max().unwrap_or(1).max(1);
            let (y0, y1) = bounds(tracks.iter().flat_map(|t| series(t)));
            let name = if axis == 0 { "θ [rad]" } else { "φ [rad]" };
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!(
                        "{} during the swivel about leg {}",
                        &name[..name.find(' ').unwrap_or(name.len())],
                        cal.leg_names[leg]
                    ),
                    ("sans-serif", 16),
                )
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(60)
                .build_cartesian_2d(0..n, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("sample")
                .y_desc(name)
                .light_line_style(WHITE)
                .draw()
                .map_err(err)?;
            for t in &tracks {
                let c = colour(sensor_index(cal, t.channel));
                let v = series(t);
                let k = step(v.len());
                chart
                    .draw_series(LineSeries::new(
                        v.iter().enumerate().step_by(k).map(|(i, &a)| (i, a)),
                        c.stroke_width(1),
                    ))
                    .map_err(err)?
                    .label(sensor_name(cal, t.channel))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c));
            }
            legend(&mut chart)?;
        }
        root.present().map_err(err)?;
    }
    Ok(buf)
}

/// A leg name as a file-name part.
fn file_part(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// `ellipses.svg` and one `angles-<leg>.svg` per run, as (file name, SVG text), drawn in memory
/// so that a caller can write them together with its other outputs or not at all.
pub fn render_all(cal: &Calibration) -> Result<Vec<(String, String)>> {
    let mut files = vec![("ellipses.svg".to_string(), ellipses_svg(cal)?)];
    for leg in run_legs(cal) {
        let n = format!("angles-{}.svg", file_part(&cal.leg_names[leg]));
        files.push((n, angles_svg(cal, leg)?));
    }
    Ok(files)
}

/// Writes `ellipses.svg` and one `angles-<leg>.svg` per run into `dir`; returns the file names.
pub fn write_all(cal: &Calibration, dir: &Path) -> Result<Vec<String>> {
    let files = render_all(cal)?;
    let staged: Vec<(std::path::PathBuf, &[u8])> = files
        .iter()
        .map(|(n, svg)| (dir.join(n), svg.as_bytes()))
        .collect();
    crate::io::atomic::write_set(&staged)?;
    Ok(files.into_iter().map(|(n, _)| n).collect())
}

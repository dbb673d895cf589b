//! The track figure (`track --plot`): frame B's origin against time (x, y, z, one line each),
//! and its path seen from above — the x–z plane, which is horizontal in a base station's frame
//! C (y is up there, and W of a stations file is by default station 0's frame C).
//!
//! Text uses plotters' built-in font metrics and SVG `<text>`, as the other figures.

use super::{err, legend, padded};
use crate::track::TrackedPose;
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

/// At most this many points per line (every k-th pose), so the SVG stays small.
const MAX_POINTS: usize = 4000;

const COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    padded(v, 1e-3, (0.0, 1.0))
}

/// The figure as SVG text; `frame` names the output frame in the captions.
pub fn track_svg(poses: &[TrackedPose], frame: &str) -> Result<String> {
    if poses.is_empty() {
        return Err(anyhow!("nothing to plot: no poses"));
    }
    let step = poses.len().div_ceil(MAX_POINTS).max(1);
    let pts: Vec<&TrackedPose> = poses.iter().step_by(step).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (left, right) = root.split_horizontally(760);
        let (t0, t1) = range(pts.iter().map(|p| p.time));
        let (y0, y1) = range(
            pts.iter()
                .flat_map(|p| p.pose.translation.iter().copied().collect::<Vec<_>>()),
        );
        let mut chart = ChartBuilder::on(&left)
            .caption(format!("position of frame B in {frame}"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc("position [m]")
            .draw()
            .map_err(err)?;
        for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
            let c = COLOURS[k];
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.time, p.pose.translation[k])),
                    c.stroke_width(1),
                ))
                .map_err(err)?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        }
        legend(&mut chart)?;
        let (x0, x1) = range(pts.iter().map(|p| p.pose.translation.x));
        let (z0, z1) = range(pts.iter().map(|p| p.pose.translation.z));
        // Equal scales on both axes: the path's shape as it is.
        let half = ((x1 - x0).max(z1 - z0)) / 2.0;
        let (xc, zc) = ((x0 + x1) / 2.0, (z0 + z1) / 2.0);
        let mut top = ChartBuilder::on(&right)
            .caption("top view (x–z)", ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(xc - half..xc + half, zc - half..zc + half)
            .map_err(err)?;
        top.configure_mesh()
            .x_desc("x [m]")
            .y_desc("z [m]")
            .draw()
            .map_err(err)?;
        top.draw_series(LineSeries::new(
            pts.iter().map(|p| (p.pose.translation.x, p.pose.translation.z)),
            COLOURS[0].stroke_width(1),
        ))
        .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Writes the figure to `path` atomically.
pub fn write(path: &Path, poses: &[TrackedPose], frame: &str) -> Result<()> {
    crate::io::atomic::write_str(path, &track_svg(poses, frame)?)
}

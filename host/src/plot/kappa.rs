//! The κ map (the seed paper's Fig. 4): κ over the grid of frame B's origin, as a colour map
//! over the two coordinates that vary (a line for one). Cells where κ is undefined stay grey.
//!
//! The colour scale is a short hand-made viridis-like ramp: plotters' colormaps need a feature
//! the workspace does not enable, and four anchor colours are plenty for a legend-read figure.

use super::{err, extent};
use crate::kappa_map::{Config, KappaMap};
use anyhow::{bail, Result};
use plotters::prelude::*;
use std::path::Path;

fn ramp(t: f64) -> RGBColor {
    const A: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * (A.len() - 1) as f64;
    let i = (t.floor() as usize).min(A.len() - 2);
    let f = t - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(
        mix(A[i].0, A[i + 1].0),
        mix(A[i].1, A[i + 1].1),
        mix(A[i].2, A[i + 1].2),
    )
}

/// The figure as SVG text.
pub fn map_svg(config: &Config, map: &KappaMap) -> Result<String> {
    let axes = [("x", &config.x), ("y", &config.y), ("z", &config.z)];
    let varying: Vec<usize> = (0..3).filter(|&i| axes[i].1.varies()).collect();
    let Some((lo, hi)) = map.range() else {
        bail!("nothing to plot: κ is undefined at every grid point")
    };
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (820, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (main, legend) = root.split_horizontally(700);
        let caption = format!("relative condition number κ (min {lo:.3}, max {hi:.3})");
        let chart_on = |x: std::ops::Range<f64>, y: std::ops::Range<f64>| {
            ChartBuilder::on(&main)
                .caption(&caption, ("sans-serif", 18))
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(x, y)
                .map_err(err)
        };
        match varying.as_slice() {
            [a, b] => {
                let (va, vb) = (axes[*a].1.values(), axes[*b].1.values());
                let half = |v: &[f64]| {
                    if v.len() > 1 {
                        (v[1] - v[0]).abs() / 2.0
                    } else {
                        0.5
                    }
                };
                let (ha, hb) = (half(&va), half(&vb));
                let ra = extent(va.iter().copied()).unwrap_or((0.0, 1.0));
                let rb = extent(vb.iter().copied()).unwrap_or((0.0, 1.0));
                let mut chart = chart_on(ra.0 - ha..ra.1 + ha, rb.0 - hb..rb.1 + hb)?;
                chart
                    .configure_mesh()
                    .disable_mesh()
                    .x_desc(format!("{} of frame B's origin in frame C [m]", axes[*a].0))
                    .y_desc(format!("{} [m]", axes[*b].0))
                    .draw()
                    .map_err(err)?;
                chart
                    .draw_series(map.points.iter().map(|p| {
                        let (x, y) = (p.position.coords[*a], p.position.coords[*b]);
                        let c = p.kappa.map_or(RGBColor(190, 190, 190), |k| ramp((k - lo) / span));
                        Rectangle::new([(x - ha, y - hb), (x + ha, y + hb)], c.filled())
                    }))
                    .map_err(err)?;
            }
            [a] => {
                let pts: Vec<(f64, f64)> = map
                    .points
                    .iter()
                    .filter_map(|p| p.kappa.map(|k| (p.position.coords[*a], k)))
                    .collect();
                let ra = extent(pts.iter().map(|p| p.0)).unwrap_or((0.0, 1.0));
                let mut chart = chart_on(ra.0..ra.1.max(ra.0 + 1e-9), lo - 0.05 * span..hi + 0.05 * span)?;
                chart
                    .configure_mesh()
                    .x_desc(format!("{} of frame B's origin in frame C [m]", axes[*a].0))
                    .y_desc("κ")
                    .draw()
                    .map_err(err)?;
                chart.draw_series(LineSeries::new(pts, &BLUE)).map_err(err)?;
            }
            _ => bail!(
                "the plot needs one or two varying grid axes; this config has {}",
                varying.len()
            ),
        }
        // Colour scale.
        let mut bar = ChartBuilder::on(&legend)
            .margin_top(50)
            .margin_bottom(55)
            .margin_right(10)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, lo..lo + span)
            .map_err(err)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("κ")
            .draw()
            .map_err(err)?;
        let steps = 64;
        bar.draw_series((0..steps).map(|i| {
            let (a, b) = (
                lo + span * i as f64 / steps as f64,
                lo + span * (i + 1) as f64 / steps as f64,
            );
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                ramp((i as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Writes the figure to `path` atomically.
pub fn write(path: &Path, config: &Config, map: &KappaMap) -> Result<()> {
    crate::io::atomic::write_str(path, &map_svg(config, map)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig4_map_draws_and_ramp_is_bounded() {
        let config =
            Config::read(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/kappa/fig4.toml"))).unwrap();
        let map = crate::kappa_map::compute(&config);
        let svg = map_svg(&config, &map).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("relative condition number"));
        assert!(svg.matches("<rect").count() >= 21 * 21);
        assert_eq!(ramp(-1.0), ramp(0.0));
        assert_eq!(ramp(2.0), RGBColor(253, 231, 37));
    }
}

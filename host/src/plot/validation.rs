//! The validation figure (the seed paper's Fig. 10): per swivel leg, the deviation
//! `‖pₙ − p̄‖` of the reconstructed swivel point from its mean over the samples, with the
//! frame's measured sensor positions and with its design positions. A periodic pattern in step
//! with the turns is a systematic error (wrong sensor or leg positions), not noise.
//!
//! Text uses plotters' built-in font metrics and SVG `<text>`, so no font library is needed.

use super::{err, extent, legend};
use crate::validate::Validation;
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

/// At most this many points per line are drawn (every k-th sample), so the SVG stays small.
const MAX_POINTS: usize = 3000;

const MEASURED: RGBColor = RGBColor(31, 119, 180);
const DESIGN: RGBColor = RGBColor(214, 39, 40);

fn thinned(times: &[f64], dev: &[f64]) -> Vec<(f64, f64)> {
    let step = dev.len().div_ceil(MAX_POINTS).max(1);
    (0..dev.len())
        .step_by(step)
        .map(|i| (times.get(i).copied().unwrap_or(i as f64), dev[i] * 1e3))
        .collect()
}

/// The figure as SVG text: one panel per leg, time on x, deviation in mm on y.
pub fn deviation_svg(v: &Validation) -> Result<String> {
    if v.legs.is_empty() {
        return Err(anyhow!("nothing to plot: no legs were validated"));
    }
    let mut svg = String::new();
    {
        let height = 260 * v.legs.len() as u32 + 20;
        let root = SVGBackend::with_string(&mut svg, (900, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let panels = root.split_evenly((v.legs.len(), 1));
        for (area, leg) in panels.iter().zip(&v.legs) {
            let m = thinned(&leg.times, &leg.deviations);
            let d = if leg.has_design {
                thinned(&leg.design_times, &leg.design_deviations)
            } else {
                Vec::new()
            };
            let all = m.iter().chain(&d);
            let ymax = all.clone().fold(0.0f64, |a, p| a.max(p.1)).max(1e-6) * 1.05;
            let (t0, t1) = match extent(all.map(|p| p.0)) {
                Some((t0, t1)) if t1 > t0 => (t0, t1),
                _ => (0.0, 1.0),
            };
            let caption = format!(
                "swivel leg {}: sigma {:.3} mm measured ({:.3}%), {:.3} mm design ({:.3}%)",
                leg.name,
                leg.measured.sigma * 1e3,
                leg.measured.relative * 100.0,
                leg.design.sigma * 1e3,
                leg.design.relative * 100.0
            );
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(t0..t1, 0.0..ymax)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("time [s]")
                .y_desc("deviation [mm]")
                .draw()
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(m, MEASURED.stroke_width(1)))
                .map_err(err)?
                .label("measured positions")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], MEASURED));
            if !d.is_empty() {
                chart
                    .draw_series(LineSeries::new(d, DESIGN.stroke_width(1)))
                    .map_err(err)?
                    .label("design positions")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], DESIGN));
            }
            legend(&mut chart)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Writes the figure to `path` atomically.
pub fn write(path: &Path, v: &Validation) -> Result<()> {
    crate::io::atomic::write_str(path, &deviation_svg(v)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::{Figures, LegValidation};
    use lighthouse_decode::Pairing;

    #[test]
    fn draws_one_panel_per_leg_with_both_lines() {
        let f = Figures {
            anchor: [0.0, -0.4, 0.9].into(),
            distance: 0.98,
            sigma: 0.0014,
            relative: 0.0014,
            anchor_triplets: [0.0, -0.4, 0.9].into(),
            sigma_triplets: 0.0015,
            relative_triplets: 0.0015,
            samples: 100,
            skipped: 0,
        };
        let times: Vec<f64> = (0..100).map(|i| i as f64 / 60.0).collect();
        let dev: Vec<f64> = (0..100).map(|i| 0.001 * (1.0 + (i as f64 * 0.3).sin())).collect();
        let leg = |name: &str| LegValidation {
            name: name.into(),
            measured: f,
            design: Figures { sigma: 0.003, ..f },
            has_design: true,
            station: lighthouse_lh1::Slot::First,
            fcal: None,
            times: times.clone(),
            deviations: dev.clone(),
            design_times: times.clone(),
            design_deviations: dev.iter().map(|d| 2.0 * d).collect(),
        };
        let v = Validation {
            pairing: Pairing::InterpolateTheta,
            legs: vec![leg("l1"), leg("l2")],
        };
        let svg = deviation_svg(&v).unwrap();
        assert!(svg.contains("swivel leg l1") && svg.contains("swivel leg l2"));
        assert!(svg.contains("design positions") && svg.contains("measured positions"));
        // Per panel, each colour is used by its line and its legend mark.
        for colour in ["#1F77B4", "#D62728"] {
            assert!(svg.matches(colour).count() >= 2 * 2, "{colour}");
        }
        assert!(!svg.contains("NaN"));
        let empty = Validation {
            pairing: Pairing::AsMeasured,
            legs: vec![],
        };
        assert!(deviation_svg(&empty).is_err());
    }
}

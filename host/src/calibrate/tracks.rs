//! One sensor's image points during one run, and the ellipse they draw (the seed paper,
//! section 5 and equation 8): the conic fit, its checks, and the unit-circle centre distance
//! that the radius ratios are made of.

use super::Options;
use lighthouse_decode::Sample;
use lighthouse_geometry::circle::unit_circle;
use lighthouse_geometry::conic::{fit_robust, ConicFit, Ellipse};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::rig::FrameSpec;

/// The ellipse of one sensor on one leg.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicResult {
    pub fit: ConicFit,
    pub ellipse: Ellipse,
    /// ‖centre‖ of the unit circle with this image (∝ 1 / radius).
    pub unit_distance: f64,
}

/// One sensor's angles during one run (for the figures) and what came of them.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub leg: usize,
    pub channel: u8,
    pub times: Vec<f64>,
    pub theta: Vec<f64>,
    pub phi: Vec<f64>,
    /// `(tan θ, tan φ)` of each sample, what the conic was fitted to: kept so that the figures
    /// draw the fitted points without a tangent per angle again.
    pub points: Vec<ImagePoint>,
    pub conic: Result<ConicResult, String>,
}

/// The track of every sensor of `frame` in run `leg` (index into the frame's legs), fitted.
pub fn fit_tracks(frame: &FrameSpec, leg: usize, samples: &[Sample], opts: &Options) -> Vec<Track> {
    frame
        .sensors
        .iter()
        .map(|s| {
            let (mut times, mut theta, mut phi, mut points) = (vec![], vec![], vec![], vec![]);
            for smp in samples {
                if let Some(x) = smp.sensor(s.channel) {
                    if let Some(p) = ImagePoint::from_angles(x.theta, x.phi) {
                        times.push(smp.time);
                        theta.push(x.theta);
                        phi.push(x.phi);
                        points.push(p);
                    }
                }
            }
            let conic = fit_track(&points, opts);
            Track {
                leg,
                channel: s.channel,
                times,
                theta,
                phi,
                points,
                conic,
            }
        })
        .collect()
}

pub(crate) fn fit_track(points: &[ImagePoint], opts: &Options) -> Result<ConicResult, String> {
    if points.len() < opts.min_samples {
        return Err(format!(
            "{} samples; at least {} are needed",
            points.len(),
            opts.min_samples
        ));
    }
    let fit = fit_robust(points, &opts.robust).map_err(|e| format!("no ellipse: {e}"))?;
    let ellipse = fit.conic.ellipse().map_err(|e| format!("no ellipse: {e}"))?;
    if ellipse.semi_axes[0] < opts.min_semi_axis {
        return Err(format!(
            "the ellipse is tiny ({:.1e} rad across): the sensor sits almost on this leg's swivel axis",
            2.0 * ellipse.semi_axes[0]
        ));
    }
    let uc = unit_circle(&fit.conic).map_err(|e| e.to_string())?;
    Ok(ConicResult {
        fit,
        ellipse,
        unit_distance: uc.centre_distance,
    })
}

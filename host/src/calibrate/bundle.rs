//! The bundle adjustment of the swivel runs, started from the ratio solution.
//!
//! The decoded samples become image observations (sensor index, `(tan θ, tan φ)`, hit times);
//! which of them start the adjustment, and from what, is the geometry's rule
//! (`lighthouse_geometry::bundle::start`: per-sample poses, heading span, turning rates, even
//! thinning to `bundle_samples`). This module applies the result to the calibration.

use super::{BundleReport, BundleRunReport, Options, SensorResult};
use lighthouse_decode::Sample;
use lighthouse_geometry::bundle::{self as bundle_math, BundleInput, Observation, RunSample};
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::legs::{LegSolution, LegSource};
use lighthouse_geometry::rig::FrameSpec;

pub(super) fn bundle(
    frame: &FrameSpec,
    legs: &mut LegSolution,
    sensors: &mut [SensorResult],
    leg_names: &[String],
    runs: &[(usize, &[Sample])],
    opts: &Options,
) -> Result<BundleReport, String> {
    let index_of = |ch: u8| frame.sensors.iter().position(|s| s.channel == ch);
    let start_sensors: Vec<Point<B>> = sensors.iter().map(|s| s.position).collect();
    // The runs' image points (a tangent per angle), one run per core.
    let image_runs: Vec<(usize, Vec<RunSample>)> =
        lighthouse_geometry::parallel::in_parallel(runs, |(li, samples)| {
            let samples = samples
                .iter()
                .map(|smp| RunSample {
                    time: smp.time,
                    observations: smp
                        .sensors
                        .iter()
                        .filter_map(|x| {
                            Some(Observation {
                                sensor: index_of(x.channel)?,
                                image: ImagePoint::from_angles(x.theta, x.phi)?,
                                dt: [x.t_theta - smp.time, x.t_phi - smp.time],
                            })
                        })
                        .collect(),
                })
                .collect();
            (*li, samples)
        });
    let bundle_runs =
        bundle_math::run_starts(&image_runs, &start_sensors, &legs.positions, opts.bundle_samples)
            .map_err(|e| e.to_string())?;
    let distances: Vec<(usize, usize, f64)> = legs
        .distances
        .iter()
        .map(|d| (d.legs[0], d.legs[1], d.measured))
        .collect();
    let sol = bundle_math::adjust(&BundleInput {
        sensors: &start_sensors,
        legs: &legs.positions,
        distances: &distances,
        runs: &bundle_runs,
        sigma_image: opts.sigma_image,
        sigma_distance: opts.sigma_distance,
        max_iterations: 50,
        frame_tilt: opts.bundle_frame_tilt,
        reject_sigmas: Some(bundle_math::REJECT_SIGMAS),
    })
    .map_err(|e| format!("bundle adjustment: {e}"))?;
    if sol.rms_after.is_nan() || sol.rms_after > sol.rms_before {
        return Err(format!(
            "bundle adjustment made the image residual worse ({:.3e} → {:.3e})",
            sol.rms_before, sol.rms_after
        ));
    }
    // A residual far above the angle noise means the bundle's model does not fit this
    // frame (e.g. sensor heights or a frame tilt it does not estimate): its positions would
    // absorb the misfit, so the ratio solution is kept.
    if sol.rms_after > opts.bundle_max_rms {
        return Err(format!(
            "the swivel model does not fit (RMS image residual {:.2e} rad after adjustment, more \
             than {:.1e}): kept the ratio solution",
            sol.rms_after, opts.bundle_max_rms
        ));
    }
    let max_shift = start_sensors
        .iter()
        .zip(&sol.sensors)
        .chain(legs.positions.iter().zip(&sol.legs))
        .map(|(a, b)| a.distance(b))
        .fold(0.0, f64::max);
    let axis = sol.swivel_axis().coords;
    let frame_tilt_deg = opts
        .bundle_frame_tilt
        .then(|| axis.z.clamp(-1.0, 1.0).acos().to_degrees());
    for (s, p) in sensors.iter_mut().zip(&sol.sensors) {
        s.position = *p;
        // Radii about the refined legs, and the ratio residual they leave.
        for (leg, r) in s.radii.iter_mut() {
            if let Some(l) = leg_names.iter().position(|n| n == leg) {
                *r = p.distance_xy(&sol.legs[l]);
            }
        }
        if let Some(&r_max) = s.radii.get(&s.max_leg) {
            let res: Vec<f64> = s
                .ratios
                .iter()
                .filter(|(leg, _)| **leg != s.max_leg)
                .filter_map(|(leg, rho)| s.radii.get(leg).map(|r| r - rho * r_max))
                .collect();
            if !res.is_empty() {
                s.residual = (res.iter().map(|x| x * x).sum::<f64>() / res.len() as f64).sqrt();
            }
        }
    }
    *legs = legs.with_positions(&sol.legs, LegSource::Joint);
    Ok(BundleReport {
        refined: true,
        reason: None,
        rms_before: sol.rms_before,
        rms_after: sol.rms_after,
        samples: bundle_runs.iter().map(|r| r.samples.len()).sum(),
        observations: sol.observations,
        iterations: sol.iterations,
        rejected: sol.rejected,
        max_shift,
        frame_tilt_deg,
        runs: bundle_runs
            .iter()
            .zip(&sol.runs)
            .map(|(r, s)| BundleRunReport {
                leg: leg_names[r.leg].clone(),
                samples: r.samples.len(),
                rms: s.rms,
            })
            .collect(),
    })
}

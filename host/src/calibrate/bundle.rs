//! The bundle adjustment of the swivel runs, started from the ratio solution.
//!
//! Start values per run: the pose of every sample with four or more sensors
//! (`pose::solve` on the ratio solution), from which `refine::start_run` takes the axis, the
//! swivel point and the headings. The turning rate of a sample (for the sensors' hit times,
//! which differ by up to ~0.6 ms within a sample) is the central difference of the start
//! headings of its neighbours at full rate, held fixed. Then up to `refine_samples` samples,
//! evenly spaced, go into the adjustment.

use super::{Options, RefinedRun, Refinement, SensorResult};
use lighthouse_decode::Sample;
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::legs::{LegSolution, LegSource};
use lighthouse_geometry::pose::{self, BToC};
use lighthouse_geometry::refine::{self as bundle_math, BundleInput, Observation, SwivelRun, SwivelSample};
use lighthouse_geometry::rig::FrameSpec;

/// A per-sample pose worse than this (≈ rad) is a bad sample, not a start value.
const MAX_POSE_RMS: f64 = 1e-3;
/// Image points further off than this many robust σ after a first solution are dropped
/// (reflections); for Gaussian noise that is about four in a million.
const REJECT_SIGMAS: f64 = 5.0;
/// Neighbours further apart than this give no turning rate (a gap in the recording).
const MAX_RATE_GAP: f64 = 0.1;
/// A run's posed samples must cover at least this much of its turn (rad, 30°).
const MIN_HEADING_SPAN: f64 = std::f64::consts::PI / 6.0;

struct Posed {
    index: usize,
    time: f64,
    pose: BToC,
}

pub(super) fn bundle(
    frame: &FrameSpec,
    legs: &mut LegSolution,
    sensors: &mut [SensorResult],
    leg_names: &[String],
    runs: &[(usize, Vec<Sample>)],
    opts: &Options,
) -> Result<Refinement, String> {
    let index_of = |ch: u8| frame.sensors.iter().position(|s| s.channel == ch);
    let start_sensors: Vec<Point<B>> = sensors.iter().map(|s| s.position).collect();
    let mut bundle_runs = Vec::new();
    for (li, samples) in runs {
        let mut posed = Vec::new();
        for (k, smp) in samples.iter().enumerate() {
            let (mut object, mut image) = (Vec::new(), Vec::new());
            for x in &smp.sensors {
                if let (Some(i), Some(p)) = (index_of(x.channel), ImagePoint::from_angles(x.theta, x.phi)) {
                    object.push(start_sensors[i]);
                    image.push(p);
                }
            }
            if object.len() < 4 {
                continue;
            }
            if let Ok(sol) = pose::solve(&object, &image) {
                if sol.rms <= MAX_POSE_RMS {
                    posed.push(Posed {
                        index: k,
                        time: smp.time,
                        pose: sol.pose,
                    });
                }
            }
        }
        if posed.len() < 10 {
            continue;
        }
        let poses: Vec<BToC> = posed.iter().map(|p| p.pose).collect();
        let bundle_math::RunStart {
            tilt,
            anchor,
            headings,
        } = bundle_math::start_run(&poses, &legs.positions[*li]).map_err(|e| e.to_string())?;
        // Poses that all sit at about one heading (on a saturated link only the rest before
        // the first turn kept all four sensors) leave the run's swivel axis and point free:
        // such a run bent the frame by 0.84 mm (7.9 mm with the frame tilt estimated) on the
        // paper scene at 57,600 baud with a 256-deep FIFO, so it stays out.
        let (lo, hi) = headings
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(h), hi.max(h))
            });
        let span = hi - lo;
        if span.is_nan() || span < MIN_HEADING_SPAN {
            continue;
        }
        let rate = |n: usize| -> f64 {
            let lo = if n > 0 && posed[n].time - posed[n - 1].time < MAX_RATE_GAP {
                n - 1
            } else {
                n
            };
            let hi = if n + 1 < posed.len() && posed[n + 1].time - posed[n].time < MAX_RATE_GAP {
                n + 1
            } else {
                n
            };
            if hi == lo {
                0.0
            } else {
                (headings[hi] - headings[lo]) / (posed[hi].time - posed[lo].time)
            }
        };
        let take = opts.refine_samples.max(1).min(posed.len());
        let mut chosen = Vec::with_capacity(take);
        for m in 0..take {
            // Evenly spaced, first and last included.
            let n = if take == 1 {
                0
            } else {
                m * (posed.len() - 1) / (take - 1)
            };
            let smp = &samples[posed[n].index];
            let observations = smp
                .sensors
                .iter()
                .filter_map(|x| {
                    Some(Observation {
                        sensor: index_of(x.channel)?,
                        image: ImagePoint::from_angles(x.theta, x.phi)?,
                        dt: [x.t_theta - smp.time, x.t_phi - smp.time],
                    })
                })
                .collect();
            chosen.push(SwivelSample {
                observations,
                heading: headings[n],
                rate: rate(n),
            });
        }
        bundle_runs.push(SwivelRun {
            leg: *li,
            tilt,
            anchor,
            samples: chosen,
        });
    }
    if bundle_runs.is_empty() {
        return Err("no run has ten samples with a pose of four or more sensors over 30° of its turn".into());
    }
    let distances: Vec<(usize, usize, f64)> = legs
        .distances
        .iter()
        .map(|d| (d.legs[0], d.legs[1], d.measured))
        .collect();
    let sol = bundle_math::refine(&BundleInput {
        sensors: &start_sensors,
        legs: &legs.positions,
        distances: &distances,
        runs: &bundle_runs,
        sigma_image: opts.sigma_image,
        sigma_distance: opts.sigma_distance,
        max_iterations: 50,
        frame_tilt: opts.refine_frame_tilt,
        reject_sigmas: Some(REJECT_SIGMAS),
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
    if sol.rms_after > opts.refine_max_rms {
        return Err(format!(
            "the swivel model does not fit (RMS image residual {:.2e} rad after adjustment, more \
             than {:.1e}): kept the ratio solution",
            sol.rms_after, opts.refine_max_rms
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
        .refine_frame_tilt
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
    Ok(Refinement {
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
            .map(|(r, s)| RefinedRun {
                leg: leg_names[r.leg].clone(),
                samples: r.samples.len(),
                rms: s.rms,
            })
            .collect(),
    })
}

//! The swivel calibration (the seed paper, sections 5–6): decoded recordings → samples →
//! one ellipse per sensor and leg → radius ratios → sensor positions → report.
//!
//! The geometry is `lighthouse_geometry::{legs, conic, circle, swivel}`; this module picks the
//! data, decides what to do when a piece is missing, and describes the result. Model choices
//! (see `lighthouse_geometry::swivel`): the radius of a sensor's circle is its distance from the
//! vertical swivel axis, so the ratio solution measures x and y and keeps z from the frame file;
//! the bundle adjustment then also measures the sensors' relative heights (their mean height
//! kept from the frame file). Frame B is the frame of the leg tips (the table plane through
//! them is its xy plane), as in the paper: a plate tilted on legs of unequal length is then
//! just a common slope of the sensor heights. The images cannot tell that slope from a tilt
//! of the frame on the table, so [`Options::refine_frame_tilt`] (a tilt, with the frame
//! file's height slope kept) is an opt-in for frames whose heights are known better than their
//! legs.
//!
//! The ratios alone leave the frame's shape poorly conditioned (~20 µm off on the paper's frame,
//! which the pose amplifies into a validation σ four times that of the true positions), so by
//! default the ratio solution only starts a bundle adjustment of all swivel image points
//! (`lighthouse_geometry::refine`, the [`Options::refine`] stage), which brings the validation
//! σ to that of the true positions.

use crate::io::swivel_args::SwivelRecording;
use anyhow::{bail, Result};
use lighthouse_decode::{self as lh1, Decoded, Pairing, Sample};
use lighthouse_geometry::circle::{radius_ratios, unit_circle};
use lighthouse_geometry::conic::{fit_robust, ConicFit, Ellipse, RobustOptions};
use lighthouse_geometry::legs::{solve_legs, LegSolution, LegSource};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_geometry::swivel::{solve_joint, solve_sensor, JointInput, LegRatio, SensorSolution};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Settings of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    pub pairing: Pairing,
    /// Apply the base station's factory calibration when its info block was received.
    pub fcal: bool,
    pub robust: RobustOptions,
    /// A sensor needs at least this many samples on a leg for its ellipse to count.
    pub min_samples: usize,
    /// Ellipses with a smaller semi-major axis (image units ≈ rad) are too small to give a
    /// ratio: the sensor sits almost on that leg's axis (0.2 mrad ≈ 0.2 mm at 1 m).
    pub min_semi_axis: f64,
    /// Adjust legs and sensors together from the distances and the ratios
    /// (`swivel::solve_joint`); otherwise legs from distances, then sensors (the paper's order).
    pub joint: bool,
    /// Uncertainty of a hand-measured leg distance, metres (weights the joint adjustment).
    pub sigma_distance: f64,
    /// Uncertainty of a radius residual, metres (weights the joint adjustment).
    pub sigma_radius: f64,
    /// After the ratio solution, adjust everything by the bundle adjustment of the swivel runs
    /// (`lighthouse_geometry::refine`), which uses every image point and not only the ellipses.
    pub refine: bool,
    /// Samples per run the bundle adjustment uses at most (evenly spaced over the run).
    pub refine_samples: usize,
    /// Uncertainty of an image coordinate in the bundle adjustment (tangent units ≈ rad); it
    /// only weighs the images against the hand-measured distances.
    pub sigma_image: f64,
    /// The bundle adjustment is kept only if its RMS image residual ends below this (rad):
    /// above it the model does not describe the frame and would bend the positions.
    pub refine_max_rms: f64,
    /// Let the bundle adjustment also estimate a tilt of B on the table (the swivel axis not
    /// B's z, as when B is the plate's frame and the legs differ in length); the sensors'
    /// heights then keep the frame file's common slope, since the images cannot tell the two.
    pub refine_frame_tilt: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            pairing: Pairing::InterpolateTheta,
            fcal: true,
            robust: RobustOptions::default(),
            min_samples: 20,
            min_semi_axis: 2e-4,
            joint: true,
            sigma_distance: 2e-4,
            sigma_radius: 2e-5,
            refine: true,
            refine_samples: 300,
            sigma_image: 2e-5,
            refine_max_rms: 1e-4,
            refine_frame_tilt: false,
        }
    }
}

/// One swivel run, as much as the report says about it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    pub leg: String,
    pub file: Option<String>,
    /// Samples (θ window + φ window) of the base station used.
    pub samples: usize,
    pub pulses: usize,
    pub hits: usize,
    pub bad_frames: u64,
    pub dropped: u32,
    pub duration: f64,
    pub station: u8,
    pub fcal_applied: bool,
    /// The run whose factory calibration was applied, when this run's own OOTX frame was lost.
    pub fcal_from: Option<String>,
    /// Intact frames decoded (beside `bad_frames`, the link's side of the loss).
    pub frames: u64,
    /// Sample slots (θ window + φ window of the station used) from the first sample to the
    /// last: what a loss-free link delivers for a sensor seen in every window.
    pub sample_slots: usize,
    /// Channel → samples with that sensor.
    pub sensor_samples: BTreeMap<u8, usize>,
    /// Fraction of the (frame sensor, slot) pairs with a sample: 1 on a loss-free link when
    /// every sensor stays in view; lost frames, dropped pulses and occlusion lower it.
    pub kept: f64,
    /// The same fraction for the sensor that kept least.
    pub kept_worst: f64,
}

/// How many sample slots a run spans and how many of them each sensor filled.
fn sample_survival(samples: &[Sample], channels: &[u8]) -> (usize, BTreeMap<u8, usize>, f64, f64) {
    let per: BTreeMap<u8, usize> = channels
        .iter()
        .map(|&c| (c, samples.iter().filter(|s| s.sensor(c).is_some()).count()))
        .collect();
    // Successive samples are one sample slot apart in window numbers (two windows with one
    // base station, four with two); the commonest step is that slot, gaps are losses.
    let mut steps = BTreeMap::<u64, usize>::new();
    for w in samples.windows(2) {
        *steps.entry(w[1].window.abs_diff(w[0].window)).or_default() += 1;
    }
    let step = steps
        .into_iter()
        .filter(|&(d, _)| d > 0)
        .max_by_key(|&(d, n)| (n, std::cmp::Reverse(d)))
        .map_or(2, |(d, _)| d);
    let (lo, hi) = samples
        .iter()
        .fold((u64::MAX, 0), |(lo, hi), s| (lo.min(s.window), hi.max(s.window)));
    let slots = if samples.is_empty() {
        0
    } else {
        ((hi - lo) / step) as usize + 1
    };
    let frac = |n: usize| if slots == 0 { 0.0 } else { n as f64 / slots as f64 };
    let kept = if per.is_empty() {
        0.0
    } else {
        per.values().map(|&n| frac(n)).sum::<f64>() / per.len() as f64
    };
    let worst = per.values().map(|&n| frac(n)).fold(f64::INFINITY, f64::min);
    (slots, per, kept, if worst.is_finite() { worst } else { 0.0 })
}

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
    pub conic: Result<ConicResult, String>,
}

/// A placed sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorResult {
    pub channel: u8,
    pub name: Option<String>,
    pub position: [f64; 3],
    pub design: [f64; 3],
    /// Leg name → ρ, for the legs used.
    pub ratios: BTreeMap<String, f64>,
    /// Leg name → radius about that leg's axis at the solution, metres.
    pub radii: BTreeMap<String, f64>,
    /// RMS of `r_j − ρ_j r_max` over the non-reference legs, metres.
    pub residual: f64,
    pub max_leg: String,
    /// Legs with a recording that were not used, and why.
    pub skipped: BTreeMap<String, String>,
}

/// Everything a calibration found.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub legs: LegSolution,
    pub leg_names: Vec<String>,
    pub sensors: Vec<SensorResult>,
    pub runs: Vec<RunSummary>,
    pub tracks: Vec<Track>,
    pub pairing: Pairing,
    /// The calibrated frame (measured positions, design kept).
    pub frame: FrameSpec,
    /// What the bundle adjustment did.
    pub refinement: Refinement,
}

/// The bundle adjustment's account of itself.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Refinement {
    pub refined: bool,
    /// Why not, when not.
    pub reason: Option<String>,
    /// RMS image residual per coordinate (≈ rad) at the ratio solution and after.
    pub rms_before: f64,
    pub rms_after: f64,
    /// Samples and image points used, over all runs.
    pub samples: usize,
    pub observations: usize,
    pub iterations: usize,
    /// Image points dropped as outliers.
    pub rejected: usize,
    /// Largest change of a sensor or leg position (3-D), metres.
    pub max_shift: f64,
    /// Tilt of the swivel axis from B's z axis, degrees, when it was estimated
    /// ([`Options::refine_frame_tilt`]); by default B's z is the swivel axis.
    pub frame_tilt_deg: Option<f64>,
    /// Per run: leg, samples used, RMS image residual after.
    pub runs: Vec<RefinedRun>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RefinedRun {
    pub leg: String,
    pub samples: usize,
    pub rms: f64,
}

impl Refinement {
    fn not_done(reason: impl Into<String>) -> Self {
        Refinement {
            refined: false,
            reason: Some(reason.into()),
            rms_before: f64::NAN,
            rms_after: f64::NAN,
            samples: 0,
            observations: 0,
            iterations: 0,
            rejected: 0,
            max_shift: 0.0,
            frame_tilt_deg: None,
            runs: vec![],
        }
    }
}

/// The stages, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Legs,
    /// Conic fits of one run (index into the runs).
    Fit(usize),
    Sensors,
}

/// The slot with the most samples (a recording may see two base stations).
fn busiest_station(samples: &[Sample]) -> u8 {
    let mut counts = BTreeMap::<u8, usize>::new();
    for s in samples {
        *counts.entry(s.station).or_default() += 1;
    }
    counts
        .into_iter()
        .max_by_key(|&(st, n)| (n, std::cmp::Reverse(st)))
        .map_or(0, |(st, _)| st)
}

fn fit_track(points: &[[f64; 2]], opts: &Options) -> Result<ConicResult, String> {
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

/// Calibrates `frame` from decoded runs `(leg name, recording, file name)`.
pub fn calibrate_decoded(
    frame: &FrameSpec,
    runs: &[(&str, &Decoded, Option<&str>)],
    opts: &Options,
    progress: &mut dyn FnMut(Stage),
) -> Result<Calibration> {
    frame.validate()?;
    progress(Stage::Legs);
    let mut legs = solve_legs(frame)?;
    let leg_names: Vec<String> = frame.legs.iter().map(|l| l.name.clone()).collect();

    let mut summaries = Vec::with_capacity(runs.len());
    let mut tracks = Vec::new();
    let mut run_samples: Vec<(usize, Vec<Sample>)> = Vec::with_capacity(runs.len());
    for (ri, (leg, decoded, file)) in runs.iter().enumerate() {
        progress(Stage::Fit(ri));
        let Some(li) = frame.leg_index(leg) else {
            bail!("the frame has no leg \"{leg}\"");
        };
        if summaries.iter().any(|s: &RunSummary| s.leg == *leg) {
            bail!("leg \"{leg}\" has two recordings");
        }
        let mut samples = lh1::samples(&decoded.hits, opts.pairing);
        let station = busiest_station(&samples);
        samples.retain(|s| s.station == station);
        let mut fcal_applied = false;
        let mut fcal_from = None;
        if opts.fcal {
            let session: Vec<(&str, &Decoded)> = runs.iter().map(|(l, d, _)| (*l, *d)).collect();
            if let Some((info, from)) = decoded.session_info(&session) {
                lh1::correct_fcal(&mut samples, &info.fcal);
                // A base station without factory calibration sends zeros: nothing is applied.
                fcal_applied = !info.fcal.is_zero();
                fcal_from = from.map(str::to_string);
            }
        }
        let channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
        let (sample_slots, sensor_samples, kept, kept_worst) = sample_survival(&samples, &channels);
        summaries.push(RunSummary {
            leg: leg.to_string(),
            file: file.map(str::to_string),
            samples: samples.len(),
            pulses: decoded.pulses.len(),
            hits: decoded.hits.len(),
            bad_frames: decoded.stats.bad_frames(),
            dropped: decoded.dropped,
            duration: decoded.duration,
            station,
            fcal_applied,
            fcal_from,
            frames: decoded.stats.frames,
            sample_slots,
            sensor_samples,
            kept,
            kept_worst,
        });
        for s in &frame.sensors {
            let (mut times, mut theta, mut phi, mut points) = (vec![], vec![], vec![], vec![]);
            for smp in &samples {
                if let Some(x) = smp.sensor(s.channel) {
                    let p = [x.theta.tan(), x.phi.tan()];
                    if p[0].is_finite() && p[1].is_finite() {
                        times.push(smp.time);
                        theta.push(x.theta);
                        phi.push(x.phi);
                        points.push(p);
                    }
                }
            }
            let conic = fit_track(&points, opts);
            tracks.push(Track {
                leg: li,
                channel: s.channel,
                times,
                theta,
                phi,
                conic,
            });
        }
        run_samples.push((li, samples));
    }

    // Nothing survived the link (or no sensor saw the station): one message with what the
    // decoder counted, rather than "0 samples" for every sensor on every leg.
    if !summaries.is_empty() && summaries.iter().all(|r| r.samples == 0) {
        let each: Vec<String> = summaries
            .iter()
            .map(|r| {
                format!(
                    "{}: {} intact frames, {} bad, {} pulses dropped, {} sweep hits",
                    r.leg, r.frames, r.bad_frames, r.dropped, r.hits
                )
            })
            .collect();
        bail!("no recording has a usable sample ({})", each.join("; "));
    }
    progress(Stage::Sensors);
    let mut sensors = Vec::with_capacity(frame.sensors.len());
    let mut failures = Vec::new();
    for s in &frame.sensors {
        let label = sensor_label(s.channel, s.name.as_deref());
        let mut used: Vec<(usize, f64)> = Vec::new();
        let mut skipped = BTreeMap::new();
        for t in tracks.iter().filter(|t| t.channel == s.channel) {
            match &t.conic {
                Ok(c) => used.push((t.leg, c.unit_distance)),
                Err(why) => {
                    skipped.insert(leg_names[t.leg].clone(), why.clone());
                }
            }
        }
        let design = frame.sensor_design(s);
        let start = [design[0], design[1], s.position[2]];
        let mut ratios_used: Vec<f64> = Vec::new();
        let solved = (|| -> Result<SensorSolution, String> {
            let d: Vec<f64> = used.iter().map(|u| u.1).collect();
            ratios_used = radius_ratios(&d).map_err(|e| e.to_string())?.ratios;
            let ratios: Vec<LegRatio> = used
                .iter()
                .zip(&ratios_used)
                .map(|(u, &rho)| LegRatio { leg: u.0, rho })
                .collect();
            solve_sensor(&legs.positions, &ratios, start).map_err(|e| e.to_string())
        })();
        match solved {
            Ok(sol) => {
                let by_leg = |v: &[f64]| -> BTreeMap<String, f64> {
                    used.iter()
                        .zip(v)
                        .map(|(u, &x)| (leg_names[u.0].clone(), x))
                        .collect()
                };
                sensors.push(SensorResult {
                    channel: s.channel,
                    name: s.name.clone(),
                    position: sol.position,
                    design,
                    ratios: by_leg(&ratios_used),
                    radii: by_leg(&sol.radii),
                    residual: sol.rms,
                    max_leg: leg_names[sol.max_leg].clone(),
                    skipped,
                });
            }
            Err(why) => {
                let mut msg = format!("{label}: {why}");
                if used.is_empty() && runs.is_empty() {
                    msg.push_str(" (no recordings)");
                }
                for (leg, w) in &skipped {
                    let _ = write!(msg, "; leg {leg}: {w}");
                }
                let missing: Vec<&str> = leg_names
                    .iter()
                    .filter(|n| !summaries.iter().any(|r| &r.leg == *n))
                    .map(String::as_str)
                    .collect();
                if !missing.is_empty() {
                    let _ = write!(msg, "; no recording for leg(s) {}", missing.join(", "));
                }
                failures.push(msg);
            }
        }
    }
    if !failures.is_empty() {
        bail!(
            "cannot place {} of {} sensors: {}",
            failures.len(),
            frame.sensors.len(),
            failures.join(" | ")
        );
    }

    if opts.joint && legs.source == LegSource::Fitted {
        adjust_jointly(&mut legs, &mut sensors, &leg_names, opts)?;
    }
    let refinement = if !opts.refine {
        Refinement::not_done("disabled")
    } else if let LegSource::Design(_) = legs.source {
        Refinement::not_done("the legs have no measured distances: the scale is not defined")
    } else {
        match refine::bundle(frame, &mut legs, &mut sensors, &leg_names, &run_samples, opts) {
            Ok(r) => r,
            Err(why) => Refinement::not_done(why),
        }
    };

    let sensor_pos: Vec<Option<[f64; 3]>> = sensors.iter().map(|s| Some(s.position)).collect();
    let leg_pos: Vec<Option<[f64; 3]>> = match legs.source {
        LegSource::Fitted | LegSource::Joint => legs.positions.iter().map(|p| Some(*p)).collect(),
        LegSource::Design(_) => vec![None; legs.positions.len()],
    };
    let calibrated = crate::io::frame_file::with_measured(frame, &sensor_pos, &leg_pos);
    Ok(Calibration {
        legs,
        leg_names,
        sensors,
        runs: summaries,
        tracks,
        pairing: opts.pairing,
        frame: calibrated,
        refinement,
    })
}

/// Replaces the sequential solution (legs, then sensors) by the joint adjustment, started from it.
fn adjust_jointly(
    legs: &mut LegSolution,
    sensors: &mut [SensorResult],
    leg_names: &[String],
    opts: &Options,
) -> Result<()> {
    let distances: Vec<(usize, usize, f64)> = legs
        .distances
        .iter()
        .map(|d| (d.legs[0], d.legs[1], d.measured))
        .collect();
    let index = |n: &str| leg_names.iter().position(|x| x == n).unwrap_or(0);
    let ratios: Vec<Vec<LegRatio>> = sensors
        .iter()
        .map(|s| {
            s.ratios
                .iter()
                .map(|(leg, &rho)| LegRatio { leg: index(leg), rho })
                .collect()
        })
        .collect();
    let starts: Vec<[f64; 3]> = sensors.iter().map(|s| s.position).collect();
    let joint = solve_joint(&JointInput {
        legs: &legs.positions,
        design_legs: &legs.design,
        distances: &distances,
        ratios: &ratios,
        starts: &starts,
        sigma_distance: opts.sigma_distance,
        sigma_radius: opts.sigma_radius,
    })
    .map_err(|e| anyhow::anyhow!("joint adjustment of legs and sensors: {e}"))?;
    for (s, j) in sensors.iter_mut().zip(&joint.sensors) {
        s.position = j.position;
        s.residual = j.rms;
        let names: Vec<String> = s.ratios.keys().cloned().collect();
        s.radii = names.into_iter().zip(j.radii.iter().copied()).collect();
    }
    *legs = legs.with_positions(&joint.legs, LegSource::Joint);
    Ok(())
}

/// The bundle adjustment of the swivel runs, started from the ratio solution.
///
/// Start values per run: the pose of every sample with four or more sensors
/// (`pose::solve` on the ratio solution), from which `refine::start_run` takes the axis, the
/// swivel point and the headings. The turning rate of a sample (for the sensors' hit times,
/// which differ by up to ~0.6 ms within a sample) is the central difference of the start
/// headings of its neighbours at full rate, held fixed. Then up to `refine_samples` samples,
/// evenly spaced, go into the adjustment.
mod refine {
    use super::{Options, RefinedRun, Refinement, SensorResult};
    use lighthouse_decode::Sample;
    use lighthouse_geometry::legs::{LegSolution, LegSource};
    use lighthouse_geometry::pose;
    use lighthouse_geometry::refine::{
        self as bundle_math, BundleInput, Observation, SwivelRun, SwivelSample,
    };
    use lighthouse_geometry::rig::FrameSpec;
    use nalgebra::{Matrix3, Vector2, Vector3};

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
        rotation: Matrix3<f64>,
        translation: Vector3<f64>,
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
        let start_sensors: Vec<[f64; 3]> = sensors.iter().map(|s| s.position).collect();
        let object_all: Vec<Vector3<f64>> = start_sensors.iter().map(|p| Vector3::from(*p)).collect();
        let mut bundle_runs = Vec::new();
        for (li, samples) in runs {
            let mut posed = Vec::new();
            for (k, smp) in samples.iter().enumerate() {
                let (mut object, mut image) = (Vec::new(), Vec::new());
                for x in &smp.sensors {
                    let (Some(i), t, f) = (index_of(x.channel), x.theta.tan(), x.phi.tan()) else {
                        continue;
                    };
                    if t.is_finite() && f.is_finite() {
                        object.push(object_all[i]);
                        image.push(Vector2::new(t, f));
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
                            rotation: sol.pose.rotation,
                            translation: sol.pose.translation,
                        });
                    }
                }
            }
            if posed.len() < 10 {
                continue;
            }
            let poses: Vec<(Matrix3<f64>, Vector3<f64>)> =
                posed.iter().map(|p| (p.rotation, p.translation)).collect();
            let (tilt, anchor, headings) =
                bundle_math::start_run(&poses, &legs.positions[*li]).map_err(|e| e.to_string())?;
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
                        let i = index_of(x.channel)?;
                        let image = [x.theta.tan(), x.phi.tan()];
                        (image[0].is_finite() && image[1].is_finite()).then_some(Observation {
                            sensor: i,
                            image,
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
            return Err(
                "no run has ten samples with a pose of four or more sensors over 30° of its turn".into(),
            );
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
        let shift = |a: &[f64; 3], b: &[f64; 3]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let shift3 = |a: &[f64; 3], b: &[f64; 3]| (Vector3::from(*a) - Vector3::from(*b)).norm();
        let max_shift = start_sensors
            .iter()
            .zip(&sol.sensors)
            .chain(legs.positions.iter().zip(&sol.legs))
            .map(|(a, b)| shift3(a, b))
            .fold(0.0, f64::max);
        let axis = sol.frame_tilt.transpose() * Vector3::z();
        let frame_tilt_deg = opts
            .refine_frame_tilt
            .then(|| axis.z.clamp(-1.0, 1.0).acos().to_degrees());
        for (s, p) in sensors.iter_mut().zip(&sol.sensors) {
            s.position = *p;
            // Radii about the refined legs, and the ratio residual they leave.
            for (leg, r) in s.radii.iter_mut() {
                if let Some(l) = leg_names.iter().position(|n| n == leg) {
                    *r = shift(p, &sol.legs[l]);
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
}

/// Calibrates from recordings loaded by `io::swivel_args::load`.
pub fn calibrate_recordings(
    frame: &FrameSpec,
    recs: &[SwivelRecording],
    opts: &Options,
    progress: &mut dyn FnMut(Stage),
) -> Result<Calibration> {
    let files: Vec<String> = recs.iter().map(|r| r.path.display().to_string()).collect();
    let runs: Vec<(&str, &Decoded, Option<&str>)> = recs
        .iter()
        .zip(&files)
        .map(|(r, f)| (r.leg.as_str(), &r.decoded, Some(f.as_str())))
        .collect();
    calibrate_decoded(frame, &runs, opts, progress)
}

fn sensor_label(channel: u8, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("sensor {n} (channel {channel})"),
        None => format!("sensor on channel {channel}"),
    }
}

fn pairing_name(p: Pairing) -> &'static str {
    match p {
        Pairing::InterpolateTheta => "interpolate_theta",
        Pairing::AsMeasured => "as_measured",
    }
}

impl Calibration {
    /// `report.json` (`shared/spec/cli-and-files.md`), with conic quality per sensor and leg.
    pub fn to_json(&self) -> Value {
        let legs: Vec<Value> = self
            .leg_names
            .iter()
            .enumerate()
            .map(|(i, n)| json!({"name": n, "position": self.legs.positions[i], "design": self.legs.design[i]}))
            .collect();
        let (source, reason) = match &self.legs.source {
            LegSource::Fitted => ("fitted", Value::Null),
            LegSource::Joint => ("joint", Value::Null),
            LegSource::Design(w) => ("design", json!(w)),
        };
        let sensors: Vec<Value> = self
            .sensors
            .iter()
            .map(|s| {
                let conics: serde_json::Map<String, Value> = self
                    .tracks
                    .iter()
                    .filter(|t| t.channel == s.channel)
                    .map(|t| {
                        let v = match &t.conic {
                            Ok(c) => json!({
                                "samples": c.fit.points,
                                "inliers": c.fit.inliers,
                                "rms_sampson": c.fit.rms,
                                "threshold": c.fit.threshold,
                                "centre": c.ellipse.centre,
                                "semi_axes": c.ellipse.semi_axes,
                                "angle": c.ellipse.angle,
                                "unit_circle_distance": c.unit_distance,
                                "coefficients": c.fit.conic.coeffs,
                            }),
                            Err(why) => json!({"samples": t.theta.len(), "error": why}),
                        };
                        (self.leg_names[t.leg].clone(), v)
                    })
                    .collect();
                json!({
                    "channel": s.channel,
                    "name": s.name,
                    "position": s.position,
                    "design": s.design,
                    "ratios": s.ratios,
                    "residual": s.residual,
                    "radii": s.radii,
                    "max_leg": s.max_leg,
                    "conics": conics,
                    "skipped": s.skipped,
                })
            })
            .collect();
        json!({
            "legs": legs,
            "leg_fit": {
                "source": source,
                "reason": reason,
                "rms": self.legs.rms,
                "design_rms": self.legs.design_rms,
                "distances": self.legs.distances,
            },
            "sensors": sensors,
            "runs": self.runs,
            "pairing": pairing_name(self.pairing),
            "refinement": self.refinement,
            "model": if self.refinement.refined && self.refinement.frame_tilt_deg.is_some() {
                "radius = distance from the vertical swivel axis through the leg tip, then a bundle adjustment of all swivel image points (frame turning about the table normal through the leg tip, the frame tilted on the table); sensors' relative heights measured, their mean height and common slope kept from the frame file"
            } else if self.refinement.refined {
                "radius = distance from the vertical swivel axis through the leg tip, then a bundle adjustment of all swivel image points (frame turning about the table normal through the leg tip, B's z the table normal); sensors' relative heights measured, mean height kept from the frame file"
            } else {
                "radius = distance from the vertical swivel axis through the leg tip; sensor z kept from the frame file"
            },
        })
    }

    /// The legs as the seed paper's Table 1 (millimetres).
    pub fn legs_table(&self) -> String {
        legs_table(&self.legs, &self.leg_names)
    }

    /// Ratios and positions as the seed paper's Table 2, and what each run lost.
    pub fn sensors_table(&self) -> String {
        let mut s = String::new();
        let legs: Vec<&String> = self
            .leg_names
            .iter()
            .filter(|n| self.runs.iter().any(|r| &r.leg == *n))
            .collect();
        let _ = writeln!(s, "Sensors: radius ratios and positions [m]");
        let mut head = format!("{:<10}", "sensor");
        for l in &legs {
            let _ = write!(head, " {:>7}", format!("ρ {l}"));
        }
        let _ = write!(
            head,
            " {:>10} {:>10} {:>10} {:>10} {:>10}",
            "x", "y", "design x", "design y", "resid mm"
        );
        let _ = writeln!(s, "{head}");
        for x in &self.sensors {
            let name = x.name.clone().unwrap_or_else(|| format!("ch {}", x.channel));
            let _ = write!(s, "{name:<10}");
            for l in &legs {
                match x.ratios.get(*l) {
                    Some(r) => {
                        let _ = write!(s, " {r:>7.4}");
                    }
                    None => {
                        let _ = write!(s, " {:>7}", "-");
                    }
                }
            }
            let _ = writeln!(
                s,
                " {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>10.4}",
                x.position[0],
                x.position[1],
                x.design[0],
                x.design[1],
                x.residual * 1e3
            );
            for (leg, why) in &x.skipped {
                let _ = writeln!(s, "  (leg {leg} not used: {why})");
            }
        }
        let _ = writeln!(s, "\nRuns");
        let _ = writeln!(
            s,
            "{:<6} {:>8} {:>8} {:>8} {:>10} {:>8} {:>7} {:>7} {:>8}  fcal",
            "leg", "samples", "pulses", "hits", "bad frames", "dropped", "kept", "worst", "seconds"
        );
        for r in &self.runs {
            let _ = writeln!(
                s,
                "{:<6} {:>8} {:>8} {:>8} {:>10} {:>8} {:>6.1}% {:>6.1}% {:>8.1}  {}",
                r.leg,
                r.samples,
                r.pulses,
                r.hits,
                r.bad_frames,
                r.dropped,
                r.kept * 100.0,
                r.kept_worst * 100.0,
                r.duration,
                match (&r.fcal_from, r.fcal_applied) {
                    (Some(leg), _) => format!("from {leg}"),
                    (None, true) => "applied".into(),
                    (None, false) => "no".into(),
                }
            );
        }
        let _ = writeln!(
            s,
            "(kept: the sensors' share of the θ+φ sample slots from a run's first sample to its last, \
             worst: the sensor that kept least; lost frames, dropped pulses and occlusion lower them)"
        );
        let model = if self.refinement.refined {
            let tilt = match self.refinement.frame_tilt_deg {
                Some(t) => format!("; frame tilted {t:.3}° on the table, height slope kept"),
                None => String::new(),
            };
            format!(
                "radius about the vertical swivel axis, then the bundle adjustment (sensors' relative \
                 heights measured, mean height kept from the frame file{tilt})"
            )
        } else {
            "radius about the vertical swivel axis; z kept from the frame file".to_string()
        };
        let _ = writeln!(
            s,
            "Model: {model}. Pairing: {}.",
            crate::validate::pairing_note(self.pairing)
        );
        s
    }
}

/// Table 1 of the seed paper: design and estimated leg positions, and the distances (mm).
pub fn legs_table(sol: &LegSolution, names: &[String]) -> String {
    let mut s = String::new();
    match &sol.source {
        LegSource::Fitted => {
            let _ = writeln!(
                s,
                "Legs: least squares on {} measured distances, placed on the design",
                sol.distances.len()
            );
        }
        LegSource::Joint => {
            let _ = writeln!(
                s,
                "Legs: least squares on {} measured distances and the swivel radius ratios, placed on the design",
                sol.distances.len()
            );
        }
        LegSource::Design(why) => {
            let _ = writeln!(s, "Legs: DESIGN positions used — {why}");
        }
    }
    let _ = writeln!(
        s,
        "{:<8} {:>10} {:>10} {:>12} {:>12}",
        "leg", "design x", "design y", "estimated x", "estimated y"
    );
    for (i, n) in names.iter().enumerate() {
        let (d, p) = (sol.design[i], sol.positions[i]);
        let _ = writeln!(
            s,
            "{n:<8} {:>10.1} {:>10.1} {:>12.2} {:>12.2}",
            d[0] * 1e3,
            d[1] * 1e3,
            p[0] * 1e3,
            p[1] * 1e3
        );
    }
    if !sol.distances.is_empty() {
        let _ = writeln!(
            s,
            "{:<12} {:>10} {:>10} {:>10}",
            "distance", "measured", "fitted", "residual"
        );
        for d in &sol.distances {
            let _ = writeln!(
                s,
                "{:<12} {:>10.2} {:>10.2} {:>10.3}",
                format!("{}–{}", d.between[0], d.between[1]),
                d.measured * 1e3,
                d.fitted * 1e3,
                d.residual * 1e3
            );
        }
        let _ = writeln!(
            s,
            "RMS residual {:.3} mm; RMS offset from design {:.3} mm",
            sol.rms * 1e3,
            sol.design_rms * 1e3
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn busiest_station_wins() {
        let mk = |st: u8| Sample {
            station: st,
            window: 0,
            time: 0.0,
            sensors: vec![],
        };
        assert_eq!(busiest_station(&[mk(1), mk(0), mk(1)]), 1);
        assert_eq!(busiest_station(&[]), 0);
    }

    fn ellipse(a: f64, n: usize) -> Vec<[f64; 2]> {
        let e = Ellipse {
            centre: [0.02, -0.4],
            semi_axes: [a, 0.4 * a],
            angle: 0.3,
        };
        (0..n).map(|k| e.point(k as f64 * 0.01)).collect()
    }

    #[test]
    fn tracks_that_cannot_give_a_ratio_say_why() {
        let opts = Options::default();
        let ok = fit_track(&ellipse(0.05, 700), &opts).unwrap();
        assert!((ok.ellipse.semi_axes[0] - 0.05).abs() < 1e-12);
        let e = fit_track(&ellipse(0.05, 10), &opts).unwrap_err();
        assert!(e.contains("10 samples; at least 20"), "{e}");
        // A sensor 0.05 mm from the axis at ~1 m: the ellipse is 1e-4 across.
        let e = fit_track(&ellipse(5e-5, 700), &opts).unwrap_err();
        assert!(e.contains("almost on this leg's swivel axis"), "{e}");
        let line: Vec<[f64; 2]> = (0..100)
            .map(|k| [k as f64 * 1e-3, 0.5 * k as f64 * 1e-3])
            .collect();
        assert!(fit_track(&line, &opts).unwrap_err().contains("no ellipse"));
    }
}

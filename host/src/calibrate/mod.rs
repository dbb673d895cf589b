//! The swivel calibration (the seed paper, sections 5–6): decoded recordings → samples →
//! one ellipse per sensor and leg → radius ratios → sensor positions → report.
//!
//! The stages, in the order [`calibrate_decoded`] runs them: [`runs`] (each run's station
//! samples and what the link lost), [`tracks`] (one ellipse per sensor and leg), [`sensors`]
//! (ratios → positions, then the joint adjustment), [`bundle`] (the bundle adjustment's start
//! values and its result), [`report`] (JSON and tables).
//!
//! The geometry is `lighthouse_geometry::{legs, conic, circle, swivel}`; this module picks the
//! data, decides what to do when a piece is missing, and describes the result. Model choices
//! (see `lighthouse_geometry::swivel`): the radius of a sensor's circle is its distance from the
//! vertical swivel axis, so the ratio solution measures x and y and keeps z from the frame file;
//! the bundle adjustment then also measures the sensors' relative heights (their mean height
//! kept from the frame file). Frame B is the frame of the leg tips (the table plane through
//! them is its xy plane), as in the paper: a plate tilted on legs of unequal length is then
//! just a common slope of the sensor heights. The images cannot tell that slope from a tilt
//! of the frame on the table, so [`Options::bundle_frame_tilt`] (a tilt, with the frame
//! file's height slope kept) is an opt-in for frames whose heights are known better than their
//! legs.
//!
//! The ratios alone leave the frame's shape poorly conditioned (~20 µm off on the paper's frame,
//! which the pose amplifies into a validation σ four times that of the true positions), so by
//! default the ratio solution only starts a bundle adjustment of all swivel image points
//! (`lighthouse_geometry::bundle`, the [`Options::bundle`] stage), which brings the validation
//! σ to that of the true positions.

mod bundle;
mod options;
mod report;
mod runs;
mod sensors;
mod tracks;

pub use options::Options;
pub use report::legs_table;
pub use runs::RunSummary;
pub use sensors::SensorResult;
pub use tracks::{ConicResult, Track};

use crate::io::swivel_args::SwivelRecording;
use anyhow::{bail, Result};
use lighthouse_decode::{Decoded, Pairing, Sample, SampleOptions, StationSamples};
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::legs::{solve_legs, LegSolution, LegSource};
use lighthouse_geometry::rig::FrameSpec;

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
    pub bundle: BundleReport,
}

/// The bundle adjustment's account of itself.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BundleReport {
    /// Whether the adjustment ran and its positions replaced the ratio solution's.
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
    /// ([`Options::bundle_frame_tilt`]); by default B's z is the swivel axis.
    pub frame_tilt_deg: Option<f64>,
    /// Per run: leg, samples used, RMS image residual after.
    pub runs: Vec<BundleRunReport>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BundleRunReport {
    pub leg: String,
    pub samples: usize,
    pub rms: f64,
}

impl BundleReport {
    fn not_done(reason: impl Into<String>) -> Self {
        BundleReport {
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
    /// The conic fits of every run.
    Fits,
    Sensors,
}

/// Each run's samples of the base station the pipelines use ([`Decoded::station_samples`],
/// with the other runs as its session), one run per core: what [`calibrate_stations`] and
/// `validate::validate_stations` start from, so that a calibration and its validation decode
/// and correct each recording once.
pub fn station_samples(runs: &[(&str, &Decoded)], opts: &SampleOptions) -> Vec<StationSamples> {
    lighthouse_geometry::parallel::in_parallel(runs, |(_, decoded)| decoded.station_samples(opts, runs))
}

/// Calibrates `frame` from decoded runs `(leg name, recording, file name)`.
pub fn calibrate_decoded(
    frame: &FrameSpec,
    runs: &[(&str, &Decoded, Option<&str>)],
    opts: &Options,
    progress: &mut dyn FnMut(Stage),
) -> Result<Calibration> {
    // A leg the frame lacks is found before the work of sampling every run.
    index_runs(frame, runs)?;
    let session: Vec<(&str, &Decoded)> = runs.iter().map(|(l, d, _)| (*l, *d)).collect();
    let stations = station_samples(&session, &opts.samples);
    calibrate_stations(frame, runs, &stations, opts, progress)
}

/// Each run's leg index, or why a run has none (a leg the frame lacks, a leg recorded twice).
fn index_runs(frame: &FrameSpec, runs: &[(&str, &Decoded, Option<&str>)]) -> Result<Vec<usize>> {
    let mut indexed: Vec<usize> = Vec::with_capacity(runs.len());
    for (k, (leg, _, _)) in runs.iter().enumerate() {
        let Some(li) = frame.leg_index(leg) else {
            bail!("the frame has no leg \"{leg}\"");
        };
        if runs[..k].iter().any(|(l, _, _)| l == leg) {
            bail!("leg \"{leg}\" has two recordings");
        }
        indexed.push(li);
    }
    Ok(indexed)
}

/// [`calibrate_decoded`] from each run's station samples (`stations[k]` of `runs[k]`, from
/// [`station_samples`]).
pub fn calibrate_stations(
    frame: &FrameSpec,
    runs: &[(&str, &Decoded, Option<&str>)],
    stations: &[StationSamples],
    opts: &Options,
    progress: &mut dyn FnMut(Stage),
) -> Result<Calibration> {
    frame.validate()?;
    if stations.len() != runs.len() {
        bail!("{} runs but station samples of {}", runs.len(), stations.len());
    }
    progress(Stage::Legs);
    let mut legs = solve_legs(frame)?;
    let leg_names: Vec<String> = frame.legs.iter().map(|l| l.name.clone()).collect();
    let channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
    let indexed: Vec<(usize, &str, &Decoded, Option<&str>, &StationSamples)> = index_runs(frame, runs)?
        .into_iter()
        .zip(runs.iter().zip(stations))
        .map(|(li, ((leg, decoded, file), station))| (li, *leg, *decoded, *file, station))
        .collect();
    progress(Stage::Fits);
    // The runs' conic fits are independent: one run per core.
    let per_run =
        lighthouse_geometry::parallel::in_parallel(&indexed, |&(li, leg, decoded, file, station)| {
            let summary = RunSummary::of(leg, file, decoded, station, &channels);
            let fitted = tracks::fit_tracks(frame, li, &station.samples, opts);
            (summary, fitted, (li, station.samples.as_slice()))
        });
    let mut summaries: Vec<RunSummary> = Vec::with_capacity(runs.len());
    let mut tracks = Vec::new();
    let mut run_samples: Vec<(usize, &[Sample])> = Vec::with_capacity(runs.len());
    for (summary, fitted, samples) in per_run {
        summaries.push(summary);
        tracks.extend(fitted);
        run_samples.push(samples);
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
    let recorded: Vec<&String> = leg_names
        .iter()
        .filter(|n| summaries.iter().any(|r| &r.leg == *n))
        .collect();
    let mut sensors = sensors::place_sensors(frame, &legs, &leg_names, &tracks, &recorded)?;
    if opts.joint && legs.source == LegSource::Fitted {
        sensors::adjust_jointly(&mut legs, &mut sensors, &leg_names, opts)?;
    }
    let bundle = if !opts.bundle {
        BundleReport::not_done("disabled")
    } else if let LegSource::Design(_) = legs.source {
        BundleReport::not_done("the legs have no measured distances: the scale is not defined")
    } else {
        match bundle::bundle(frame, &mut legs, &mut sensors, &leg_names, &run_samples, opts) {
            Ok(r) => r,
            Err(why) => BundleReport::not_done(why),
        }
    };

    let sensor_pos: Vec<Option<Point<B>>> = sensors.iter().map(|s| Some(s.position)).collect();
    let leg_pos: Vec<Option<Point<B>>> = match legs.source {
        LegSource::Fitted | LegSource::Joint => legs.positions.iter().map(|p| Some(*p)).collect(),
        LegSource::Design(_) => vec![None; legs.positions.len()],
    };
    let calibrated = frame.with_measured(&sensor_pos, &leg_pos);
    Ok(Calibration {
        legs,
        leg_names,
        sensors,
        runs: summaries,
        tracks,
        pairing: opts.samples.pairing,
        frame: calibrated,
        bundle,
    })
}

/// Calibrates from recordings loaded by `io::swivel_args::load`, given their station samples
/// (`stations[k]` of `recs[k]`, from [`station_samples`]).
pub fn calibrate_recordings(
    frame: &FrameSpec,
    recs: &[SwivelRecording],
    stations: &[StationSamples],
    opts: &Options,
    progress: &mut dyn FnMut(Stage),
) -> Result<Calibration> {
    let files: Vec<String> = recs.iter().map(|r| r.path.display().to_string()).collect();
    let runs: Vec<(&str, &Decoded, Option<&str>)> = recs
        .iter()
        .zip(&files)
        .map(|(r, f)| (r.leg.as_str(), &r.decoded, Some(f.as_str())))
        .collect();
    calibrate_stations(frame, &runs, stations, opts, progress)
}

#[cfg(test)]
mod tests {
    use super::tracks::fit_track;
    use super::*;
    use lighthouse_geometry::conic::Ellipse;
    use lighthouse_geometry::image::ImagePoint;

    fn ellipse(a: f64, n: usize) -> Vec<ImagePoint> {
        let e = Ellipse {
            centre: ImagePoint::new(0.02, -0.4),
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
        let line: Vec<ImagePoint> = (0..100)
            .map(|k| ImagePoint::new(k as f64 * 1e-3, 0.5 * k as f64 * 1e-3))
            .collect();
        assert!(fit_track(&line, &opts).unwrap_err().contains("no ellipse"));
    }
}

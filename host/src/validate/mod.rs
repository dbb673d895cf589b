//! Validation of a frame by its swivel recordings (the seed paper, section 7, Table 3).
//!
//! Per recording (one swivel leg): decoded samples → image points `(tan θ, tan φ)` → the pose of
//! every sample → the swivel point in frame C (all-sensor pose, and the paper's trimmed mean over
//! sensor triplets) → its mean, σ and σ/‖p̄‖. Everything is done twice, with the frame's current
//! (measured, after `calibrate`) positions and with its design positions, so the two columns of
//! Table 3 come side by side; a frame without `design` values gives the same numbers twice.

mod report;

use crate::io::swivel_args::SwivelRecording;
use anyhow::{bail, Result};
use lighthouse_decode::{Decoded, FcalApplied, Pairing, Sample, SampleOptions, StationSamples};
use lighthouse_geometry::frames::{Point, B, C};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_geometry::validation::{self, ImageSample, PathOptions, Spread};
use lighthouse_lh1::Slot;
use serde::Serialize;

/// How recordings become samples and poses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    /// How the runs' samples are made (as `calibrate` makes them).
    pub samples: SampleOptions,
    pub path: PathOptions,
}

/// The figures of one swivel leg with one set of positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Figures {
    /// Mean swivel point in frame C (all-sensor poses), metres.
    pub anchor: Point<C>,
    pub distance: f64,
    /// RMS distance of the per-sample swivel point from its mean (all-sensor poses).
    pub sigma: f64,
    pub relative: f64,
    /// The same with the triplet trimmed mean per sample.
    pub anchor_triplets: Point<C>,
    pub sigma_triplets: f64,
    pub relative_triplets: f64,
    /// Samples used (pose found, residual acceptable) and dropped.
    pub samples: usize,
    pub skipped: usize,
}

/// One leg's result: measured positions and design positions.
#[derive(Debug, Clone, PartialEq)]
pub struct LegValidation {
    pub name: String,
    pub measured: Figures,
    pub design: Figures,
    /// Whether the frame carries design values that differ from its positions.
    pub has_design: bool,
    /// Base-station slot whose samples were used.
    pub station: Slot,
    /// The factory calibration undone on the angles, if any.
    pub fcal: Option<FcalApplied>,
    /// Per used sample: time (s) and `‖pₙ − p̄‖` (m), measured and design positions (Fig. 10).
    pub times: Vec<f64>,
    pub deviations: Vec<f64>,
    pub design_times: Vec<f64>,
    pub design_deviations: Vec<f64>,
}

/// The result of `lighthouse validate`.
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    pub pairing: Pairing,
    pub legs: Vec<LegValidation>,
}

/// The image points of samples, per sample.
pub fn image_samples(samples: &[Sample]) -> Vec<ImageSample> {
    samples
        .iter()
        .map(|s| ImageSample {
            time: s.time,
            points: s
                .sensors
                .iter()
                .filter_map(|x| ImagePoint::from_angles(x.theta, x.phi).map(|p| (x.channel, p)))
                .collect(),
        })
        .collect()
}

fn figures(path: &validation::SwivelPath) -> Option<Figures> {
    let a: Spread = validation::spread(&path.points)?;
    let t = validation::spread(&path.triplet_points).unwrap_or(a);
    Some(Figures {
        anchor: a.mean,
        distance: a.distance,
        sigma: a.sigma,
        relative: a.relative,
        anchor_triplets: t.mean,
        sigma_triplets: t.sigma,
        relative_triplets: t.relative,
        samples: path.points.len(),
        skipped: path.skipped,
    })
}

/// A set of positions: the sensors (channel, frame-B position) and the leg.
type Positions = (Vec<(u8, Point<B>)>, Point<B>);

/// One leg's validation before its paths: the image points and the two sets of positions.
struct LegInput<'a> {
    name: &'a str,
    images: Vec<ImageSample>,
    station: Slot,
    fcal: Option<FcalApplied>,
    measured: Positions,
    /// `None` when the frame's design values are its positions.
    design: Option<Positions>,
}

fn leg_input<'a>(frame: &FrameSpec, leg: &'a str, station: &StationSamples) -> Result<LegInput<'a>> {
    leg_input_with(frame, leg, station, image_samples(&station.samples))
}

/// [`leg_input`] with the image points of `station`'s samples already made.
fn leg_input_with<'a>(
    frame: &FrameSpec,
    leg: &'a str,
    station: &StationSamples,
    images: Vec<ImageSample>,
) -> Result<LegInput<'a>> {
    let Some(li) = frame.leg_index(leg) else {
        bail!("the frame has no leg \"{leg}\"");
    };
    if images.is_empty() {
        bail!("leg {leg}: the recording holds no samples (no θ window followed by a φ window was decoded)");
    }
    let measured: Vec<(u8, Point<B>)> = frame.sensors.iter().map(|s| (s.channel, s.position)).collect();
    let design: Vec<(u8, Point<B>)> = frame
        .sensors
        .iter()
        .map(|s| (s.channel, frame.sensor_design(s)))
        .collect();
    let leg_spec = &frame.legs[li];
    let leg_design = leg_spec.design.unwrap_or(leg_spec.position);
    let has_design = measured != design || leg_spec.position != leg_design;
    Ok(LegInput {
        name: leg,
        images,
        station: station.slot,
        fcal: station.fcal.clone(),
        measured: (measured, leg_spec.position),
        design: has_design.then_some((design, leg_design)),
    })
}

/// A leg's figures from its two paths (`design` `None`: the frame has no design values).
fn leg_result(
    input: LegInput,
    path_m: validation::SwivelPath,
    path_d: Option<validation::SwivelPath>,
) -> Result<LegValidation> {
    let (leg, station) = (input.name, input.station);
    let Some(fm) = figures(&path_m) else {
        bail!(
            "leg {leg}: none of {} samples (station {station}) gave a pose: each needs three or more sensors of the frame",
            input.images.len()
        );
    };
    let has_design = path_d.is_some();
    let (path_d, fd) = match path_d {
        Some(p) => {
            // No pose with the design positions: every figure undefined (JSON null), none
            // borrowed.
            let nan = Point::new(f64::NAN, f64::NAN, f64::NAN);
            let f = figures(&p).unwrap_or(Figures {
                anchor: nan,
                distance: f64::NAN,
                sigma: f64::NAN,
                relative: f64::NAN,
                anchor_triplets: nan,
                sigma_triplets: f64::NAN,
                relative_triplets: f64::NAN,
                samples: 0,
                skipped: p.skipped,
            });
            (p, f)
        }
        None => (path_m.clone(), fm),
    };
    Ok(LegValidation {
        name: leg.to_string(),
        measured: fm,
        design: fd,
        has_design,
        station,
        fcal: input.fcal,
        deviations: validation::SwivelPath::deviations(&path_m.points),
        times: path_m.times,
        design_deviations: validation::SwivelPath::deviations(&path_d.points),
        design_times: path_d.times,
    })
}

/// Validates one leg from one base station's samples (paired and, if wanted, fcal-corrected:
/// [`Decoded::station_samples`]).
pub fn validate_leg(
    frame: &FrameSpec,
    leg: &str,
    station: &StationSamples,
    opts: &PathOptions,
) -> Result<LegValidation> {
    let input = leg_input(frame, leg, station)?;
    let path = |(sensors, leg): &Positions| validation::swivel_path(sensors, leg, &input.images, opts);
    let path_m = path(&input.measured);
    let path_d = input.design.as_ref().map(path);
    leg_result(input, path_m, path_d)
}

/// Validates decoded runs `(leg name, decoded recording)`: the function behind
/// `lighthouse validate`, for tests that hold recordings in memory.
pub fn validate_decoded(frame: &FrameSpec, runs: &[(&str, &Decoded)], opts: &Options) -> Result<Validation> {
    // The legs are independent: one per core.
    let stations = lighthouse_geometry::parallel::in_parallel(runs, |(_, decoded)| {
        decoded.station_samples(&opts.samples, runs)
    });
    let runs: Vec<(&str, &StationSamples)> = runs.iter().map(|(leg, _)| *leg).zip(&stations).collect();
    validate_stations(frame, &runs, opts)
}

/// [`validate_decoded`] from each leg's station samples (`Decoded::station_samples` with
/// `opts.samples`, as `calibrate::station_samples` gives them): a calibration's own
/// validation, without sampling its recordings again.
///
/// Every path (a leg with its measured positions, a leg with its design positions) is a task of
/// its own, the longest first: with one task per leg, three legs on two cores left one core
/// idle for a third of the time, and four legs let the last one run alone.
pub fn validate_stations(
    frame: &FrameSpec,
    runs: &[(&str, &StationSamples)],
    opts: &Options,
) -> Result<Validation> {
    validate_stations_with(frame, runs, opts, DesignPaths::default())
}

/// The paths of the legs with their design positions, computed before the frame they validate
/// exists: a calibration keeps its input's design values (`FrameSpec::with_measured`), and its
/// validation's design half does not depend on what it measures, so `calibrate --validate`
/// computes it while the calibration runs ([`design_paths`], [`validate_stations_with`]).
#[derive(Debug, Default)]
pub struct DesignPaths {
    /// The runs' legs and the options the paths were computed for.
    legs: Vec<String>,
    opts: PathOptions,
    /// Per run: what was computed ahead (`None`: the run gave no input).
    paths: Vec<Option<DesignPath>>,
}

/// One run's design half, computed ahead.
#[derive(Debug)]
struct DesignPath {
    /// The run's image points: the validation's measured half takes them too, rather than a
    /// tangent per angle again.
    images: Vec<ImageSample>,
    positions: Positions,
    path: validation::SwivelPath,
}

/// The design positions' path of each run `(leg, samples)` of `frame`, as
/// [`validate_stations`] computes it (whether or not `frame` has design values of its own).
pub fn design_paths(frame: &FrameSpec, runs: &[(&str, &StationSamples)], opts: &Options) -> DesignPaths {
    let paths = lighthouse_geometry::parallel::in_parallel(runs, |(leg, station)| {
        let input = leg_input(frame, leg, station).ok()?;
        let positions = input.design.unwrap_or(input.measured);
        let path = validation::swivel_path(&positions.0, &positions.1, &input.images, &opts.path);
        Some(DesignPath {
            images: input.images,
            positions,
            path,
        })
    });
    DesignPaths {
        legs: runs.iter().map(|(leg, _)| leg.to_string()).collect(),
        opts: opts.path,
        paths,
    }
}

/// Whether `images` are the image points of `samples`: one per sample, at the same times.
fn images_of(images: &[ImageSample], samples: &[Sample]) -> bool {
    images.len() == samples.len() && images.iter().zip(samples).all(|(i, s)| i.time == s.time)
}

/// [`validate_stations`], taking from `ahead` what was computed for the same legs, options and
/// samples (the samples' times are compared): every run's image points, and its design path
/// where the design positions are the same too. Anything else is computed here.
pub fn validate_stations_with(
    frame: &FrameSpec,
    runs: &[(&str, &StationSamples)],
    opts: &Options,
    ahead: DesignPaths,
) -> Result<Validation> {
    let same_runs = ahead.legs.len() == runs.len() && ahead.legs.iter().zip(runs).all(|(a, (b, _))| a == b);
    let mut ahead: Vec<Option<DesignPath>> = if same_runs && ahead.opts == opts.path {
        ahead.paths
    } else {
        runs.iter().map(|_| None).collect()
    };
    for (done, (_, station)) in ahead.iter_mut().zip(runs) {
        if done
            .as_ref()
            .is_some_and(|d| !images_of(&d.images, &station.samples))
        {
            *done = None;
        }
    }
    // The runs without image points yet make them, one per core.
    let built = lighthouse_geometry::parallel::in_parallel(&(0..runs.len()).collect::<Vec<_>>(), |&k| {
        let (leg, station) = runs[k];
        ahead[k].is_none().then(|| leg_input(frame, leg, station))
    });
    let mut paths = std::collections::HashMap::new();
    let mut inputs = Vec::with_capacity(runs.len());
    for (k, (built, done)) in built.into_iter().zip(ahead).enumerate() {
        let (leg, station) = runs[k];
        let input = match (built, done) {
            (Some(input), _) => input,
            (None, Some(done)) => {
                let input = leg_input_with(frame, leg, station, done.images);
                if let Ok(LegInput {
                    design: Some(want), ..
                }) = &input
                {
                    if *want == done.positions {
                        paths.insert((k, true), done.path);
                    }
                }
                input
            }
            (None, None) => unreachable!("a run without images ahead builds them"),
        };
        inputs.push(input);
    }
    // (leg, design?) of the legs with inputs and no path yet; design paths first (their
    // triplets cost more).
    let mut tasks: Vec<(usize, bool)> = Vec::new();
    for design in [true, false] {
        for (k, input) in inputs.iter().enumerate() {
            if let Ok(input) = input {
                if (!design || input.design.is_some()) && !paths.contains_key(&(k, design)) {
                    tasks.push((k, design));
                }
            }
        }
    }
    let computed = lighthouse_geometry::parallel::in_parallel(&tasks, |&(k, design)| {
        let input = inputs[k].as_ref().expect("a task has an input");
        let (sensors, leg) = if design {
            input.design.as_ref().expect("a design task has design positions")
        } else {
            &input.measured
        };
        validation::swivel_path(sensors, leg, &input.images, &opts.path)
    });
    paths.extend(tasks.into_iter().zip(computed));
    let legs = inputs
        .into_iter()
        .enumerate()
        .map(|(k, input)| {
            let input = input?;
            let path_m = paths.remove(&(k, false)).expect("a measured path per leg");
            let path_d = paths.remove(&(k, true));
            leg_result(input, path_m, path_d)
        })
        .collect();
    collect(legs, opts)
}

/// The legs' validations in run order, or the first leg's error.
fn collect(legs: Vec<Result<LegValidation>>, opts: &Options) -> Result<Validation> {
    Ok(Validation {
        pairing: opts.samples.pairing,
        legs: legs.into_iter().collect::<Result<Vec<_>>>()?,
    })
}

/// Validates recordings loaded by `io::swivel_args::load`.
pub fn validate_recordings(
    frame: &FrameSpec,
    recs: &[SwivelRecording],
    opts: &Options,
) -> Result<Validation> {
    let runs: Vec<(&str, &Decoded)> = recs.iter().map(|r| (r.leg.as_str(), &r.decoded)).collect();
    validate_decoded(frame, &runs, opts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_decode::SensorSample;
    use lighthouse_geometry::pose::BToC;
    use lighthouse_geometry::rig::{LegSpec, SensorSpec};
    use lighthouse_geometry::so3;
    use nalgebra::Vector3;

    fn frame(offset: f64) -> FrameSpec {
        let pos = [
            [0.0415, 0.0415],
            [0.0415, 0.2725],
            [0.2725, 0.2725],
            [0.2725, 0.0415],
        ];
        FrameSpec {
            name: None,
            sensors: pos
                .iter()
                .enumerate()
                .map(|(i, p)| SensorSpec {
                    channel: i as u8,
                    name: None,
                    position: Point::new(p[0] + if i == 1 { offset } else { 0.0 }, p[1], 0.035),
                    design: if offset != 0.0 {
                        Some(Point::new(p[0], p[1], 0.035))
                    } else {
                        None
                    },
                    normal: None,
                })
                .collect(),
            legs: [("l1", [0.0, 0.0]), ("l2", [0.0, 0.314]), ("l3", [0.314, 0.314])]
                .iter()
                .map(|(n, p)| LegSpec {
                    name: n.to_string(),
                    position: Point::new(p[0], p[1], 0.0),
                    design: None,
                })
                .collect(),
            distances: vec![],
        }
    }

    fn one_station(samples: Vec<Sample>) -> StationSamples {
        StationSamples {
            slot: Slot::First,
            samples,
            fcal: None,
        }
    }

    /// Noise-free samples of frame `truth` swivelling about leg `leg`.
    fn swivel(truth: &FrameSpec, leg: usize, n: usize) -> Vec<Sample> {
        let tilt = so3::exp(&Vector3::new(-0.45, 0.0, 0.0));
        let up = tilt * Vector3::new(0.0, 1.0, 0.0);
        let base = tilt * so3::exp(&Vector3::new(-std::f64::consts::FRAC_PI_2, 0.0, 0.0));
        let anchor = Vector3::new(-0.03, -0.45, 0.85);
        let p = truth.legs[leg].position.coords;
        (0..n)
            .map(|k| {
                let r = so3::exp(&(up * (k as f64 * 0.006))) * base;
                let pose = BToC::from_matrix_unchecked(r, anchor - r * p);
                let sensors = truth
                    .sensors
                    .iter()
                    .map(|s| {
                        let c = pose.transform(&s.position).coords;
                        SensorSample {
                            channel: s.channel,
                            theta: c.x.atan2(c.z),
                            phi: c.y.atan2(c.z),
                            t_theta: 0.0,
                            t_phi: 0.0,
                            interpolated: true,
                        }
                    })
                    .collect();
                Sample {
                    slot: Slot::First,
                    window: 2 * k as u64,
                    time: k as f64 / 60.0,
                    sensors,
                }
            })
            .collect()
    }

    #[test]
    fn noise_free_swivel_gives_zero_sigma_and_design_positions_do_worse() {
        let truth = frame(0.0);
        let samples = swivel(&truth, 0, 600);
        let v = validate_leg(
            &truth,
            "l1",
            &one_station(samples.clone()),
            &PathOptions::default(),
        )
        .unwrap();
        assert_eq!(v.measured.samples, 600);
        assert!(v.measured.sigma < 1e-12, "{}", v.measured.sigma);
        assert!(v.measured.sigma_triplets < 1e-11);
        assert!(!v.has_design);
        assert_eq!(v.design, v.measured);
        assert!((v.measured.distance - Vector3::<f64>::new(-0.03, -0.45, 0.85).norm()).abs() < 1e-12);

        // A "calibrated" frame whose measured positions are the truth and design is off by 3 mm.
        let mut cal = truth.clone();
        cal.sensors[1].design = Some(Point::new(0.0445, 0.2725, 0.035));
        let v = validate_leg(&cal, "l1", &one_station(samples.clone()), &PathOptions::default()).unwrap();
        assert!(v.has_design);
        assert!(v.measured.sigma < 1e-12);
        assert!(v.design.sigma > 1e-4, "{}", v.design.sigma);
        assert_eq!(v.deviations.len(), 600);
        assert!(v.design_deviations.iter().any(|&d| d > 1e-4));

        let json = Validation {
            pairing: Pairing::InterpolateTheta,
            legs: vec![v],
        }
        .to_json();
        let leg = &json["legs"][0];
        for key in [
            "name",
            "samples",
            "anchor",
            "distance",
            "sigma",
            "relative",
            "sigma_triplets",
            "design_sigma",
        ] {
            assert!(!leg[key].is_null(), "{key}");
        }
        assert_eq!(json["pairing"], "interpolate_theta");
    }

    #[test]
    fn unknown_leg_and_unusable_samples_are_errors() {
        let f = frame(0.0);
        let samples = swivel(&f, 0, 5);
        assert!(validate_leg(&f, "l9", &one_station(samples.clone()), &PathOptions::default()).is_err());
        let few: Vec<Sample> = samples
            .iter()
            .map(|s| Sample {
                sensors: s.sensors[..2].to_vec(),
                ..s.clone()
            })
            .collect();
        let e = validate_leg(&f, "l1", &one_station(few.clone()), &PathOptions::default()).unwrap_err();
        assert!(e.to_string().contains("three or more"), "{e}");
    }

    /// The pass over all legs, one task per path, gives each leg what it gives alone, in run
    /// order, with or without design values; the first failing leg in run order is the error.
    #[test]
    fn every_leg_of_a_pass_is_what_it_is_alone() {
        let truth = frame(0.0);
        let mut cal = truth.clone();
        cal.sensors[2].design = Some(Point::new(0.2705, 0.2725, 0.035));
        let stations: Vec<StationSamples> = (0..3).map(|l| one_station(swivel(&truth, l, 200))).collect();
        let names = ["l1", "l2", "l3"];
        let runs: Vec<(&str, &StationSamples)> = names.iter().copied().zip(&stations).collect();
        for f in [&truth, &cal] {
            let v = validate_stations(f, &runs, &Options::default()).unwrap();
            assert_eq!(v.legs.len(), 3);
            for (leg, (name, station)) in v.legs.iter().zip(&runs) {
                assert_eq!(
                    leg,
                    &validate_leg(f, name, station, &PathOptions::default()).unwrap()
                );
            }
        }
        let few = one_station(
            stations[0]
                .samples
                .iter()
                .map(|s| Sample {
                    sensors: s.sensors[..2].to_vec(),
                    ..s.clone()
                })
                .collect(),
        );
        let bad = [("l1", &stations[0]), ("l2", &few), ("l9", &stations[2])];
        let e = validate_stations(&cal, &bad, &Options::default()).unwrap_err();
        assert!(e.to_string().starts_with("leg l2: "), "{e}");
    }

    /// What was computed ahead is taken when legs, options and samples match (to show it, a
    /// design path ahead is marked here: the figures are then its own), the design path only
    /// for the same design positions; for other samples, options or positions everything is
    /// computed anew.
    #[test]
    fn design_paths_ahead_are_taken_only_for_the_same_samples_and_positions() {
        let truth = frame(0.0);
        let cal = truth.with_measured(&[None, None, Some(Point::new(0.2705, 0.2725, 0.035)), None], &[]);
        let one: Vec<StationSamples> = (0..2).map(|l| one_station(swivel(&truth, l, 150))).collect();
        let other: Vec<StationSamples> = (0..2).map(|l| one_station(swivel(&truth, l, 90))).collect();
        fn runs(st: &[StationSamples]) -> Vec<(&'static str, &StationSamples)> {
            ["l1", "l2"].into_iter().zip(st).collect()
        }
        let opts = Options::default();
        let plain = validate_stations(&cal, &runs(&one), &opts).unwrap();
        let marked = |f: &FrameSpec, samples: &[StationSamples], o: &Options| {
            let mut ahead = design_paths(f, &runs(samples), o);
            for p in ahead.paths.iter_mut().flatten() {
                p.path.skipped = 12345;
            }
            ahead
        };
        // The design positions of `cal` are `truth`'s positions: its paths are taken.
        let v = validate_stations_with(&cal, &runs(&one), &opts, marked(&truth, &one, &opts)).unwrap();
        for k in 0..2 {
            assert_eq!(v.legs[k].measured, plain.legs[k].measured);
            assert_eq!(v.legs[k].design.skipped, 12345);
            assert_eq!(v.legs[k].design.sigma, plain.legs[k].design.sigma);
        }
        // Other samples, other design positions, or other options: computed here.
        let mut moved = truth.clone();
        moved.sensors[0].position = Point::new(0.0425, 0.0415, 0.035);
        let no_triplets = Options {
            path: PathOptions {
                triplets: false,
                ..opts.path
            },
            ..opts
        };
        for ahead in [
            marked(&truth, &other, &opts),
            marked(&moved, &one, &opts),
            marked(&truth, &one, &no_triplets),
        ] {
            let v = validate_stations_with(&cal, &runs(&one), &opts, ahead).unwrap();
            for k in 0..2 {
                assert_eq!(v.legs[k].measured, plain.legs[k].measured);
                assert_eq!(v.legs[k].design, plain.legs[k].design);
            }
        }
    }

    /// The independent vectors, decoded for real: with the true sensor and leg positions the
    /// swivel point stays put (σ limited by tick quantisation and θ interpolation) and lands on
    /// the true anchor; with the CAD positions it wanders by millimetres.
    #[test]
    fn independent_vectors_true_positions_pin_the_anchor() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/vectors/swivel-paper");
        let truth: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(format!("{dir}/truth.json")).unwrap()).unwrap();
        let v3 = |v: &serde_json::Value| -> [f64; 3] {
            [
                v[0].as_f64().unwrap(),
                v[1].as_f64().unwrap(),
                v[2].as_f64().unwrap(),
            ]
        };
        let mut f = crate::io::frame_file::read(std::path::Path::new(&format!("{dir}/frame.toml"))).unwrap();
        for (i, s) in f.sensors.iter_mut().enumerate() {
            s.design = Some(s.position);
            s.position = v3(&truth["sensors"][i]).into();
        }
        for (i, l) in f.legs.iter_mut().enumerate() {
            l.design = Some(l.position);
            l.position = v3(&truth["legs"][i]).into();
        }
        let bytes = std::fs::read(format!("{dir}/swivel-l1.lhs")).unwrap();
        let decoded = lighthouse_decode::decode_recording(&bytes);
        let v = validate_decoded(&f, &[("l1", &decoded)], &Options::default()).unwrap();
        let l = &v.legs[0];
        let anchor = Vector3::from(v3(&truth["runs"]["l1"]["anchor_c"]));
        assert!(l.measured.samples > 1000, "{}", l.measured.samples);
        assert!(l.measured.sigma < 1e-4, "{}", l.measured.sigma);
        assert!(l.measured.sigma_triplets < 1e-4, "{}", l.measured.sigma_triplets);
        assert!((l.measured.anchor.coords - anchor).norm() < 1e-4);
        assert!(
            l.design.sigma > 10.0 * l.measured.sigma,
            "{} vs {}",
            l.design.sigma,
            l.measured.sigma
        );
        // As measured, the 8.33 ms between θ and φ shows as a larger spread.
        let mut opts = Options::default();
        opts.samples.pairing = Pairing::AsMeasured;
        let raw = validate_decoded(&f, &[("l1", &decoded)], &opts).unwrap();
        assert!(raw.legs[0].measured.sigma > l.measured.sigma);
    }
}

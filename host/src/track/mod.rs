//! `lighthouse track`: the 6-DoF pose over time of an object whose sensor positions are known,
//! from one or two LH1 base stations.
//!
//! The estimation is `lighthouse_geometry::track`'s; this module is what turns a user's inputs
//! into its observations and its results into the spec's outputs
//! (`shared/spec/cli-and-files.md`, "track --out POSES.csv"; user documentation in
//! `docs/track.md`):
//!
//! * [`input`]: a recording or a hits CSV as sweep hits and OOTX blocks; [`live`]: a serial
//!   port, decoded as the bytes come.
//! * [`object`]: the frame file's sensors and the channel → sensor map (hits of channels the
//!   frame lacks are counted, not used).
//! * [`setup`]: which stations, in which frame, whose factory calibration.
//! * [`unfiltered`] (`--filter none`) and [`filtered`] (`--filter ekf`): the two estimators,
//!   both fed window by window ([`Tracker`]), so files and live ports go the same way.
//! * [`stats`] and [`report`]: the counts, the summary table, the CSV rows and the JSON.
//! * `crate::plot::track`: the figure.

pub mod filtered;
pub mod input;
pub mod live;
pub mod object;
pub mod report;
pub mod setup;
pub mod stats;
pub mod unfiltered;

use input::{AngleHit, Angles};
use lighthouse_geometry::frames::BToW;
use lighthouse_geometry::track::ekf::{EkfOptions, LossCriteria};
use lighthouse_geometry::track::joint::JointOptions;
use lighthouse_geometry::track::Observation;
use lighthouse_lh1::Slot;
use nalgebra::Matrix6;
use object::{Object, UnknownChannels};
use setup::Setup;

/// Why `track` cannot run on its inputs (each is one line, `docs/errors.md`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    #[error("{file}: the frame has {count} sensors; a pose from one station needs at least {min}", min = object::MIN_SENSORS)]
    TooFewSensors { file: String, count: usize },
    #[error("{input} has angles of the station in slot {slot}, which {file} lacks; describe every station that sweeps (or leave --stations out to track from one)")]
    MissingStation { file: String, input: String, slot: Slot },
    #[error("{file}: the station in slot {slot} has id 0x{want:08X}, but {input} says 0x{seen:08X}: a stations file of other base stations, or their slots swapped")]
    WrongId {
        file: String,
        input: String,
        slot: Slot,
        want: u32,
        seen: u32,
    },
    #[error("{input}: no angle of the station in slot {slot} hits a sensor of the frame")]
    NoAngles { input: String, slot: Slot },
    #[error("{input}: no sweep hits a sensor of the frame (channels seen: {seen}; the frame's: {frame})")]
    NoSensorHit {
        input: String,
        seen: String,
        frame: String,
    },
}

/// Which estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    /// A pose per θ/φ window pair (and a joint pose per cycle with a stations file).
    None,
    /// The Kalman filter, updated by every angle.
    #[default]
    Ekf,
}

/// The choices of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOptions {
    pub filter: FilterKind,
    /// The station without a stations file (`None`: the busiest).
    pub station: Option<Slot>,
    /// Use the factory calibration (`--no-fcal`: false).
    pub fcal: bool,
    pub ekf: EkfOptions,
    pub loss: LossCriteria,
    /// The angle noise of every station (`None`: learnt per station, starting from
    /// `ekf.angle_sigma`).
    pub angle_sigma: Option<f64>,
}

impl Default for TrackOptions {
    fn default() -> Self {
        TrackOptions {
            filter: FilterKind::Ekf,
            station: None,
            fcal: true,
            ekf: EkfOptions::default(),
            loss: LossCriteria::default(),
            angle_sigma: None,
        }
    }
}

/// One pose of the output.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedPose {
    /// Seconds, the input's time base.
    pub time: f64,
    /// Of frame B in the output frame.
    pub pose: BToW,
    /// δp of frame B's origin, then δθ in B.
    pub covariance: Matrix6<f64>,
    /// Station indices (of the [`Setup`]) whose angles made it.
    pub stations: Vec<usize>,
    /// Angles used.
    pub sensors: usize,
    /// Their residual RMS, radians.
    pub rms: f64,
}

/// Either estimator, fed window by window.
// One per run, used per window: inline, not boxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Tracker {
    None(unfiltered::Unfiltered),
    Ekf(filtered::Filtered),
}

impl Tracker {
    pub fn new(object: &Object, setup: &Setup, options: &TrackOptions) -> Tracker {
        match options.filter {
            FilterKind::None => Tracker::None(unfiltered::Unfiltered::new(
                &object.positions,
                &setup.stations,
                setup.frame_of.is_none(),
                JointOptions {
                    sigma: options.angle_sigma.unwrap_or(options.ekf.angle_sigma),
                    ..JointOptions::default()
                },
                options.angle_sigma,
            )),
            FilterKind::Ekf => Tracker::Ekf(filtered::Filtered::new(
                &object.positions,
                &setup.stations,
                options.ekf,
                options.loss,
                options.angle_sigma,
            )),
        }
    }

    /// One station's window of angles.
    pub fn push(&mut self, window: &[Observation], out: &mut Vec<TrackedPose>) {
        match self {
            Tracker::None(t) => t.push(window, out),
            Tracker::Ekf(t) => t.push(window, out),
        }
    }

    pub fn finish(&mut self, out: &mut Vec<TrackedPose>) {
        match self {
            Tracker::None(t) => t.finish(out),
            Tracker::Ekf(t) => t.finish(out),
        }
    }

    pub fn stats(&self) -> &stats::Stats {
        match self {
            Tracker::None(t) => &t.stats,
            Tracker::Ekf(t) => &t.stats,
        }
    }

    /// The filter's angle noise per station (`None` for the unfiltered estimator).
    pub fn angle_sigmas(&self) -> Option<Vec<f64>> {
        match self {
            Tracker::None(_) => None,
            Tracker::Ekf(t) => Some(t.angle_sigmas()),
        }
    }
}

/// Hits → observations of the setup's stations and the object's sensors; hits of other
/// channels counted in `unknown`, of stations the setup does not use skipped.
pub fn observations(
    hits: &[AngleHit],
    object: &Object,
    setup: &Setup,
    unknown: &mut UnknownChannels,
) -> Vec<Observation> {
    hits.iter()
        .filter_map(|h| {
            let Some(sensor) = object.sensor(h.channel) else {
                unknown.count(h.channel);
                return None;
            };
            Some(Observation {
                time: h.time,
                window: h.window,
                station: setup.index(h.slot)?,
                sensor,
                axis: h.axis,
                angle: h.angle,
            })
        })
        .collect()
}

/// The setup of a file input: a stations file's (`stations` with its name), or the one station
/// asked for or hit most.
pub fn setup_for(
    angles: &Angles,
    object: &Object,
    stations: Option<(&lighthouse_geometry::stations::StationsSpec, &str)>,
    options: &TrackOptions,
) -> Result<Setup, TrackError> {
    let mut per_slot = [0usize; 2];
    for h in angles.hits.iter().filter(|h| object.sensor(h.channel).is_some()) {
        per_slot[h.slot.index()] += 1;
    }
    if per_slot == [0, 0] {
        let seen: std::collections::BTreeSet<u8> = angles.hits.iter().map(|h| h.channel).collect();
        let list = |c: &mut dyn Iterator<Item = u8>| c.map(|c| c.to_string()).collect::<Vec<_>>().join(", ");
        return Err(TrackError::NoSensorHit {
            input: angles.source.clone(),
            seen: list(&mut seen.into_iter()),
            frame: list(&mut object.channels.iter().copied()),
        });
    }
    match stations {
        Some((spec, file)) => {
            for slot in Slot::BOTH {
                if per_slot[slot.index()] > 0 && spec.station(slot).is_none() {
                    return Err(TrackError::MissingStation {
                        file: file.to_string(),
                        input: angles.source.clone(),
                        slot,
                    });
                }
            }
            Setup::from_file(spec, &angles.ootx, options.fcal, file, &angles.source)
        }
        None => {
            let slot = options.station.unwrap_or(if per_slot[1] > per_slot[0] {
                Slot::Second
            } else {
                Slot::First
            });
            if per_slot[slot.index()] == 0 {
                return Err(TrackError::NoAngles {
                    input: angles.source.clone(),
                    slot,
                });
            }
            Ok(Setup::single(slot, angles.ootx[slot.index()], options.fcal))
        }
    }
}

/// A whole file input tracked.
#[derive(Debug, Clone)]
pub struct TrackRun {
    pub poses: Vec<TrackedPose>,
    pub tracker: Tracker,
    pub unknown: UnknownChannels,
    /// Seconds from the first to the last angle used.
    pub span: f64,
}

/// Tracks the angles of a file input, window by window in time order.
pub fn track_angles(angles: &Angles, object: &Object, setup: &Setup, options: &TrackOptions) -> TrackRun {
    let mut unknown = UnknownChannels::default();
    let obs = observations(&angles.hits, object, setup, &mut unknown);
    let mut tracker = Tracker::new(object, setup, options);
    let mut poses = Vec::new();
    for w in obs.chunk_by(|a, b| a.window == b.window && a.station == b.station) {
        tracker.push(w, &mut poses);
    }
    tracker.finish(&mut poses);
    let span = match (obs.first(), obs.last()) {
        (Some(a), Some(b)) => b.time - a.time,
        _ => 0.0,
    };
    TrackRun {
        poses,
        tracker,
        unknown,
        span,
    }
}

//! `lighthouse stations`: the base stations' poses in one world frame W from recordings of a
//! known object (a frame file with at least four sensors) that both stations see.
//!
//! The estimation is `lighthouse_geometry::track::survey::solve_stations`: one joint
//! least-squares over station 1's pose in station 0's frame C and the object's poses (one for a
//! still object, a pose and its rates per A/B cycle for a moving one), every sweep angle with
//! its station's factory calibration forward, Huber weights then rejection of outliers. This
//! module reads the inputs ([`input`]), decides static or moving ([`motion`]), joins several
//! recordings as independent segments, and expresses the result in the W the user asked for
//! ([`World`]) as a stations file (the same format `import libsurvive` writes, so either works
//! downstream) and a report ([`report`]).
//!
//! **Segments.** Each recording keeps its own object poses: its windows are moved to a range of
//! their own (so no sample spans two recordings) and, when moving, its times after the previous
//! one's by [`SEGMENT_GAP`] seconds, where the motion prior between the last sample of one and
//! the first of the next carries no weight (its information falls as `Δt⁻⁵`); the report
//! gives each sample's time back in its recording's own time base. A still object in
//! several recordings is one pose per recording (the survey's nearest-pose model with one
//! sample per segment).

pub mod input;
pub mod motion;
pub mod report;

use anyhow::{bail, Result};
use lighthouse_geometry::frames::{Point, Pose, B, C};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_geometry::stations::{StationSpec, StationsSpec};
use lighthouse_geometry::track::survey::{
    solve_stations, Motion, SurveyError, SurveyOptions, SurveySolution,
};
use lighthouse_geometry::track::{Observation, Station};
use lighthouse_lh1::{Fcal, Slot};

pub use input::Segment;
pub use motion::MotionEvidence;

/// Seconds between segments on the joint time line (see the module documentation).
pub const SEGMENT_GAP: f64 = 1000.0;
/// Window numbers of segment `k` start at `k << SEGMENT_SHIFT`.
const SEGMENT_SHIFT: u32 = 40;

/// Which motion model to solve with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionChoice {
    /// Decide from the data: still unless a recording's per-cycle poses spread beyond their noise.
    Auto,
    /// One pose of the object for all angles of a recording.
    Static,
    /// A pose and its rates per A/B cycle, each angle at its own time.
    Moving,
}

/// The world frame of the output.
#[derive(Debug, Clone, PartialEq)]
pub enum World {
    /// The frame C of the station in this slot (default slot 0).
    Station(Slot),
    /// The world of an existing stations file: its slot-0 station's pose is kept, and station 1
    /// placed relative to it (to add a solved station to a surveyed room, or to keep the W of
    /// an earlier solve). The name is for the report.
    Slot0Of(StationSpec, String),
}

#[derive(Debug, Clone)]
pub struct Options {
    pub motion: MotionChoice,
    pub world: World,
    pub survey: SurveyOptions,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            motion: MotionChoice::Auto,
            world: World::Station(Slot::First),
            survey: SurveyOptions::default(),
        }
    }
}

/// What a solve found.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The stations file to write.
    pub stations: StationsSpec,
    pub report: report::Report,
    /// Things the user should know (printed as `warning: …`).
    pub warnings: Vec<String>,
    /// The geometry's solution (station 1 in slot 0's frame C), for tests and callers.
    pub solution: SurveySolution,
    pub motion: Motion,
}

/// Station 1 in slot 0's frame, and the stations in W, from `segments` of the object `frame`.
pub fn solve(frame: &FrameSpec, segments: &[Segment], options: &Options) -> Result<Outcome> {
    if frame.sensors.len() < 4 {
        bail!(
            "the frame has {} sensors; `stations` needs at least 4 (a pose from one station)",
            frame.sensors.len()
        );
    }
    if segments.is_empty() {
        bail!("no recordings given");
    }
    let object: Vec<Point<B>> = frame.sensors.iter().map(|s| s.position).collect();
    let (ootx, mut warnings) = input::common_ootx(segments)?;
    let fcal: [Option<Fcal>; 2] = ootx.map(|x| x.map(|(_, f)| f));
    let ids: [Option<u32>; 2] = ootx.map(|x| x.map(|(id, _)| id));
    if let World::Slot0Of(spec, name) = &options.world {
        if let (Some(a), Some(b)) = (spec.id, ids[0]) {
            if a != b {
                bail!("{name}: its slot-0 station is 0x{a:08X} but the recordings' slot 0 is 0x{b:08X}");
            }
        }
    }

    // Motion: forced, or static unless some segment's view says it moved.
    let evidence: Vec<(usize, MotionEvidence)> = segments
        .iter()
        .enumerate()
        .flat_map(|(k, s)| {
            motion::detect(&object, fcal, &s.observations)
                .into_iter()
                .map(move |e| (k, e))
        })
        .collect();
    let moving = match options.motion {
        MotionChoice::Static => false,
        MotionChoice::Moving => true,
        MotionChoice::Auto => evidence.iter().any(|(_, e)| e.moving),
    };

    // The joint time line (see the module documentation).
    let mut observations: Vec<Observation> = Vec::new();
    let mut offsets = Vec::new();
    let mut t0 = 0.0;
    for (k, s) in segments.iter().enumerate() {
        let start = s
            .observations
            .iter()
            .map(|o| o.time)
            .fold(f64::INFINITY, f64::min);
        let end = s
            .observations
            .iter()
            .map(|o| o.time)
            .fold(f64::NEG_INFINITY, f64::max);
        let shift = if k == 0 { 0.0 } else { t0 - start };
        offsets.push(shift);
        observations.extend(s.observations.iter().map(|o| Observation {
            time: o.time + shift,
            window: ((k as u64) << SEGMENT_SHIFT) + o.window,
            ..*o
        }));
        t0 = end + shift + SEGMENT_GAP;
    }
    let mut survey = options.survey;
    survey.motion = match (moving, segments.len()) {
        (true, _) => Motion::Moving,
        (false, 1) => Motion::Static,
        // One sample per segment: a still pose per recording.
        (false, _) => {
            survey.windows_per_sample = 1 << SEGMENT_SHIFT;
            Motion::NearestPose
        }
    };
    let solution = solve_stations(&object, fcal, &observations, &survey).map_err(|e| match e {
        SurveyError::NoCommonSample => anyhow::anyhow!(
            "the object is never seen by both stations at once: no {} has angles of at least {} sensors on both axes from each station",
            if moving { "A/B cycle" } else { "recording" },
            4
        ),
        e => anyhow::anyhow!("cannot solve the stations: {e}"),
    })?;

    let relative = Station::new(solution.station.pose, fcal[1]);
    let world = in_world(&relative, &options.world, fcal);
    let stations = StationsSpec {
        stations: Slot::BOTH
            .iter()
            .zip(&world)
            .map(|(&slot, st)| st.to_spec(slot, ids[slot.index()]))
            .collect(),
    };
    stations
        .validate()
        .map_err(|e| anyhow::anyhow!("the solved stations are not valid: {e}"))?;
    if ids.iter().any(Option::is_none) {
        warnings.push("the stations file has no id for a station without OOTX data; downstream commands will not check it".into());
    }
    let report = report::Report::new(report::Parts {
        segments,
        frame,
        observations: &observations,
        offsets: &offsets,
        shift: SEGMENT_SHIFT,
        solution: &solution,
        stations: &stations,
        world: &options.world,
        motion: if moving { "moving" } else { "static" },
        choice: options.motion,
        evidence: &evidence,
    });
    Ok(Outcome {
        stations,
        report,
        warnings,
        solution,
        motion: survey.motion,
    })
}

/// Both stations in the requested W, from station 1 in slot 0's frame.
fn in_world(relative: &Station, world: &World, fcal: [Option<Fcal>; 2]) -> [Station; 2] {
    // The survey's W is slot 0's frame C, so station 1's pose there is one from a frame C to
    // another.
    let c1_to_c0: Pose<C, C> = relative.pose.renamed();
    match world {
        World::Station(Slot::First) => [Station::reference(fcal[0]), *relative],
        World::Station(Slot::Second) => [
            Station::new(c1_to_c0.inverse().renamed(), fcal[0]),
            Station::reference(fcal[1]),
        ],
        World::Slot0Of(spec, _) => {
            let s0 = Station::from_spec(spec);
            [
                Station::new(s0.pose, fcal[0]),
                Station::new(s0.pose * c1_to_c0, fcal[1]),
            ]
        }
    }
}

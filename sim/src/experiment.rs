//! A whole synthetic experiment: one recording per swivel leg, the user's frame file, and the
//! truth to grade a calibration against.

use std::path::Path;

use lighthouse_geometry::rig::FrameSpec;
use lighthouse_lh1::Fcal;
use serde::Serialize;

use crate::body::Body;
use crate::bytes::{make_bytes, Backend};
use crate::error::SimError;
use crate::render::{Run, World};
use crate::scene::Scene;
use crate::station::{build_stations, Station};

/// How to run a scene.
#[derive(Clone, Debug, Default)]
pub struct SimOptions {
    /// Overrides the scene's seed.
    pub seed: Option<u64>,
    /// Overrides the scene's turns per leg.
    pub turns: Option<u32>,
    /// Length of each recording in seconds (overrides the motion's natural length).
    pub duration: Option<f64>,
    /// Make the bytes with the rust-hdl simulation of the gateware instead of its model.
    pub gateware: bool,
    /// Show progress bars on the terminal.
    pub progress: bool,
}

/// What `simulate` produced.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// The user's view: design positions and hand-measured leg distances.
    pub frame: FrameSpec,
    /// (leg name, recording bytes), one per swivel leg in the scene's order.
    pub recordings: Vec<(String, Vec<u8>)>,
    /// What really was (written as `truth.json`).
    pub truth: Truth,
    /// The full per-run truth: pin pulses, every hit with its true angles, every window.
    pub runs: Vec<Run>,
}

/// `truth.json`. Sensors and legs in frame B; `anchor` in the master station's frame C.
#[derive(Clone, Debug, Serialize)]
pub struct Truth {
    pub scene: String,
    pub seed: u64,
    pub sensors: Vec<SensorTruth>,
    pub legs: Vec<LegTruth>,
    /// The master station (the only one in a one-station scene).
    pub lighthouse: StationTruth,
    pub base_station_id: u32,
    pub stations: Vec<StationTruth>,
    /// Rotation of frame B relative to level when it stands on the table (rows).
    pub frame_tilt: [[f64; 3]; 3],
    pub gateware: GatewareTruth,
    pub distances: Vec<DistanceTruth>,
    pub runs: Vec<RunTruth>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SensorTruth {
    pub channel: u8,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// True optical centre.
    pub position: [f64; 3],
    pub design: [f64; 3],
    pub normal: [f64; 3],
}

#[derive(Clone, Debug, Serialize)]
pub struct LegTruth {
    pub name: String,
    pub position: [f64; 3],
    pub design: [f64; 3],
}

#[derive(Clone, Debug, Serialize)]
pub struct StationTruth {
    pub id: u32,
    pub fw_version: u16,
    /// Origin of frame C in the table frame (table top z = 0, z up).
    pub position: [f64; 3],
    /// Rows are the axes of frame C in the table frame: `p_C = R (p_W − position)`.
    pub rotation: [[f64; 3]; 3],
    /// As sent over OOTX (after half-precision rounding).
    pub fcal: Fcal,
    /// Window length (sync to sync), world seconds.
    pub window: f64,
    /// Flash delay after the master's.
    pub delay: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct GatewareTruth {
    pub clock_hz: u32,
    /// Gateware tick = world time × (1 + clock_ppm·1e-6) × clock_hz.
    pub clock_ppm: f64,
    pub sensors: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct DistanceTruth {
    pub between: [String; 2],
    pub length: f64,
    pub measured: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct RunTruth {
    pub leg: String,
    pub file: String,
    /// True swivel point (the anchor; the centre of its circle if the cap has play) in the
    /// master's frame C.
    pub anchor: [f64; 3],
    /// The anchor (centre of the swivel) in each station's frame C, index = station.
    pub anchor_by_station: Vec<[f64; 3]>,
    pub duration: f64,
    /// Full turns completed within the recording.
    pub turns: usize,
    pub windows: usize,
    pub pulses: usize,
    pub hits: usize,
    pub bytes: usize,
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [0, 1, 2].map(|c| m[(r, c)]))
}

fn station_truth(s: &Station) -> StationTruth {
    StationTruth {
        id: s.info.id,
        fw_version: s.info.fw_version,
        position: s.position.into(),
        rotation: rows(&s.rotation),
        fcal: s.info.fcal,
        window: s.window,
        delay: s.delay,
    }
}

/// The world part of [`simulate`] alone: every run's pin pulses and truth, no bytes.
pub fn pin_pulses(scene: &Scene, opts: &SimOptions) -> Result<Vec<Run>, SimError> {
    let p = Prepared::new(scene, opts)?;
    Ok(p.legs.iter().enumerate().map(|(i, leg)| p.run(i, leg)).collect())
}

/// What every run of one experiment shares.
struct Prepared<'a> {
    scene: &'a Scene,
    seed: u64,
    turns: u32,
    duration: Option<f64>,
    body: Body,
    stations: Vec<Station>,
    legs: Vec<String>,
}

impl<'a> Prepared<'a> {
    fn new(scene: &'a Scene, opts: &SimOptions) -> Result<Self, SimError> {
        scene.validate()?;
        if let Some(d) = opts.duration {
            if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
                return Err(SimError::Options(format!("duration {d} s must be in (0, 3600]")));
            }
        }
        let seed = opts.seed.unwrap_or(scene.seed);
        Ok(Prepared {
            scene,
            seed,
            turns: opts.turns.unwrap_or(scene.swivel.turns),
            duration: opts.duration,
            body: Body::build(scene, seed),
            stations: build_stations(scene, seed)?,
            legs: scene.swivel_legs(),
        })
    }

    fn run(&self, index: usize, leg: &str) -> Run {
        let world = World {
            scene: self.scene,
            body: &self.body,
            stations: &self.stations,
        };
        world.run(leg, index, self.turns, self.duration, self.seed)
    }
}

/// Runs the scene: one swivel run per leg.
pub fn simulate(scene: &Scene, opts: &SimOptions) -> Result<Experiment, SimError> {
    let prep = Prepared::new(scene, opts)?;
    let (seed, turns, legs) = (prep.seed, prep.turns, &prep.legs);
    let (body, stations) = (&prep.body, &prep.stations);
    let frame = body.frame_spec(scene, seed);
    let params = scene.gateware_params();
    let backend = if opts.gateware {
        Backend::Gateware
    } else {
        Backend::Model
    };
    // A bar only when the work is likely to take more than a second.
    let per_run = opts
        .duration
        .unwrap_or(turns as f64 * scene.swivel.seconds_per_turn + 2.0 * scene.swivel.rest);
    let slow = opts.gateware || per_run * legs.len() as f64 > 30.0;
    let bar = progress_bar(opts.progress && slow, legs.len() as u64 * 2);
    let mut runs = Vec::with_capacity(legs.len());
    let mut recordings = Vec::with_capacity(legs.len());
    for (i, leg) in legs.iter().enumerate() {
        if let Some(b) = &bar {
            b.set_message(format!("{leg}: light"));
        }
        let run = prep.run(i, leg);
        if let Some(b) = &bar {
            b.inc(1);
            b.set_message(format!("{leg}: {} pulses → bytes", run.pulses.len()));
        }
        let bytes = make_bytes(&params, &run.pulses, run.until, backend)?;
        if let Some(b) = &bar {
            b.inc(1);
        }
        recordings.push((leg.clone(), bytes));
        runs.push(run);
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let truth = Truth {
        scene: scene.name.clone(),
        seed,
        sensors: body
            .sensors
            .iter()
            .map(|s| SensorTruth {
                channel: s.channel,
                name: s.name.clone(),
                position: s.position.into(),
                design: s.design.into(),
                normal: s.normal.into(),
            })
            .collect(),
        legs: body
            .legs
            .iter()
            .map(|l| LegTruth {
                name: l.name.clone(),
                position: l.position.into(),
                design: l.design.into(),
            })
            .collect(),
        lighthouse: station_truth(&stations[0]),
        base_station_id: stations[0].info.id,
        stations: stations.iter().map(station_truth).collect(),
        frame_tilt: rows(body.tilt.matrix()),
        gateware: GatewareTruth {
            clock_hz: params.clock_hz,
            clock_ppm: scene.gateware.clock_ppm,
            sensors: params.sensors,
        },
        distances: frame
            .distances
            .iter()
            .map(|d| {
                let a = body.leg(&d.between[0]).map(|l| l.position).unwrap_or_default();
                let b = body.leg(&d.between[1]).map(|l| l.position).unwrap_or_default();
                DistanceTruth {
                    between: d.between.clone(),
                    length: (a - b).norm(),
                    measured: d.length,
                }
            })
            .collect(),
        runs: runs
            .iter()
            .zip(&recordings)
            .map(|(r, (_, bytes))| RunTruth {
                leg: r.leg.clone(),
                file: recording_name(&r.leg),
                anchor: r.anchor_c,
                anchor_by_station: stations
                    .iter()
                    .map(|s| s.to_c(&nalgebra::Vector3::from(scene.swivel.anchor)).into())
                    .collect(),
                duration: r.duration,
                turns: r.motion.turns_done_by(r.duration),
                windows: r.windows.len(),
                pulses: r.pulses.len(),
                hits: r.hits.len(),
                bytes: bytes.len(),
            })
            .collect(),
    };
    Ok(Experiment {
        frame,
        recordings,
        truth,
        runs,
    })
}

/// File name of the recording of the run about `leg`.
pub fn recording_name(leg: &str) -> String {
    format!("swivel-{leg}.lhs")
}

fn progress_bar(show: bool, len: u64) -> Option<indicatif::ProgressBar> {
    if !show {
        return None;
    }
    let b = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}")
    {
        b.set_style(style);
    }
    Some(b)
}

impl Experiment {
    /// Writes the true sweep hits of every run as `DIR/swivel-<leg>.hits.csv`, one row per hit:
    /// `window,station,axis,channel,angle,ideal_theta,ideal_phi,time,sync_time` (`angle` is the
    /// swept angle a perfect decoder reads, `ideal_*` the geometric angles, times in world
    /// seconds from gateware reset).
    pub fn write_hits(&self, dir: &Path) -> Result<(), SimError> {
        use std::fmt::Write as _;
        std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
        for run in &self.runs {
            let mut text =
                String::from("window,station,axis,channel,angle,ideal_theta,ideal_phi,time,sync_time\n");
            for h in &run.hits {
                let _ = writeln!(
                    text,
                    "{},{},{},{},{:.12},{:.12},{:.12},{:.12},{:.12}",
                    h.window,
                    h.station,
                    h.axis,
                    h.channel,
                    h.angle,
                    h.ideal[0],
                    h.ideal[1],
                    h.time,
                    h.sync_time
                );
            }
            let name = format!("swivel-{}.hits.csv", run.leg);
            let tmp = dir.join(format!(".{name}.tmp"));
            std::fs::write(&tmp, text).map_err(|e| SimError::io(&tmp, e))?;
            std::fs::rename(&tmp, dir.join(&name)).map_err(|e| SimError::io(&dir.join(&name), e))?;
        }
        Ok(())
    }

    /// Writes `frame.toml`, one `swivel-<leg>.lhs` per run and `truth.json` into `dir`
    /// (created if missing). Each file goes to a temporary name first and is renamed at the
    /// end, so a reader never sees half a file.
    pub fn write(&self, dir: &Path) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
        let frame = toml::to_string(&self.frame).map_err(|e| SimError::Output(e.to_string()))?;
        let truth = serde_json::to_string_pretty(&self.truth).map_err(|e| SimError::Output(e.to_string()))?;
        let mut files: Vec<(String, &[u8])> = vec![
            ("frame.toml".into(), frame.as_bytes()),
            ("truth.json".into(), truth.as_bytes()),
        ];
        for (leg, bytes) in &self.recordings {
            files.push((recording_name(leg), bytes));
        }
        let mut staged: Vec<(std::path::PathBuf, std::path::PathBuf)> = Vec::with_capacity(files.len());
        // A failure (a full disk) takes every temporary file with it.
        let cleanup = |staged: &[(std::path::PathBuf, std::path::PathBuf)]| {
            for (tmp, _) in staged {
                let _ = std::fs::remove_file(tmp);
            }
        };
        for (name, data) in &files {
            let tmp = dir.join(format!(".{name}.tmp"));
            if let Err(e) = std::fs::write(&tmp, data) {
                let _ = std::fs::remove_file(&tmp);
                cleanup(&staged);
                return Err(SimError::io(&tmp, e));
            }
            staged.push((tmp, dir.join(name)));
        }
        for (i, (tmp, path)) in staged.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                cleanup(&staged[i..]);
                return Err(SimError::io(path, e));
            }
        }
        Ok(())
    }
}

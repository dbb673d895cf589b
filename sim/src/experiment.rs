//! A whole synthetic experiment: one recording per swivel leg (or one of a free object), the
//! user's frame file, and the truth to grade a calibration or a tracker against.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use lighthouse_geometry::frames::{Direction, Point, Rotation, Table, B, C, W};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_geometry::stations::{StationSpec as StationPose, StationsSpec};
use lighthouse_lh1::{Fcal, Slot};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use crate::body::Body;
use crate::bytes::{make_bytes, make_bytes_traced, Backend};
use crate::error::SimError;
use crate::motion::{FreePath, Motion, SwivelMotion, Turns};
use crate::render::{Run, RunSpec, World};
use crate::rng::{stream, Stream};
use crate::scene::{BiasSpec, Scene};
use crate::station::{build_stations, Station};
use crate::waves::waves_name;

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
    /// The user's view: design positions and hand-measured leg distances (a free object's
    /// sensors with their normals, no legs).
    pub frame: FrameSpec,
    /// (leg name, recording bytes), one per swivel leg in the scene's order; for a free scene
    /// one, named by `free.name`. The file of each is `runs[i].file`.
    pub recordings: Vec<(String, Vec<u8>)>,
    /// What really was (written as `truth.json`).
    pub truth: Truth,
    /// The full per-run truth: pin pulses, every hit with its true angles, every window.
    pub runs: Vec<Run>,
    /// The true station poses in W (written as `stations.toml`).
    pub stations: StationsSpec,
    /// Rows per second of a free object's `truth.csv`.
    pub trajectory_rate: f64,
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
    pub frame_tilt: Rotation<B, Table>,
    pub gateware: GatewareTruth,
    pub distances: Vec<DistanceTruth>,
    pub runs: Vec<RunTruth>,
    /// Sensors whose angles from one station are off by a constant (`sensors.bias`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub bias: Vec<BiasSpec>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SensorTruth {
    pub channel: u8,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// True optical centre.
    pub position: Point<B>,
    pub design: Point<B>,
    pub normal: Direction<B>,
}

#[derive(Clone, Debug, Serialize)]
pub struct LegTruth {
    pub name: String,
    pub position: Point<B>,
    pub design: Point<B>,
}

#[derive(Clone, Debug, Serialize)]
pub struct StationTruth {
    pub id: u32,
    pub fw_version: u16,
    /// Origin of frame C in the world, the table frame (table top z = 0, z up).
    pub position: Point<W>,
    /// Rows are the axes of frame C in the table frame: `p_C = R (p_W − position)`.
    pub rotation: Rotation<W, C>,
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
    /// The leg swivelled about, or the free path's name.
    pub leg: String,
    pub file: String,
    /// True swivel point (the anchor; the centre of its circle if the cap has play) in the
    /// master's frame C; none for a free object.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anchor: Option<Point<C>>,
    /// The anchor (centre of the swivel) in each station's frame C, index = station.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub anchor_by_station: Vec<Point<C>>,
    /// A free object's true trajectory file (`truth.csv`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<String>,
    pub duration: f64,
    /// Full turns completed within the recording.
    pub turns: usize,
    pub windows: usize,
    pub pulses: usize,
    pub hits: usize,
    pub bytes: usize,
}

fn station_truth(s: &Station) -> StationTruth {
    StationTruth {
        id: s.info.id,
        fw_version: s.info.fw_version,
        position: s.position.into(),
        rotation: Rotation::from_matrix_unchecked(s.rotation),
        fcal: s.info.fcal,
        window: s.window,
        delay: s.delay,
    }
}

/// The world part of [`simulate`] alone: every run's pin pulses and truth, no bytes.
pub fn pin_pulses(scene: &Scene, opts: &SimOptions) -> Result<Vec<Run>, SimError> {
    let p = Prepared::new(scene, opts)?;
    Ok(p.labels
        .iter()
        .enumerate()
        .map(|(i, leg)| p.run(i, leg))
        .collect())
}

/// The stations as a stations file (`lighthouse_geometry::stations`): the true pose of each in
/// the table (world) frame W, `R_WC` by rows with `p_W = R·p_C + origin`, its slot (the master
/// flashes first), its OOTX id and factory calibration.
pub fn stations_spec(stations: &[Station]) -> StationsSpec {
    StationsSpec {
        stations: stations
            .iter()
            .enumerate()
            .map(|(i, s)| StationPose {
                slot: if i == 0 { Slot::First } else { Slot::Second },
                id: Some(s.info.id),
                origin: s.position.into(),
                rotation: lighthouse_geometry::frames::Rotation::from_matrix_unchecked(
                    s.rotation.transpose(),
                ),
                fcal: Some(s.info.fcal),
            })
            .collect(),
    }
}

/// What every run of one experiment shares.
struct Prepared<'a> {
    scene: &'a Scene,
    seed: u64,
    turns: u32,
    duration: Option<f64>,
    body: Body,
    stations: Vec<Station>,
    /// One per run: the swivel legs, or the free path's name.
    labels: Vec<String>,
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
            labels: match &scene.free {
                Some(f) => vec![f.name.clone()],
                None => scene.swivel_legs(),
            },
        })
    }

    /// The motion of run `index` (about leg `label`, or the free path).
    fn motion(&self, index: usize, label: &str) -> Motion {
        let scene = self.scene;
        let mut rng = stream(self.seed, Stream::Motion, index);
        match &scene.free {
            Some(f) => {
                let face = f.face.map(Vector3::from).unwrap_or_else(|| {
                    self.stations.iter().map(|s| s.position).sum::<Vector3<f64>>()
                        / self.stations.len() as f64
                });
                let duration = self.duration.unwrap_or(f.duration);
                Motion::Free(FreePath::draw(f, duration, &face, &mut rng))
            }
            None => Motion::Swivel(SwivelMotion {
                turns: Turns::draw(&scene.swivel, self.turns, &mut rng),
                anchor: Vector3::from(scene.swivel.anchor),
                anchor_play: scene.swivel.anchor_play,
                leg: self
                    .body
                    .leg(label)
                    .expect("validated scene: swivel legs exist")
                    .position,
                tilt: self.body.tilt,
            }),
        }
    }

    fn run(&self, index: usize, label: &str) -> Run {
        let world = World {
            scene: self.scene,
            body: &self.body,
            stations: &self.stations,
        };
        let file = match &self.scene.free {
            Some(_) => format!("{label}.lhs"),
            None => recording_name(label),
        };
        world.run(RunSpec {
            label: label.to_string(),
            file,
            index,
            motion: self.motion(index, label),
            duration: self.duration,
            seed: self.seed,
        })
    }
}

/// The stamp of the first intact frame of a recording (a decoder's time zero).
fn first_stamp(bytes: &[u8]) -> Option<u64> {
    let mut d = lighthouse_wire::EventDecoder::new();
    let mut first = None;
    for chunk in bytes.chunks(256) {
        d.push(chunk, |e| {
            first.get_or_insert(match e {
                lighthouse_wire::Event::Pulse(p) => p.rise,
                lighthouse_wire::Event::Status(s) => s.now,
            });
        });
        if first.is_some() {
            break;
        }
    }
    first
}

/// Runs the scene: one swivel run per leg.
pub fn simulate(scene: &Scene, opts: &SimOptions) -> Result<Experiment, SimError> {
    Ok(simulate_with_waves(scene, opts, None)?.0)
}

/// [`simulate`] that also writes the gateware's waveforms of each run (a VCD for GTKWave) to
/// [`waves_name`]`(waves, run)`, and gives those paths in run order. The waveforms come from the
/// rust-hdl simulation, so `opts.gateware` must be set.
pub fn simulate_with_waves(
    scene: &Scene,
    opts: &SimOptions,
    waves: Option<&Path>,
) -> Result<(Experiment, Vec<PathBuf>), SimError> {
    if waves.is_some() && !opts.gateware {
        return Err(SimError::Options(
            "waveforms come from the rust-hdl simulation of the gateware: use it (--gateware)".into(),
        ));
    }
    let prep = Prepared::new(scene, opts)?;
    let (seed, turns, legs) = (prep.seed, prep.turns, &prep.labels);
    let (body, stations) = (&prep.body, &prep.stations);
    let frame = body.frame_spec(scene, seed);
    let params = scene.gateware_params();
    let backend = if opts.gateware {
        Backend::Gateware
    } else {
        Backend::Model
    };
    // A bar only when the work is likely to take more than a second.
    let per_run = opts.duration.unwrap_or(match &scene.free {
        Some(f) => f.duration,
        None => turns as f64 * scene.swivel.seconds_per_turn + 2.0 * scene.swivel.rest,
    });
    let slow = opts.gateware || per_run * legs.len() as f64 > 30.0;
    let bar = progress_bar(opts.progress && slow, legs.len() as u64 * 2);
    let mut runs = Vec::with_capacity(legs.len());
    let mut recordings = Vec::with_capacity(legs.len());
    let mut written = Vec::new();
    for (i, leg) in legs.iter().enumerate() {
        if let Some(b) = &bar {
            b.set_message(format!("{leg}: light"));
        }
        let mut run = prep.run(i, leg);
        if let Some(b) = &bar {
            b.inc(1);
            b.set_message(format!("{leg}: {} pulses → bytes", run.pulses.len()));
        }
        let bytes = match waves {
            Some(base) => {
                let path = waves_name(base, &run.file, legs.len());
                let bytes = make_bytes_traced(&params, &run.pulses, run.until, &path)?;
                written.push(path);
                bytes
            }
            None => make_bytes(&params, &run.pulses, run.until, backend)?,
        };
        run.time_base.origin = first_stamp(&bytes).unwrap_or(0);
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
                normal: Direction::new_unchecked(s.normal),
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
        frame_tilt: Rotation::from_rotation3(body.tilt),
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
                file: r.file.clone(),
                anchor: r.anchor_c,
                anchor_by_station: match r.motion {
                    Motion::Swivel(_) => stations
                        .iter()
                        .map(|s| s.to_c(&nalgebra::Vector3::from(scene.swivel.anchor)).into())
                        .collect(),
                    Motion::Free(_) => Vec::new(),
                },
                trajectory: matches!(r.motion, Motion::Free(_)).then(|| TRAJECTORY_FILE.to_string()),
                duration: r.duration,
                turns: r.motion.turns_done_by(r.duration),
                windows: r.windows.len(),
                pulses: r.pulses.len(),
                hits: r.hits.len(),
                bytes: bytes.len(),
            })
            .collect(),
        bias: scene.sensors.bias.clone(),
    };
    let experiment = Experiment {
        frame,
        recordings,
        truth,
        runs,
        stations: stations_spec(stations),
        trajectory_rate: scene.free.as_ref().map_or(1000.0, |f| f.truth_rate),
    };
    Ok((experiment, written))
}

/// The header of a track CSV (the host's `io::track_csv` reads it).
pub const TRACK_CSV_HEADER: &str = "time,x,y,z,qw,qx,qy,qz,stations,sensors,rms";

/// A free object's true trajectory, beside its recording.
pub const TRAJECTORY_FILE: &str = "truth.csv";
/// The true station poses.
pub const STATIONS_FILE: &str = "stations.toml";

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

/// Name of the true-hits file of a recording: `swivel-l1.lhs` → `swivel-l1.hits.csv`.
pub fn hits_name(recording: &str) -> String {
    format!("{}.hits.csv", recording.strip_suffix(".lhs").unwrap_or(recording))
}

/// `truth.csv` of a free run: frame B's pose in W in the track CSV format
/// (`time,x,y,z,qw,qx,qy,qz,stations,sensors,rms`, shared/spec/cli-and-files.md, with the three
/// columns of a fit empty), `rate` rows per second of the recording's own time base (seconds from its first frame, in the gateware's clock, as the
/// decoder's times), from time 0 to the end of the recording. The quaternion is `R_WB`, its
/// sign kept continuous from row to row (qw ≥ 0 on the first).
pub fn trajectory_csv(run: &Run, rate: f64) -> String {
    use std::fmt::Write as _;
    let tb = &run.time_base;
    let scale = (1.0 + tb.clock_ppm * 1e-6) * tb.clock_hz;
    let end = tb.seconds(run.duration);
    let rows = (end * rate).floor() as usize + 1;
    let mut text = String::with_capacity(rows * 100 + 32);
    text.push_str(TRACK_CSV_HEADER);
    text.push('\n');
    let mut prev: Option<UnitQuaternion<f64>> = None;
    for k in 0..rows {
        let t = k as f64 / rate;
        // The world time at which the recording's clock reads t.
        let world = (t * tb.clock_hz + tb.origin as f64) / scale;
        let pose = run.motion.pose(world);
        let p = pose.origin();
        let mut q = UnitQuaternion::from_rotation_matrix(pose.rotation());
        let flip = match prev {
            Some(pq) => pq.coords.dot(&q.coords) < 0.0,
            None => q.w < 0.0,
        };
        if flip {
            q = UnitQuaternion::new_unchecked(-q.into_inner());
        }
        prev = Some(q);
        let _ = writeln!(
            text,
            "{t:.6},{:.9},{:.9},{:.9},{:.12},{:.12},{:.12},{:.12},,,",
            p.x, p.y, p.z, q.w, q.i, q.j, q.k
        );
    }
    text
}

impl Experiment {
    /// Writes the true sweep hits of every run as `DIR/<recording>.hits.csv`
    /// (`swivel-<leg>.hits.csv`, `wand.hits.csv`), one row per hit:
    /// `window,station,axis,channel,angle,ideal_theta,ideal_phi,time,sync_time,distorted,bias,jitter`
    /// (`angle` is what a perfect decoder reads, `station` the sweeping station's index = its
    /// slot, `ideal_*` the geometric angles before the factory calibration, `distorted` this
    /// axis after it, `bias` the sensor's constant error from this station, `jitter` the
    /// window's common-mode sweep jitter; `angle = distorted + bias + jitter`; times in world
    /// seconds from gateware reset).
    pub fn write_hits(&self, dir: &Path) -> Result<(), SimError> {
        use std::fmt::Write as _;
        std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
        for run in &self.runs {
            let mut text = String::from(
                "window,station,axis,channel,angle,ideal_theta,ideal_phi,time,sync_time,distorted,bias,jitter\n",
            );
            for h in &run.hits {
                let _ = writeln!(
                    text,
                    "{},{},{},{},{:.12},{:.12},{:.12},{:.12},{:.12},{:.12},{:.12},{:.12}",
                    h.window,
                    h.station,
                    h.axis,
                    h.channel,
                    h.angle,
                    h.ideal[0],
                    h.ideal[1],
                    h.time,
                    h.sync_time,
                    h.distorted,
                    h.bias,
                    h.jitter
                );
            }
            let name = hits_name(&run.file);
            let tmp = dir.join(format!(".{name}.tmp"));
            std::fs::write(&tmp, text).map_err(|e| SimError::io(&tmp, e))?;
            std::fs::rename(&tmp, dir.join(&name)).map_err(|e| SimError::io(&dir.join(&name), e))?;
        }
        Ok(())
    }

    /// The files [`Experiment::write`] writes, in order.
    pub fn file_names(&self) -> Vec<String> {
        let mut names = vec![
            "frame.toml".to_string(),
            "truth.json".into(),
            STATIONS_FILE.into(),
        ];
        names.extend(self.runs.iter().map(|r| r.file.clone()));
        if self.runs.iter().any(|r| matches!(r.motion, Motion::Free(_))) {
            names.push(TRAJECTORY_FILE.into());
        }
        names
    }

    /// Writes `frame.toml`, one recording per run (`swivel-<leg>.lhs`, or `<name>.lhs` of a
    /// free object), `truth.json`, `stations.toml` (the true station poses) and, for a free
    /// object, its true trajectory `truth.csv` into `dir` (created if missing). Each file goes
    /// to a temporary name first and is renamed at the end, so a reader never sees half a file.
    pub fn write(&self, dir: &Path) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
        let frame = toml::to_string(&self.frame).map_err(|e| SimError::Output(e.to_string()))?;
        let truth = serde_json::to_string_pretty(&self.truth).map_err(|e| SimError::Output(e.to_string()))?;
        let stations = format!(
            "# The true base-station poses of scene \"{}\" (seed {}) in the table frame W.\n{}",
            self.truth.scene,
            self.truth.seed,
            toml::to_string(&self.stations).map_err(|e| SimError::Output(e.to_string()))?
        );
        let mut files: Vec<(String, Cow<[u8]>)> = vec![
            ("frame.toml".into(), Cow::Owned(frame.into_bytes())),
            ("truth.json".into(), Cow::Owned(truth.into_bytes())),
            (STATIONS_FILE.into(), Cow::Owned(stations.into_bytes())),
        ];
        for (run, (_, bytes)) in self.runs.iter().zip(&self.recordings) {
            files.push((run.file.clone(), Cow::Borrowed(bytes)));
        }
        for run in &self.runs {
            if matches!(run.motion, Motion::Free(_)) {
                let csv = trajectory_csv(run, self.trajectory_rate);
                files.push((TRAJECTORY_FILE.into(), Cow::Owned(csv.into_bytes())));
            }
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

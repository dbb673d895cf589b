//! `lighthouse track`: a thin layer over [`crate::track`] that reads the inputs, prints the
//! summary, writes the outputs and, for a port, adds Ctrl-C and the status line.

use crate::io::{atomic, frame_file, stations_file, track_csv};
use crate::track::live::{self, LiveEnd, LiveOptions};
use crate::track::object::Object;
use crate::track::report::{JsonReport, RowWriter, Summary};
use crate::track::{self as tr, input, FilterKind, TrackOptions};
use anyhow::{bail, Context, Result};
use lighthouse_geometry::track::ekf::{EkfOptions, MotionModel};
use lighthouse_lh1::Slot;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The motion model of the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Motion {
    /// Constant acceleration and angular acceleration, driven by white jerk (19 error states).
    Ca,
    /// Constant velocity and angular velocity, driven by white acceleration (13 error states).
    Cv,
}

/// Track the 6-DoF pose of an object with known sensor positions from one or two base stations.
#[derive(Debug, clap::Args)]
#[command(
    group(clap::ArgGroup::new("input").required(true).args(["recording", "hits", "port"])),
    after_help = "Poses are of frame B's origin: in the stations file's world frame W with --stations, \
else in the frame C of one station (--station, or the one that hits the sensors most). \
One CSV row per pose: time,x,y,z,qw,qx,qy,qz,stations,sensors,rms (shared/spec/cli-and-files.md). \
The filter gives one pose per window (8.33 ms) with an accepted angle; --filter none one per θ/φ \
window pair, or per A/B cycle (joint pose) with two stations in a stations file. \
From a port, each pose is written and flushed as it comes (a window is taken as soon as the sensors of \
the last sweep of its kind are in, see --wait-for-flash); Ctrl-C ends the run (exit 0), a port that \
closes ends it with exit 2, the poses so far kept. See docs/track.md."
)]
pub struct Args {
    /// The object's frame file (sensors with their channels; legs not needed; at least 4 sensors).
    #[arg(long, value_name = "FRAME.toml")]
    pub frame: PathBuf,
    /// Base stations in a world frame W (ids checked against the input's OOTX ids; an `fcal`
    /// there overrides the OOTX values).
    #[arg(long, value_name = "stations.toml")]
    pub stations: Option<PathBuf>,
    /// A recording (.lhs) to track.
    #[arg(value_name = "RECORDING.lhs")]
    pub recording: Option<PathBuf>,
    /// Angles from a hits CSV (time,channel,axis,angle,width,station; `decode --csv` writes one).
    #[arg(long, value_name = "HITS.csv")]
    pub hits: Option<PathBuf>,
    /// Track live from a serial port (the capture board).
    #[arg(long, value_name = "PORT")]
    pub port: Option<String>,
    /// Baud rate of --port.
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// With --port: stop after this many seconds (default: until Ctrl-C or the port closes).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// The poses, one CSV row each; `-` writes them to standard output (the summary then goes
    /// to standard error).
    #[arg(long, value_name = "POSES.csv")]
    pub out: PathBuf,
    /// With --port: give a window's pose only when the window closes (the next flash, or 20 ms
    /// of quiet), not as soon as the sensors of the last sweep of its kind are in — up to a
    /// window later (the latency benchmark's baseline).
    #[arg(long)]
    pub wait_for_flash: bool,
    /// Also write the poses with their 6×6 covariances and the run's summary as JSON.
    #[arg(long, value_name = "OUT")]
    pub json: Option<PathBuf>,
    /// Also draw the position against time and a top view (SVG).
    #[arg(long, value_name = "OUT.svg")]
    pub plot: Option<PathBuf>,
    /// The estimator: `ekf`, a Kalman filter updated by every sweep angle at its own time, or
    /// `none`, a pose per θ/φ window pair (joint pose per cycle with two stations).
    #[arg(long, value_enum, default_value_t = FilterKind::Ekf)]
    pub filter: FilterKind,
    /// Without --stations: the station to track from (0 or 1; default: the one that hits the
    /// sensors most, or 0 for a port).
    #[arg(long, value_name = "SLOT")]
    pub station: Option<u8>,
    /// Take the angles as ideal: no factory calibration (to see what it is worth).
    #[arg(long)]
    pub no_fcal: bool,
    /// Angle noise of every station's angles, radians: the filter's measurement σ and the
    /// unfiltered solver's a-priori σ (default 40e-6).
    #[arg(long, value_name = "RAD")]
    pub angle_sigma: Option<f64>,
    /// The filter's motion model.
    #[arg(long, value_enum, default_value_t = Motion::Ca)]
    pub motion: Motion,
    /// Constant acceleration: white jerk density, m²/s⁵.
    #[arg(long, default_value_t = EkfOptions::default().jerk_psd)]
    pub jerk_psd: f64,
    /// Constant acceleration: white angular jerk density, rad²/s⁵.
    #[arg(long, default_value_t = EkfOptions::default().angular_jerk_psd)]
    pub angular_jerk_psd: f64,
    /// Constant velocity: white acceleration density, m²/s³.
    #[arg(long, default_value_t = EkfOptions::default().acceleration_psd)]
    pub acceleration_psd: f64,
    /// Constant velocity: white angular acceleration density, rad²/s³.
    #[arg(long, default_value_t = EkfOptions::default().angular_acceleration_psd)]
    pub angular_acceleration_psd: f64,
    /// Mahalanobis gate, in σ of the innovation: angles beyond are rejected (and counted).
    #[arg(long, default_value_t = EkfOptions::default().gate)]
    pub gate: f64,
}

/// Raised by Ctrl-C; a static because the handler can be installed only once per process.
static STOP: AtomicBool = AtomicBool::new(false);

fn positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        bail!("{name} must be a positive number, not {v}");
    }
    Ok(())
}

fn options(args: &Args) -> Result<TrackOptions> {
    for (n, v) in [
        ("--jerk-psd", args.jerk_psd),
        ("--angular-jerk-psd", args.angular_jerk_psd),
        ("--acceleration-psd", args.acceleration_psd),
        ("--angular-acceleration-psd", args.angular_acceleration_psd),
        ("--gate", args.gate),
    ] {
        positive(n, v)?;
    }
    if let Some(s) = args.angle_sigma {
        positive("--angle-sigma", s)?;
    }
    let station = match args.station {
        None => None,
        Some(s) => {
            Some(Slot::from_index(s as usize).with_context(|| format!("--station {s}: a slot is 0 or 1"))?)
        }
    };
    if station.is_some() && args.stations.is_some() {
        bail!("--station picks the station without a stations file; with --stations every station listed is used");
    }
    Ok(TrackOptions {
        filter: args.filter,
        station,
        fcal: !args.no_fcal,
        ekf: EkfOptions {
            model: match args.motion {
                Motion::Ca => MotionModel::ConstantAcceleration,
                Motion::Cv => MotionModel::ConstantVelocity,
            },
            jerk_psd: args.jerk_psd,
            angular_jerk_psd: args.angular_jerk_psd,
            acceleration_psd: args.acceleration_psd,
            angular_acceleration_psd: args.angular_acceleration_psd,
            gate: args.gate,
            ..EkfOptions::default()
        },
        angle_sigma: args.angle_sigma,
        ..TrackOptions::default()
    })
}

pub fn run(args: Args) -> Result<i32> {
    let options = options(&args)?;
    let frame = frame_file::read_object(&args.frame)?;
    let object = Object::from_frame(&frame, &args.frame.display().to_string())?;
    let stations = match &args.stations {
        Some(p) => Some((stations_file::read(p)?, p.display().to_string())),
        None => None,
    };
    let stations_ref = stations.as_ref().map(|(s, f)| (s, f.as_str()));
    if let Some(port) = &args.port {
        return run_live(&args, port, &object, stations_ref, &options);
    }
    let angles = match (&args.recording, &args.hits) {
        (Some(r), _) => input::from_recording(r)?,
        (_, Some(h)) => input::from_hits_csv(h)?,
        _ => unreachable!("clap requires one input"),
    };
    let setup = tr::setup_for(&angles, &object, stations_ref, &options)?;
    let run = tr::track_angles(&angles, &object, &setup, &options);
    let summary = Summary::of(
        &angles.source,
        &run.poses,
        &run.tracker,
        &object,
        &setup,
        &run.unknown,
        run.span,
    );
    let to_stdout = track_csv::is_stdout(&args.out);
    summary_to(to_stdout, &summary.text());
    let mut w = RowWriter::default();
    let rows: Vec<track_csv::TrackRow> = run.poses.iter().map(|p| w.row(&setup, p)).collect();
    let csv = track_csv::to_csv(&rows);
    // All outputs or none.
    let mut files: Vec<(&PathBuf, String)> = Vec::new();
    if !to_stdout {
        files.push((&args.out, csv.clone()));
    }
    if let Some(p) = &args.json {
        let j = JsonReport::of(&setup, &run.poses, summary.clone());
        files.push((p, format!("{}\n", serde_json::to_string_pretty(&j)?)));
    }
    if let Some(p) = &args.plot {
        files.push((p, crate::plot::track::track_svg(&run.poses, &setup.frame_name())?));
    }
    let staged: Vec<(&PathBuf, &[u8])> = files.iter().map(|(p, t)| (*p, t.as_bytes())).collect();
    atomic::write_set(&staged)?;
    if to_stdout {
        let mut out = std::io::stdout().lock();
        out.write_all(csv.as_bytes())
            .and_then(|_| out.flush())
            .context("cannot write the poses to standard output")?;
    }
    Ok(0)
}

/// The summary table goes where the poses do not.
fn summary_to(stderr: bool, text: &str) {
    if stderr {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
}

fn run_live(
    args: &Args,
    port: &str,
    object: &Object,
    stations: Option<(&lighthouse_geometry::stations::StationsSpec, &str)>,
    options: &TrackOptions,
) -> Result<i32> {
    if args.baud == 0 {
        bail!("--baud must be positive");
    }
    let seconds = match args.seconds {
        None => None,
        Some(s) => match Duration::try_from_secs_f64(s) {
            Ok(d) if !d.is_zero() => Some(d),
            _ => bail!("--seconds must be a positive number of seconds, not {s}"),
        },
    };
    ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst)).context("cannot install the Ctrl-C handler")?;
    let opts = LiveOptions {
        port: port.to_string(),
        baud: args.baud,
        out: args.out.clone(),
        seconds,
        early_windows: !args.wait_for_flash,
    };
    let live = std::io::stderr().is_terminal();
    let mut drawn = false;
    let run = live::run(&opts, object, stations, options, &STOP, |s: &str| {
        if live {
            eprint!("\r{s}\x1b[K");
            let _ = std::io::stderr().flush();
            drawn = true;
        }
    })?;
    if drawn {
        eprintln!();
    }
    let input = format!("serial port {port}");
    let to_stdout = track_csv::is_stdout(&args.out);
    let saved = if to_stdout {
        format!("{} poses written to standard output", run.poses.len())
    } else {
        format!("{} poses saved to {}", run.poses.len(), args.out.display())
    };
    if let Some(tracker) = &run.tracker {
        let summary = Summary::of(
            &input,
            &run.poses,
            tracker,
            object,
            &run.setup,
            &run.unknown,
            run.span,
        );
        summary_to(to_stdout, &summary.text());
        let mut files: Vec<(&PathBuf, String)> = Vec::new();
        if let Some(p) = &args.json {
            let j = JsonReport::of(&run.setup, &run.poses, summary);
            files.push((p, format!("{}\n", serde_json::to_string_pretty(&j)?)));
        }
        if let (Some(p), false) = (&args.plot, run.poses.is_empty()) {
            files.push((
                p,
                crate::plot::track::track_svg(&run.poses, &run.setup.frame_name())?,
            ));
        }
        let staged: Vec<(&PathBuf, &[u8])> = files.iter().map(|(p, t)| (*p, t.as_bytes())).collect();
        atomic::write_set(&staged)?;
    }
    match run.end {
        LiveEnd::PortClosed(reason) => bail!("serial port {port} closed: {reason}; {saved}"),
        LiveEnd::Refused(why) => bail!("{why}; {saved}"),
        LiveEnd::Interrupted | LiveEnd::TimeLimit => {
            eprintln!(
                "tracking stopped ({}): {saved}",
                if run.end == LiveEnd::Interrupted {
                    "interrupted"
                } else {
                    "time limit"
                }
            );
            Ok(0)
        }
    }
}

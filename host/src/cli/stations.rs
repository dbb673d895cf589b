//! `lighthouse stations --frame FRAME.toml RECORDING.lhs … --out stations.toml [--json OUT]`.

use crate::io::{atomic, frame_file, stations_file};
use crate::stations::{self, MotionChoice, World};
use anyhow::{bail, Result};
use lighthouse_lh1::Slot;
use std::path::PathBuf;

/// Solve the base stations' poses in one world frame from recordings of a known object that
/// both stations see (still or moving).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The object's frame file (sensors only are needed, at least four).
    #[arg(long)]
    pub frame: PathBuf,
    /// Recordings (.lhs) of the object seen by both stations, or hits CSVs (.csv, as written by
    /// `decode --csv`: no OOTX, so no ids and no factory calibration). Several recordings are
    /// independent segments (each its own object poses).
    #[arg(required = true, value_name = "RECORDING")]
    pub recordings: Vec<PathBuf>,
    /// The stations file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the solution as JSON: poses, covariance, residuals, rejected angles, samples.
    #[arg(long, value_name = "OUT")]
    pub json: Option<PathBuf>,
    /// The motion model: `auto` decides from the data whether the object was still.
    #[arg(long, value_enum, default_value_t = MotionChoice::Auto)]
    pub motion: MotionChoice,
    /// The world frame W: `slot0` or `slot1` (that station's frame C).
    #[arg(long, default_value = "slot0", value_parser = parse_world, conflicts_with = "world_from")]
    pub world: Slot,
    /// Take W from an existing stations file: its slot-0 station keeps its pose there.
    #[arg(long, value_name = "STATIONS.toml")]
    pub world_from: Option<PathBuf>,
    /// Windows per sample of a moving object (4: one A/B cycle).
    #[arg(long, default_value_t = 4, hide = true)]
    pub windows_per_sample: u64,
    /// The moving model's white-jerk density (m²/s⁵) and angular-jerk density (rad²/s⁵).
    #[arg(long, default_value_t = 30.0, hide = true)]
    pub jerk_psd: f64,
    #[arg(long, default_value_t = 300.0, hide = true)]
    pub angular_jerk_psd: f64,
    /// At most this many samples (evenly spread) for a moving object.
    #[arg(long, default_value_t = 1000)]
    pub max_samples: usize,
}

fn parse_world(s: &str) -> Result<Slot, String> {
    match s {
        "slot0" | "0" => Ok(Slot::First),
        "slot1" | "1" => Ok(Slot::Second),
        _ => Err(format!(
            "`{s}` is not slot0 or slot1 (use --world-from for a stations file)"
        )),
    }
}

pub fn run(args: Args) -> Result<i32> {
    let frame = frame_file::read_object(&args.frame)?;
    if frame.sensors.len() < 4 {
        bail!(
            "{}: the frame has {} sensors; `stations` needs at least 4 (a pose from one station)",
            args.frame.display(),
            frame.sensors.len()
        );
    }
    if args.max_samples == 0 || args.windows_per_sample == 0 {
        bail!("--max-samples and --windows-per-sample must be at least 1");
    }
    let world = match &args.world_from {
        Some(p) => {
            let spec = stations_file::read(p)?;
            let Some(s0) = spec.station(Slot::First) else {
                bail!(
                    "{}: no station in slot 0 to take the world frame from",
                    p.display()
                );
            };
            World::Slot0Of(s0.clone(), p.display().to_string())
        }
        None => World::Station(args.world),
    };
    let channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
    let segments = args
        .recordings
        .iter()
        .map(|p| stations::input::read(p, &channels))
        .collect::<Result<Vec<_>>>()?;
    let mut options = stations::Options {
        motion: args.motion,
        world,
        ..Default::default()
    };
    options.survey.max_samples = args.max_samples;
    options.survey.windows_per_sample = args.windows_per_sample;
    options.survey.jerk_psd = args.jerk_psd;
    options.survey.angular_jerk_psd = args.angular_jerk_psd;
    let outcome = stations::solve(&frame, &segments, &options)?;
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", outcome.report.text());
    let header = format!(
        "Base stations in the world frame W ({}), solved by `lighthouse stations` from {}. Lengths in metres.",
        outcome.report.world,
        args.recordings
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let ids: Vec<String> = outcome
        .stations
        .stations
        .iter()
        .map(|s| match s.id {
            Some(id) => format!("slot {}: id 0x{id:08X}", s.slot),
            None => format!("slot {}: no OOTX id", s.slot),
        })
        .collect();
    let header = format!("{header}\n{}", ids.join(", "));
    let toml = stations_file::to_toml(&outcome.stations, &header)?;
    // Both outputs or none.
    let mut files: Vec<(&PathBuf, String)> = vec![(&args.out, toml)];
    if let Some(p) = &args.json {
        files.push((p, format!("{}\n", serde_json::to_string_pretty(&outcome.report)?)));
    }
    let staged: Vec<(&PathBuf, &[u8])> = files.iter().map(|(p, t)| (*p, t.as_bytes())).collect();
    atomic::write_set(&staged)?;
    println!("wrote {}", args.out.display());
    Ok(0)
}

//! `lighthouse decode FILE.lhs [--json OUT] [--csv OUT] [--pulses OUT] [--frame FRAME.toml]`.

use crate::decode_report as summary;
use crate::io::atomic;
use anyhow::{Context, Result};
use lighthouse_decode::decode_recording;
use std::path::PathBuf;

/// Decode a recording and print what it holds; optionally write JSON and CSV.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Recording to decode (.lhs: the raw byte stream of the capture board).
    pub file: PathBuf,
    /// Write the summary as JSON (keys as in shared/spec/cli-and-files.md).
    #[arg(long, value_name = "OUT")]
    pub json: Option<PathBuf>,
    /// Write one CSV row per sweep hit: time,channel,axis,angle,width,station.
    #[arg(long, value_name = "OUT")]
    pub csv: Option<PathBuf>,
    /// Write every pulse as CSV: channel,rise,width (rise in ticks from the first intact frame).
    #[arg(long, value_name = "OUT")]
    pub pulses: Option<PathBuf>,
    /// The object's frame file: check, per base station, that every sensor agrees with the
    /// others' pose, and name those that stay far off (a damaged or shadowed sensor).
    #[arg(long, value_name = "FRAME.toml")]
    pub frame: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<i32> {
    let bytes = std::fs::read(&args.file).with_context(|| format!("cannot read {}", args.file.display()))?;
    let decoded = decode_recording(&bytes);
    if let Some(why) = crate::io::recording::unusable(&decoded) {
        anyhow::bail!("{}: {why}", args.file.display());
    }
    let mut s = summary::DecodeReport::of(&decoded);
    if let Some(f) = &args.frame {
        let frame = crate::io::frame_file::read_object(f)?;
        s.add_sensor_agreement(&decoded, &frame);
    }
    print!("{}", s.text());
    // All outputs or none: a second one that cannot be written takes the first one with it.
    let mut files: Vec<(&PathBuf, String)> = Vec::new();
    if let Some(p) = &args.json {
        files.push((p, format!("{}\n", serde_json::to_string_pretty(&s)?)));
    }
    if let Some(p) = &args.csv {
        files.push((p, summary::hits_csv(&decoded)));
    }
    if let Some(p) = &args.pulses {
        files.push((p, summary::pulses_csv(&decoded)));
    }
    let staged: Vec<(&PathBuf, &[u8])> = files.iter().map(|(p, t)| (*p, t.as_bytes())).collect();
    atomic::write_set(&staged)?;
    Ok(0)
}

//! `lighthouse import libsurvive REC[.gz] --out DIR [--device NAME]`.

use crate::io::libsurvive;
use anyhow::Result;
use std::path::PathBuf;

/// Convert another tool's recording into this project's files.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub from: From,
}

#[derive(Debug, clap::Subcommand)]
pub enum From {
    /// A libsurvive recording (.rec or .rec.gz): per device with raw light DIR/<device>.lhs (wire
    /// format v1 at 48 MHz, with a sidecar), DIR/<device>.frame.toml (its sensors),
    /// DIR/<device>.libsurvive.csv (libsurvive's poses, as track rows in this project's frames)
    /// and DIR/stations.toml (the base stations' poses in libsurvive's world frame).
    Libsurvive {
        /// The recording (gzip-compressed or not).
        rec: PathBuf,
        /// Output directory (created; every file is written or none).
        #[arg(long)]
        out: PathBuf,
        /// Import only this device (default: every device with raw light).
        #[arg(long, value_name = "NAME")]
        device: Option<String>,
    },
}

pub fn run(args: Args) -> Result<i32> {
    let From::Libsurvive { rec, out, device } = args.from;
    let recording = libsurvive::read(&rec)?;
    let s = libsurvive::import(&recording, &rec, &out, device.as_deref())?;
    let c = &s.counts;
    let read: u64 = c.records.values().sum();
    let ignored: u64 = c.ignored.values().sum();
    println!(
        "{}: {} lines, {read} records used, {ignored} of other types, {} malformed (a line cut short), {} blank",
        rec.display(),
        c.lines,
        c.malformed,
        c.blank
    );
    for d in &s.devices {
        println!(
            "device {:<6} {} pulses, {} sensors, {} libsurvive poses; {} of its {} angles matched ours; \
             {} timecodes out of order, {} wraps",
            d.name, d.pulses, d.sensors, d.poses, d.angles_matched, d.angles, d.steps_back, d.wraps
        );
    }
    for (lh, slot, id) in &s.stations {
        match id {
            Some(id) => println!("libsurvive's base station {lh} is slot {slot}, id 0x{id:08X}"),
            None => println!("libsurvive's base station {lh} is slot {slot} (no OOTX id decoded)"),
        }
    }
    println!("wrote {} files to {}", s.files.len(), out.display());
    Ok(0)
}

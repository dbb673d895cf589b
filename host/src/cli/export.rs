//! `lighthouse export libsurvive --frame FRAME.toml --out CONFIG.json`.

use crate::io::{atomic, frame_file, libsurvive};
use anyhow::Result;
use std::path::PathBuf;

/// Write a frame in another tool's format.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub to: To,
}

#[derive(Debug, clap::Subcommand)]
pub enum To {
    /// The frame's sensors as a libsurvive / OpenVR device configuration (`lighthouse_config`
    /// with channelMap, modelPoints, modelNormals; frame B is the model frame, head and imu at
    /// its origin).
    Libsurvive {
        /// Frame file (legs not needed; sensors without a normal are exported facing +z).
        #[arg(long)]
        frame: PathBuf,
        /// The configuration JSON to write.
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(args: Args) -> Result<i32> {
    let To::Libsurvive { frame, out } = args.to;
    let spec = frame_file::read_object(&frame)?;
    let e = libsurvive::export::config(&spec)?;
    atomic::write_json(&out, &e.config)?;
    if !e.assumed_normals.is_empty() {
        let ch: Vec<String> = e.assumed_normals.iter().map(u8::to_string).collect();
        println!(
            "note: sensors on channels {} have no normal in {}; exported facing +z of frame B",
            ch.join(", "),
            frame.display()
        );
    }
    println!("wrote {} ({} sensors)", out.display(), spec.sensors.len());
    Ok(0)
}

//! `lighthouse check`: a thin layer over [`crate::check`] that adds Ctrl-C, `--json` and the
//! exit code.

use crate::check::{self, PortOptions};
use crate::io::atomic;
use anyhow::{bail, Context};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Debug, clap::Args)]
#[command(
    group(clap::ArgGroup::new("source").required(true).args(["port", "file"])),
    after_help = "The report names the baud rate found, the STATUS frames (the board's clock, channel count and \
wire format version), each channel's pulses, sync flashes and sweeps, the base stations and their ids, and every \
fault, one line each: `fault: <what> — likely <cause>; fix: <what to do>`.\n\n\
--seconds counts the board's clock (its frames' stamps), not the wall clock; a port is given at most \
--seconds + 2 s of wall time.\n\n\
Exit codes: 0 the check ran and found no fault; 1 it ran and found faults; 2 it could not run (a port that \
cannot be opened or vanishes, an unreadable file, bad arguments)."
)]
pub struct Args {
    /// Serial port of the capture board (e.g. /dev/ttyUSB0, COM3).
    #[arg(long)]
    pub port: Option<String>,
    /// A recording (.lhs) to check instead of a port (no baud search).
    #[arg(long, value_name = "REC.lhs")]
    pub file: Option<PathBuf>,
    /// The baud rate expected (default: the board's, 1,000,000). When it does not decode,
    /// 115,200, 460,800, 1,000,000 and 2,000,000 are tried.
    #[arg(long)]
    pub baud: Option<u32>,
    /// Seconds of the board's clock to check (default 7 on a port; the whole of a recording).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Also write the report's facts and faults as JSON.
    #[arg(long, value_name = "OUT")]
    pub json: Option<PathBuf>,
}

/// Long enough for a whole OOTX frame of each base station (its id), which takes up to ~6 s at 120 flashes/s.
const DEFAULT_SECONDS: f64 = 7.0;

/// Raised by Ctrl-C: the check ends early and reports what it read.
static STOP: AtomicBool = AtomicBool::new(false);

pub fn run(args: Args) -> anyhow::Result<i32> {
    if let Some(s) = args.seconds {
        if !(s.is_finite() && s > 0.0 && s <= 3600.0) {
            bail!("--seconds must be in (0, 3600], not {s}");
        }
    }
    if args.baud == Some(0) {
        bail!("--baud must be positive");
    }
    let report = match (&args.port, &args.file) {
        (Some(port), _) => {
            ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst))
                .context("cannot install the Ctrl-C handler")?;
            let opts = PortOptions {
                port: port.clone(),
                baud: args.baud,
                seconds: args.seconds.unwrap_or(DEFAULT_SECONDS),
            };
            check::check_port(&opts, &STOP)?
        }
        (None, Some(file)) => {
            if args.baud.is_some() {
                bail!("--baud applies to --port only (a recording has no baud rate)");
            }
            check::check_file(file, args.seconds)?
        }
        (None, None) => bail!("--port PORT or --file REC.lhs is required"),
    };
    if let Some(p) = &args.json {
        atomic::write_json(p, &report)?;
    }
    print!("{}", report.text());
    Ok(report.exit_code())
}

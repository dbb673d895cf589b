//! One module per subcommand; each parses nothing itself and calls the library.

use clap::{Parser, Subcommand};

pub mod calibrate;
pub mod check;
pub mod decode;
pub mod demo;
pub mod export;
pub mod gateware;
pub mod import;
pub mod kappa;
pub mod legs;
pub mod record;
pub mod sample_args;
pub mod simulate;
pub mod stations;
pub mod track;
pub mod validate;

/// Measure where the light sensors sit on a lighthouse-tracked object, and track it.
#[derive(Debug, Parser)]
#[command(name = "lighthouse", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate the paper's swivel experiment, calibrate, validate, and write every report and plot.
    Demo(demo::Args),
    /// Emit the capture gateware as Verilog and a complete Quartus project for the DE0-Nano.
    Gateware(gateware::Args),
    /// Generate a synthetic experiment (a swivel, or a free object): frame file, recordings, and the truth.
    Simulate(simulate::Args),
    /// Record the raw byte stream of the capture board from a serial port.
    Record(record::Args),
    /// Bring-up report on the board and its link: baud rate, STATUS, channels, base stations, faults.
    Check(check::Args),
    /// Decode a recording: pulses, flashes, base-station info and sweep angles.
    Decode(decode::Args),
    /// Swivel-point (leg) positions from the hand-measured distances.
    Legs(legs::Args),
    /// Measure the sensor positions from swivel recordings (the seed paper, sections 5–6).
    Calibrate(calibrate::Args),
    /// Reconstruct the swivel point's path and report its spread (the seed paper, section 7).
    Validate(validate::Args),
    /// Relative condition number map (the seed paper, section 4 and appendix A).
    Kappa(kappa::Args),
    /// Convert another tool's recording (libsurvive) into recordings, frame and stations files.
    Import(import::Args),
    /// Track the 6-DoF pose of an object with known sensor positions from one or two base stations.
    Track(track::Args),
    /// Write a frame's sensors in another tool's format (a libsurvive device configuration).
    Export(export::Args),
    /// Solve the base stations' poses in one world frame from recordings of a known object both see.
    Stations(stations::Args),
}

/// Runs one subcommand; returns the process exit code on success.
pub fn run(cli: Cli) -> anyhow::Result<i32> {
    match cli.command {
        Command::Demo(a) => demo::run(a),
        Command::Gateware(a) => gateware::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Record(a) => record::run(a),
        Command::Check(a) => check::run(a),
        Command::Decode(a) => decode::run(a),
        Command::Legs(a) => legs::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Validate(a) => validate::run(a),
        Command::Kappa(a) => kappa::run(a),
        Command::Import(a) => import::run(a),
        Command::Track(a) => track::run(a),
        Command::Export(a) => export::run(a),
        Command::Stations(a) => stations::run(a),
    }
}

//! `lighthouse gateware --sensors N [--baud B] [--active-high] [--out DIR]`.

use anyhow::{Context, Result};
use lighthouse_gateware::{write_project, GatewareParams, ParamError};
use std::path::PathBuf;

/// Emit the capture gateware as Verilog plus a complete Quartus project (EP4CE22F17C6).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of sensor inputs (1–32), wired to GPIO_0 D[0..N-1].
    #[arg(long)]
    pub sensors: usize,
    /// UART baud rate; refused when 50 MHz / baud is more than 1 % off an integer divisor.
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// Sensor inputs are active high (light = 1) instead of the TS3633-CM1's active low.
    #[arg(long)]
    pub active_high: bool,
    /// log2 of the pulse queue depth (4–10).
    #[arg(long, default_value_t = GatewareParams::default().fifo_depth_log2)]
    pub fifo_depth_log2: usize,
    /// Pulses shorter than this many 20 ns ticks are not reported.
    #[arg(long, default_value_t = GatewareParams::default().glitch_ticks)]
    pub glitch_ticks: u32,
    /// Output directory.
    #[arg(long, default_value = "gateware-out")]
    pub out: PathBuf,
}

pub fn run(a: Args) -> Result<i32> {
    let params = GatewareParams {
        sensors: a.sensors,
        baud: a.baud,
        active_high: a.active_high,
        fifo_depth_log2: a.fifo_depth_log2,
        glitch_ticks: a.glitch_ticks,
        ..GatewareParams::default()
    };
    params.validate().map_err(|e| {
        // Name the flag to change; the parameter's own message says why.
        let flag = match e {
            ParamError::Sensors(_) => "--sensors",
            ParamError::ZeroBaud | ParamError::DivisorRange { .. } | ParamError::BaudError { .. } => "--baud",
            ParamError::FifoDepth(_) => "--fifo-depth-log2",
            ParamError::Glitch(_) => "--glitch-ticks",
            ParamError::Clock(_) => "clock",
        };
        anyhow::anyhow!("{flag}: {e}")
    })?;
    let files = write_project(&params, &a.out).context("cannot write the Quartus project")?;
    println!(
        "gateware for {} sensors at {} baud ({}), written to {}:",
        params.sensors,
        params.baud,
        if params.active_high {
            "active high"
        } else {
            "active low"
        },
        a.out.display()
    );
    for f in files {
        println!("  {}", f.display());
    }
    println!(
        "build: see {}/README.md (quartus_sh --flow compile)",
        a.out.display()
    );
    Ok(0)
}

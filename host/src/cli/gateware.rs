//! `lighthouse gateware --sensors N [--baud B] [--active-high] [--self-test[=always]] [--out DIR]`.

use anyhow::{Context, Result};
use lighthouse_gateware::{write_project, GatewareParams, ParamError, SelfTestMode};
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
    /// Add the self-test generator: while KEY1 is held (`--self-test`, or `=key1`) or always
    /// (`--self-test=always`), every channel sees an LH1-like pattern that `lighthouse decode`
    /// recognises, to check board, gateware and link without sensors or a base station.
    #[arg(long, value_enum, num_args = 0..=1, require_equals = true, default_missing_value = "key1", value_name = "WHEN")]
    pub self_test: Option<SelfTestWhen>,
    /// Output directory.
    #[arg(long, default_value = "gateware-out")]
    pub out: PathBuf,
}

/// When a `--self-test` build's generator drives the channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SelfTestWhen {
    /// While KEY1 is held.
    Key1,
    /// Always (the sensor pins are not read).
    Always,
}

pub fn run(a: Args) -> Result<i32> {
    let params = GatewareParams {
        sensors: a.sensors,
        baud: a.baud,
        active_high: a.active_high,
        fifo_depth_log2: a.fifo_depth_log2,
        glitch_ticks: a.glitch_ticks,
        self_test: match a.self_test {
            None => SelfTestMode::Off,
            Some(SelfTestWhen::Key1) => SelfTestMode::Key1,
            Some(SelfTestWhen::Always) => SelfTestMode::Always,
        },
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
            ParamError::SelfTestClock(_) => "--self-test",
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
    match params.self_test {
        SelfTestMode::Off => {}
        SelfTestMode::Key1 => println!("self-test: hold KEY1 and every channel sees the self-test pattern"),
        SelfTestMode::Always => {
            println!("self-test: every channel sees the self-test pattern; the sensor pins are not read")
        }
    }
    println!(
        "build: see {}/README.md (quartus_sh --flow compile)",
        a.out.display()
    );
    Ok(0)
}

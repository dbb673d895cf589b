//! Capture gateware of the lighthouse toolkit (seed paper section 6.1) in rust-hdl 0.46: every
//! sensor edge time-stamped at the board clock and streamed as wire-format frames over a UART.
//!
//! * [`blocks`]: the rust-hdl blocks and the top level.
//! * [`board`]: the DE0-Nano's pins and headers, read from the tables in `constraints/`.
//! * [`params`]: generation parameters and their limits.
//! * [`simulate_top`]: the real top level in a single-threaded stepping loop;
//!   [`try_simulate_top_traced`] also writes its waveforms (VCD) for GTKWave.
//! * [`model_bytes`]: a fast event-driven software model that gives the identical bytes.
//! * [`verilog`] and [`write_project`]: Verilog and a Quartus project for the DE0-Nano.
//!
//! The cycle-level rules that the model and the hardware share are in README.md, section
//! "Behaviour contract".

pub mod blocks;
pub mod board;
mod dispatch;
mod emit;
mod harness;
mod model;
pub mod params;
pub mod project;
mod waves;

pub use emit::{verilog, verilog_with_pattern, EmitError, PROJECT};
pub use harness::{
    simulate_top, simulate_top_stepped, try_simulate_top, try_simulate_top_traced,
    try_simulate_top_traced_stepped, try_simulate_top_with_reset,
};
pub use model::{model_bytes, try_model_bytes, FIFO_LATENCY, FRAME_PREP_CYCLES};
pub use params::{GatewareParams, ParamError, SelfTestMode};
pub use project::write_project;
pub use waves::{traced_names, TraceError};

/// Light on a pin, in ticks of the gateware clock AFTER polarity: the input shows light at clock
/// edge k iff start <= k < end. Pulses of one channel never overlap. Ticks count from reset (0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PinPulse {
    pub channel: u8,
    pub start: u64,
    pub end: u64,
}

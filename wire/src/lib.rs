//! The wire format between the capture gateware and the host (`shared/spec/wire-format.md`).
//!
//! This crate is the only place the format is written down in code. The gateware's tests, the
//! simulator's software model of the gateware and the host's decoder all use it, so a change
//! here is a change of the contract.
//!
//! * [`crc8`] and [`cobs`]: the two layers of a frame.
//! * [`Frame`]: the typed payloads and their encoder.
//! * [`StreamDecoder`]: bytes in chunks of any size → frames, with bad frames counted by cause.
//! * [`Unwrapper`] and [`EventDecoder`]: 32-bit tick stamps → 64-bit running ticks.
//! * [`recording`]: pulses from elsewhere (an import) → the byte stream the board would send.

pub mod cobs;
pub mod crc8;
mod decoder;
mod frame;
pub mod recording;
mod unwrap;

pub use decoder::{decode_all, DecodeError, DecodeStats, FrameError, StreamDecoder};
pub use frame::{Frame, PulseFrame, StatusFrame};
pub use unwrap::{Event, EventDecoder, Pulse, Status, Unwrapper};

/// Frame delimiter on the wire.
pub const DELIMITER: u8 = 0x00;
/// Type byte of a PULSE frame.
pub const TYPE_PULSE: u8 = 0x01;
/// Type byte of a STATUS frame.
pub const TYPE_STATUS: u8 = 0x02;
/// Wire-format version carried in STATUS frames.
pub const VERSION: u8 = 1;
/// Tick rate of the DE0-Nano build.
pub const DE0_NANO_CLOCK_HZ: u32 = 50_000_000;
/// A STATUS frame is sent every time these low bits of the tick counter roll over to zero.
pub const STATUS_PERIOD_BITS: u32 = 23;
/// Payload length (type byte included) of a PULSE frame.
pub const PULSE_PAYLOAD_LEN: usize = 8;
/// Payload length (type byte included) of a STATUS frame.
pub const STATUS_PAYLOAD_LEN: usize = 15;
/// Bytes of a PULSE frame on the wire (COBS overhead and delimiter included).
pub const PULSE_WIRE_LEN: usize = 11;
/// Bytes of a STATUS frame on the wire (COBS overhead and delimiter included).
pub const STATUS_WIRE_LEN: usize = 18;
/// Longest encoded frame the decoder buffers; anything longer is garbage.
pub const MAX_ENCODED_LEN: usize = 64;

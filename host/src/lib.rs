//! The `lighthouse` library: everything the command line does, callable from Rust.
//!
//! Decoding (bytes → pulses → flashes → hits → per-station samples) is the crate
//! `lighthouse_decode`; this crate runs the pipelines on its output.
//! * [`calibrate`], [`validate`], [`kappa_map`]: the seed paper's method on decoded recordings,
//!   built on the pure math of `lighthouse_geometry`.
//! * [`stations`]: the base stations' poses from a known object both see (`lighthouse stations`).
//! * [`check`]: the bring-up report on a board, its link and its light (`lighthouse check`).
//! * [`io`] reads and writes files and serial ports (recordings, frame files, reports).
//! * [`plot`] draws the figures (SVG).
//! * [`cli`] is one thin module per subcommand.

pub mod calibrate;
pub mod check;
pub mod cli;
pub mod decode_report;
pub mod io;
pub mod kappa_map;
pub mod plot;
pub mod stations;
pub mod track;
pub mod validate;

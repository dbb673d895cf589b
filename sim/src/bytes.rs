//! Light on the pins → the bytes the capture board sends.
//!
//! The simulator's job ends at the pins: a list of light intervals per input in gateware ticks.
//! Turning those into bytes is the gateware's business, done either by its fast software model
//! or by simulating the real top level (`lighthouse_gateware::{model_bytes, simulate_top}`).
//! This module is the one seam between the two crates: every gateware name the simulator uses
//! comes through it, so a change of the gateware API touches only this file (and, if the build
//! parameters themselves change, `Scene::gateware_params`, which fills them in from a scene's
//! `[gateware]` section). It knows nothing of scenes: the dependency runs scene → bytes only.

pub use lighthouse_gateware::{GatewareParams as Params, PinPulse};

/// Which implementation of the gateware makes the bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Backend {
    /// The gateware crate's event-driven software model (fast).
    #[default]
    Model,
    /// The rust-hdl simulation of the real top level (slow; must give identical bytes).
    Gateware,
}

/// Refuses parameters the gateware would refuse, with its message.
pub(crate) fn validate_params(p: &Params) -> Result<(), String> {
    p.validate().map_err(|e| format!("gateware parameters: {e}"))
}

/// The bytes the board sends from reset until tick `until` (bytes whose transmission
/// finished by then), made by the chosen implementation of the gateware.
pub fn make_bytes(
    params: &Params,
    pulses: &[PinPulse],
    until: u64,
    backend: Backend,
) -> Result<Vec<u8>, crate::error::SimError> {
    // Both gateware entry points panic on bad parameters: check here and say why instead.
    validate_params(params).map_err(crate::error::SimError::Gateware)?;
    Ok(match backend {
        Backend::Model => lighthouse_gateware::model_bytes(params, pulses, until),
        Backend::Gateware => lighthouse_gateware::simulate_top(params, pulses, until),
    })
}

/// [`make_bytes`] by the rust-hdl simulation, which also writes its waveforms to the file
/// `vcd` (a VCD for GTKWave: the top level's ports and the signals that explain the bytes).
pub fn make_bytes_traced(
    params: &Params,
    pulses: &[PinPulse],
    until: u64,
    vcd: &std::path::Path,
) -> Result<Vec<u8>, crate::error::SimError> {
    use crate::error::SimError;
    validate_params(params).map_err(SimError::Gateware)?;
    let file = std::fs::File::create(vcd).map_err(|e| SimError::io(vcd, e))?;
    let mut out = std::io::BufWriter::new(file);
    lighthouse_gateware::try_simulate_top_traced(params, pulses, until, &mut out).map_err(|e| match e {
        lighthouse_gateware::TraceError::Params(e) => SimError::Gateware(format!("gateware parameters: {e}")),
        lighthouse_gateware::TraceError::Io(e) => SimError::io(vcd, e),
    })
}

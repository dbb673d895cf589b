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

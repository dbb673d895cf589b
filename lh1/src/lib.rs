//! Facts of the HTC Vive base station 1.0 (LH1) signal that both the simulator (which makes
//! it) and the host (which decodes it) rely on, written once: timing, sync-pulse codes, the OOTX
//! bit stream, the base-station info block and the factory-calibration model; and the
//! gateware's self-test pattern ([`selftest`]), which the gateware makes and the decoder
//! recognises.
//!
//! See `shared/spec/lighthouse-v1.md`.

pub mod fcal;
pub mod info;
pub mod names;
pub mod ootx;
pub mod selftest;
pub mod sync;

pub use fcal::Fcal;
pub use info::BaseStationInfo;
pub use names::{Axis, Slot};
pub use ootx::{OotxDecoder, OotxError};
pub use sync::SyncCode;

use std::f64::consts::PI;

/// Rotor frequency.
pub const ROTOR_HZ: f64 = 60.0;
/// Rotor angular velocity, rad/s.
pub const OMEGA: f64 = 2.0 * PI * ROTOR_HZ;
/// Nominal window (sync flash to sync flash): the two rotors alternate, half a turn each.
pub const WINDOW_S: f64 = 1.0 / (2.0 * ROTOR_HZ);
/// Sync-pulse lengths are specified in ticks of this clock.
pub const SYNC_CLOCK_HZ: f64 = 48e6;
/// Field of view per axis (±): hits farther out are reflections or noise.
pub const FIELD_OF_VIEW: f64 = PI / 3.0;
/// Sync pulses are longer than this (`shared/spec/lighthouse-v1.md`: ~45 µs) …
pub const SYNC_MIN_S: f64 = 45e-6;
/// … and shorter than this (anything longer is sunlight or a stuck input).
pub const SYNC_MAX_S: f64 = 145e-6;

/// Sweep angle of a hit `dt` seconds after the start of its sync flash, for a window of
/// `window_s` seconds: `ω·dt − π/2` with `ω = π / window_s`.
///
/// Taking ω from the measured window (rather than the nominal 120π rad/s) is what makes the
/// angle immune to the gateware's crystal being off the base station's.
pub fn sweep_angle(dt_s: f64, window_s: f64) -> f64 {
    PI * dt_s / window_s - PI / 2.0
}

/// Inverse of [`sweep_angle`]: seconds after the sync start at which the sweep is at `angle`.
pub fn sweep_time(angle: f64, window_s: f64) -> f64 {
    (angle + PI / 2.0) * window_s / PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_reaches_zero_a_quarter_turn_after_sync() {
        assert!((sweep_time(0.0, WINDOW_S) - 4.1666667e-3).abs() < 1e-9);
        assert!(sweep_angle(sweep_time(0.3, WINDOW_S), WINDOW_S) - 0.3 < 1e-15);
        assert!((OMEGA - 120.0 * PI).abs() < 1e-12);
    }
}

//! Sync-pulse codes: the length of a sync pulse carries three bits.
//!
//! Nominal length in 48 MHz ticks is `3000 + 500·axis + 1000·data + 2000·skip`, which is
//! `3000 + 500·index` with `index = axis + 2·data + 4·skip`: eight lengths 10.42 µs apart.

use crate::{Axis, SYNC_CLOCK_HZ};

/// The three bits a sync pulse carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
pub struct SyncCode {
    /// The rotor that sweeps next: θ (the vertical-axis rotor) or φ.
    pub axis: Axis,
    /// One bit of the OOTX stream.
    pub data: bool,
    /// This base station does not sweep in this window.
    pub skip: bool,
}

/// Spacing of the code lengths, seconds.
pub const CODE_STEP_S: f64 = 500.0 / SYNC_CLOCK_HZ;
/// Length of code 0, seconds.
pub const CODE_BASE_S: f64 = 3000.0 / SYNC_CLOCK_HZ;

impl SyncCode {
    /// `axis + 2·data + 4·skip`.
    pub fn index(self) -> u8 {
        self.axis as u8 | (self.data as u8) << 1 | (self.skip as u8) << 2
    }

    /// The code with this index (only the low three bits are used).
    pub fn from_index(i: u8) -> SyncCode {
        SyncCode {
            axis: Axis::from_bit(i & 1 != 0),
            data: i & 2 != 0,
            skip: i & 4 != 0,
        }
    }

    /// Nominal pulse length, seconds.
    pub fn nominal_length_s(self) -> f64 {
        CODE_BASE_S + CODE_STEP_S * self.index() as f64
    }

    /// Nearest code to a measured length, and how far the length is from its nominal value
    /// (signed, seconds: positive when the pulse is longer).
    pub fn nearest(length_s: f64) -> (SyncCode, f64) {
        let i = ((length_s - CODE_BASE_S) / CODE_STEP_S).round().clamp(0.0, 7.0) as u8;
        let code = SyncCode::from_index(i);
        (code, length_s - code.nominal_length_s())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_match_the_spec() {
        assert!((SyncCode::from_index(0).nominal_length_s() - 62.5e-6).abs() < 1e-12);
        assert!((SyncCode::from_index(7).nominal_length_s() - 6500.0 / 48e6).abs() < 1e-12);
        let c = SyncCode {
            axis: Axis::Phi,
            data: false,
            skip: true,
        };
        assert_eq!(c.index(), 5);
        assert!((c.nominal_length_s() - 5500.0 / 48e6).abs() < 1e-15);
        for i in 0..8 {
            let c = SyncCode::from_index(i);
            assert_eq!(c.index(), i);
            let (n, e) = SyncCode::nearest(c.nominal_length_s() + 4e-6);
            assert_eq!(n, c);
            assert!((e - 4e-6).abs() < 1e-12);
        }
    }
}

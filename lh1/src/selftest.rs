//! The gateware's built-in self-test pattern, written down once: the generator in the gateware
//! (`lighthouse gateware --self-test`) builds its constants and its OOTX ROM from
//! [`SELF_TEST`], and the decoder recognises a recording of it by the same facts.
//!
//! The pattern is one LH1 base station in mode A, made of whole *units* of
//! [`SelfTestPattern::unit_ticks`] clock ticks, so that the generator needs one unit counter
//! and one window counter shared by every channel, and each channel's sweep pulse is a token
//! passed from channel to channel (no comparator per channel):
//!
//! * a window is `window_units` units; the axis alternates (θ, φ, θ, …), skip is always 0,
//!   and window `w` carries OOTX bit `w mod L` of [`SelfTestPattern::ootx_bits`] (L bits,
//!   one frame of [`self_test_info`], sent over and over);
//! * the sync flash lights every channel from unit [`SelfTestPattern::flash_unit`] for
//!   `sync_units + code index` units (code index = axis + 2·data), which is the nominal LH1
//!   length within a few ticks at 50 MHz; it starts one unit into the counter's window so that
//!   the first flash after power-up comes after the capture's reset;
//! * channel `c` is lit for unit `sweep_unit[axis] + c` of the window: a sweep pulse one unit
//!   wide, so its centre, and hence its angle, is a fixed number of half units after the flash
//!   ([`SelfTestPattern::angle`]).
//!
//! Times are in *generator cycles*: cycle 0 is the clock period before the first clock edge
//! after power-up. The capture gateware stamps a light run that starts in generator cycle `g`
//! with `rise = g` (its tick counter reads k in generator cycle k + 2, and the synchroniser's
//! latency and the arbiter's correction make up the rest; see the gateware's README).

use crate::ootx::encode_frame;
use crate::{sweep_angle, Axis, BaseStationInfo, Fcal, SyncCode};

/// What the pattern's OOTX frame says: its id spells "SELFTEST", so no real base station is
/// taken for it and it for none.
pub const SELF_TEST_ID: u32 = 0x5E1F_7E57;
/// The pattern's `fw_version` field (a real base station's is a small number too).
pub const SELF_TEST_FW_VERSION: u16 = 1;
/// The clock the pattern's tick counts are meant for (the DE0-Nano's oscillator).
pub const SELF_TEST_CLOCK_HZ: u32 = 50_000_000;

/// The facts of the self-test pattern; [`SELF_TEST`] is the one the gateware generates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SelfTestPattern {
    /// Clock ticks per unit.
    pub unit_ticks: u32,
    /// Units per window (sync flash to sync flash).
    pub window_units: u32,
    /// The unit of the generator's window in which the sync flash starts.
    pub flash_unit: u32,
    /// Length of a code-0 sync flash in units; code index k lasts `sync_units + k` units.
    pub sync_units: u32,
    /// Per axis (θ, φ): the unit of the window in which channel 0 is lit.
    pub sweep_unit: [u32; 2],
}

/// The pattern of `lighthouse gateware --self-test`: units of 521 ticks (10.42 µs, the step
/// between two sync codes at 50 MHz), 800 units a window (8.336 ms, +320 ppm from the nominal
/// 8.333 ms, well inside the 1 % the decoder accepts), flashes of 6–9 units (3,126–4,689 ticks
/// against the nominal 3,125–4,688), channel c at θ = (c − 19.5)·0.225° and
/// φ = (c − 99.5)·0.225°.
pub const SELF_TEST: SelfTestPattern = SelfTestPattern {
    unit_ticks: 521,
    window_units: 800,
    flash_unit: 1,
    sync_units: 6,
    sweep_unit: [381, 301],
};

/// The info block the pattern sends: its id and firmware version, everything else zero (no
/// factory calibration, so the decoded angles are the generated ones whether or not a
/// decoder corrects for it).
pub fn self_test_info() -> BaseStationInfo {
    BaseStationInfo {
        fw_version: SELF_TEST_FW_VERSION,
        id: SELF_TEST_ID,
        fcal: Fcal::default(),
        ..Default::default()
    }
}

/// One lit interval of a channel in generator cycles: lit in cycles `start..end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Light {
    pub channel: u8,
    pub start: u64,
    pub end: u64,
}

impl SelfTestPattern {
    /// Ticks per window.
    pub fn window_ticks(&self) -> u64 {
        self.unit_ticks as u64 * self.window_units as u64
    }

    /// The OOTX bits the windows carry, one per window, repeated: one frame of
    /// [`self_test_info`] (preamble included).
    pub fn ootx_bits(&self) -> Vec<bool> {
        encode_frame(&self_test_info().to_payload())
    }

    /// The sync code of window `w` (counted from power-up), given the pattern's OOTX bits.
    pub fn code(&self, w: u64, bits: &[bool]) -> SyncCode {
        SyncCode {
            axis: Axis::from_bit(w % 2 == 1),
            data: bits[(w % bits.len() as u64) as usize],
            skip: false,
        }
    }

    /// The units a flash of `code` lasts.
    pub fn flash_units(&self, code: SyncCode) -> u32 {
        self.sync_units + code.index() as u32
    }

    /// The unit of the window in which `channel` is lit on `axis`.
    pub fn channel_unit(&self, axis: Axis, channel: u8) -> u32 {
        self.sweep_unit[axis as usize] + channel as u32
    }

    /// Ticks from the start of a flash to the centre of `channel`'s sweep pulse on `axis`.
    pub fn centre_ticks(&self, axis: Axis, channel: u8) -> f64 {
        (self.channel_unit(axis, channel) - self.flash_unit) as f64 * self.unit_ticks as f64
            + self.unit_ticks as f64 / 2.0
    }

    /// The sweep angle the decoder must find for `channel` on `axis`, radians.
    pub fn angle(&self, axis: Axis, channel: u8) -> f64 {
        let w = self.window_ticks() as f64;
        sweep_angle(self.centre_ticks(axis, channel) / w, 1.0)
    }

    /// Every lit interval of channels `0..channels` that starts before generator cycle `until`,
    /// in start order (the flash on every channel, then the sweep pulses).
    pub fn lights(&self, channels: u8, until: u64) -> Vec<Light> {
        let (u, w) = (self.unit_ticks as u64, self.window_ticks());
        let bits = self.ootx_bits();
        let mut out = Vec::new();
        for n in 0..until.div_ceil(w) {
            let code = self.code(n, &bits);
            let flash = n * w + self.flash_unit as u64 * u;
            let flash_end = flash + self.flash_units(code) as u64 * u;
            out.extend((0..channels).map(|c| Light {
                channel: c,
                start: flash,
                end: flash_end,
            }));
            out.extend((0..channels).map(|c| {
                let start = n * w + self.channel_unit(code.axis, c) as u64 * u;
                Light {
                    channel: c,
                    start,
                    end: start + u,
                }
            }));
        }
        out.retain(|l| l.start < until);
        out
    }

    /// Whether the pattern fits its own rules for up to 32 channels: flashes within a nominal
    /// sync length, every sweep pulse after the longest flash, inside its window and in the
    /// field of view.
    pub fn check(&self) -> Result<(), String> {
        let hz = SELF_TEST_CLOCK_HZ as f64;
        for i in 0..4 {
            let code = SyncCode::from_index(i);
            let len = self.flash_units(code) as f64 * self.unit_ticks as f64 / hz;
            let (nearest, off) = SyncCode::nearest(len);
            if nearest != code || off.abs() > 1e-6 {
                return Err(format!(
                    "flash of code {i} lasts {len} s, {off} s off its nominal length"
                ));
            }
        }
        let longest_flash = self.flash_unit + self.flash_units(SyncCode::from_index(3));
        for axis in [Axis::Theta, Axis::Phi] {
            let first = self.channel_unit(axis, 0);
            let last = self.channel_unit(axis, 31);
            if first <= longest_flash || last >= self.window_units {
                return Err(format!(
                    "axis {axis:?}: sweep units {first}..={last} overlap a flash"
                ));
            }
            for c in [0, 31] {
                if self.angle(axis, c).abs() > crate::FIELD_OF_VIEW {
                    return Err(format!("axis {axis:?}: channel {c} is out of the field of view"));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{OotxDecoder, WINDOW_S};

    #[test]
    fn the_pattern_is_lh1_like() {
        SELF_TEST.check().unwrap();
        let w = SELF_TEST.window_ticks() as f64 / SELF_TEST_CLOCK_HZ as f64;
        assert!((w / WINDOW_S - 1.0).abs() < 400e-6, "{w}");
        // The angles are evenly spaced, a unit apart, and θ differs from φ.
        let step = SELF_TEST.angle(Axis::Theta, 1) - SELF_TEST.angle(Axis::Theta, 0);
        assert!((step - std::f64::consts::PI / 800.0).abs() < 1e-12);
        assert!((SELF_TEST.angle(Axis::Theta, 0).to_degrees() + 19.5 * 0.225).abs() < 1e-9);
        assert!((SELF_TEST.angle(Axis::Phi, 0).to_degrees() + 99.5 * 0.225).abs() < 1e-9);
    }

    #[test]
    fn the_ootx_frame_decodes_to_the_self_test_id() {
        let bits = SELF_TEST.ootx_bits();
        let mut d = OotxDecoder::new();
        let frames: Vec<_> = bits
            .iter()
            .chain(bits.iter())
            .filter_map(|&b| d.push(b))
            .collect();
        assert_eq!(frames.len(), 2);
        for f in frames {
            let info = BaseStationInfo::from_payload(&f.unwrap()).unwrap();
            assert_eq!(info, self_test_info());
            assert_eq!(info.id, SELF_TEST_ID);
        }
    }

    #[test]
    fn lights_follow_the_codes() {
        let bits = SELF_TEST.ootx_bits();
        let w = SELF_TEST.window_ticks();
        let lights = SELF_TEST.lights(2, 3 * w);
        assert_eq!(lights.len(), 3 * 4);
        // Window 1 is a φ window whose flash carries bit 1 of the frame (a preamble zero).
        let flash = lights[4];
        assert_eq!(flash.start, w + 521);
        assert_eq!(flash.end - flash.start, 521 * 7);
        assert_eq!(SELF_TEST.code(1, &bits).axis, Axis::Phi);
        let sweep = lights[7];
        assert_eq!((sweep.channel, sweep.start), (1, w + 302 * 521));
        // The centre of that pulse, seen from its flash, is at the pattern's angle.
        let centre = (sweep.start + sweep.end) as f64 / 2.0 - flash.start as f64;
        let angle = sweep_angle(centre / w as f64, 1.0);
        assert!((angle - SELF_TEST.angle(Axis::Phi, 1)).abs() < 1e-12);
    }
}

//! Generation parameters of the capture gateware and their validation.
//!
//! Every limit here protects a cycle-level promise of the behaviour contract (README.md): the
//! UART divisor must fit its counter and leave the framer time to prepare each byte, and a
//! STATUS frame must always fit between two rollovers so that none is ever skipped.

use lighthouse_lh1::selftest::SELF_TEST_CLOCK_HZ;
use thiserror::Error;

pub use crate::blocks::channel::MAX_GLITCH_TICKS;

/// Parameters of one gateware build.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GatewareParams {
    /// Number of sensor inputs, 1–32.
    pub sensors: usize,
    /// UART baud rate; the divisor `clock_hz / baud` is rounded and must be within 1 %.
    pub baud: u32,
    /// `false` (the board default): the input is low while light is present (TS3633-CM1).
    pub active_high: bool,
    /// log2 of the pulse FIFO depth, 4–10 (16–1024 pulses).
    pub fifo_depth_log2: usize,
    /// Light (and dark) runs shorter than this many ticks are ignored, 1–16 (the filter keeps
    /// its last G samples per channel in flip-flops, see `blocks/history.rs`).
    pub glitch_ticks: u32,
    /// Tick rate of the clock input.
    pub clock_hz: u32,
    /// Whether the build has the self-test generator (`blocks/self_test.rs`) in front of the
    /// sensor pins. Off: the emitted Verilog is exactly that of a build without it.
    pub self_test: SelfTestMode,
}

/// When the self-test generator drives the channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SelfTestMode {
    /// No generator in the build.
    #[default]
    Off,
    /// While KEY1 is held.
    Key1,
    /// Always: the sensor pins are not read.
    Always,
}

impl Default for GatewareParams {
    fn default() -> Self {
        Self {
            sensors: 8,
            baud: 1_000_000,
            active_high: false,
            fifo_depth_log2: 8,
            glitch_ticks: 3,
            clock_hz: 50_000_000,
            self_test: SelfTestMode::Off,
        }
    }
}

/// Smallest accepted UART divisor: the framer needs a few cycles per byte and the 18-cycle
/// frame preparation should normally hide behind the previous frame's last byte.
pub const MIN_DIVISOR: u32 = 16;
/// Largest accepted UART divisor: a STATUS frame plus one PULSE frame (29 bytes, 290 bit
/// times) must fit in one STATUS period (2^23 ticks) so that a STATUS request is never still
/// pending at the next.
pub const MAX_DIVISOR: u32 = 16_383;
/// Supported FIFO depths (log2).
pub const FIFO_DEPTH_LOG2_RANGE: std::ops::RangeInclusive<usize> = 4..=10;

/// Why a parameter set is refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    #[error("sensor count {0} is outside 1..=32")]
    Sensors(usize),
    #[error("clock_hz must be at least 1 MHz, got {0}")]
    Clock(u32),
    #[error("baud rate must be positive")]
    ZeroBaud,
    #[error(
        "baud {baud} needs UART divisor {divisor} (clock {clock_hz} Hz), outside {MIN_DIVISOR}..={MAX_DIVISOR}"
    )]
    DivisorRange { baud: u32, clock_hz: u32, divisor: u32 },
    #[error(
        "baud {baud}: divisor {divisor} gives {actual:.1} baud, an error of {error_percent:.2} % (more than 1 %)"
    )]
    BaudError {
        baud: u32,
        divisor: u32,
        actual: f64,
        error_percent: f64,
    },
    #[error("fifo_depth_log2 {0} is outside 4..=10")]
    FifoDepth(usize),
    #[error("glitch_ticks {0} is outside 1..={MAX_GLITCH_TICKS} (the filter keeps its last G samples)")]
    Glitch(u32),
    #[error("the self-test pattern is defined in ticks of a {SELF_TEST_CLOCK_HZ} Hz clock, not {0} Hz")]
    SelfTestClock(u32),
}

impl GatewareParams {
    /// Parameters with `sensors` inputs and every other value at its default.
    pub fn with_sensors(sensors: usize) -> Self {
        Self {
            sensors,
            ..Self::default()
        }
    }

    /// Checks every parameter; the message of the error says which and why.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(1..=32).contains(&self.sensors) {
            return Err(ParamError::Sensors(self.sensors));
        }
        if self.clock_hz < 1_000_000 {
            return Err(ParamError::Clock(self.clock_hz));
        }
        if self.baud == 0 {
            return Err(ParamError::ZeroBaud);
        }
        let divisor = self.divisor();
        if !(MIN_DIVISOR..=MAX_DIVISOR).contains(&divisor) {
            return Err(ParamError::DivisorRange {
                baud: self.baud,
                clock_hz: self.clock_hz,
                divisor,
            });
        }
        let actual = self.clock_hz as f64 / divisor as f64;
        let error_percent = (actual - self.baud as f64).abs() / self.baud as f64 * 100.0;
        if error_percent > 1.0 {
            return Err(ParamError::BaudError {
                baud: self.baud,
                divisor,
                actual,
                error_percent,
            });
        }
        if !FIFO_DEPTH_LOG2_RANGE.contains(&self.fifo_depth_log2) {
            return Err(ParamError::FifoDepth(self.fifo_depth_log2));
        }
        if !(1..=MAX_GLITCH_TICKS).contains(&self.glitch_ticks) {
            return Err(ParamError::Glitch(self.glitch_ticks));
        }
        if self.self_test != SelfTestMode::Off && self.clock_hz != SELF_TEST_CLOCK_HZ {
            return Err(ParamError::SelfTestClock(self.clock_hz));
        }
        Ok(())
    }

    /// UART clock divisor: clock ticks per bit, `clock_hz / baud` rounded to nearest.
    pub fn divisor(&self) -> u32 {
        if self.baud == 0 {
            return 0;
        }
        ((self.clock_hz as u64 + self.baud as u64 / 2) / self.baud as u64) as u32
    }

    /// Ticks one UART byte (start, 8 data, stop) occupies on the line.
    pub fn byte_ticks(&self) -> u64 {
        10 * self.divisor() as u64
    }

    /// FIFO capacity in pulses.
    pub fn fifo_depth(&self) -> usize {
        1 << self.fifo_depth_log2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_exact() {
        let p = GatewareParams::default();
        p.validate().unwrap();
        assert_eq!(p.divisor(), 50);
    }

    #[test]
    fn refuses_bad_values_with_reasons() {
        let bad = |f: fn(&mut GatewareParams)| {
            let mut p = GatewareParams::default();
            f(&mut p);
            p.validate().unwrap_err()
        };
        assert_eq!(bad(|p| p.sensors = 0), ParamError::Sensors(0));
        assert_eq!(bad(|p| p.sensors = 33), ParamError::Sensors(33));
        assert_eq!(bad(|p| p.baud = 0), ParamError::ZeroBaud);
        assert!(matches!(
            bad(|p| p.baud = 5_000_000),
            ParamError::DivisorRange { divisor: 10, .. }
        ));
        // 50 MHz / 1.5 Mbaud = 33.3 -> 33 -> 1.515 Mbaud, 1.01 % off.
        let e = bad(|p| p.baud = 1_500_000);
        assert!(matches!(e, ParamError::BaudError { divisor: 33, .. }), "{e}");
        assert!(e.to_string().contains("more than 1 %"));
        assert_eq!(bad(|p| p.fifo_depth_log2 = 3), ParamError::FifoDepth(3));
        assert_eq!(bad(|p| p.glitch_ticks = 0), ParamError::Glitch(0));
        let e = bad(|p| p.glitch_ticks = 17);
        assert_eq!(e, ParamError::Glitch(17));
        assert!(e.to_string().contains("outside 1..=16"), "{e}");
        let p = GatewareParams {
            glitch_ticks: 16,
            ..Default::default()
        };
        p.validate().unwrap();
        let e = bad(|p| {
            p.self_test = SelfTestMode::Key1;
            p.clock_hz = 48_000_000;
        });
        assert_eq!(e, ParamError::SelfTestClock(48_000_000));
    }

    #[test]
    fn the_largest_divisor_keeps_a_status_inside_its_period() {
        use lighthouse_wire::{PULSE_WIRE_LEN, STATUS_PERIOD_BITS, STATUS_WIRE_LEN};
        // Frame preparation plus a STATUS and one PULSE frame behind it, at 10 bit times a byte.
        let worst = 2 * crate::blocks::framer::PREP_CYCLES
            + 10 * MAX_DIVISOR as u64 * (STATUS_WIRE_LEN + PULSE_WIRE_LEN) as u64;
        assert!(worst < 1 << STATUS_PERIOD_BITS, "{worst}");
        assert_eq!(STATUS_WIRE_LEN + PULSE_WIRE_LEN, 29);
    }

    #[test]
    fn common_rates_within_one_percent() {
        for baud in [
            115_200, 230_400, 460_800, 921_600, 1_000_000, 2_000_000, 2_500_000,
        ] {
            let p = GatewareParams {
                baud,
                ..Default::default()
            };
            p.validate().unwrap_or_else(|e| panic!("{baud}: {e}"));
        }
    }
}

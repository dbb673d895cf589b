//! 32-bit tick stamps → 64-bit running ticks.
//!
//! The gateware's counter wraps every 86 s at 50 MHz. The host keeps a 64-bit running time `T`
//! and reads each stamp as a signed 32-bit step from it; STATUS frames at least every 2^23 ticks
//! keep the step far from 2^31.

use crate::{DecodeError, DecodeStats, Frame, StreamDecoder};

/// Tick unwrapping per the wire format: `T + ((t − T) mod 2^32)` as a signed difference.
#[derive(Debug, Clone, Copy, Default)]
pub struct Unwrapper {
    last: Option<u64>,
}

impl Unwrapper {
    pub fn new() -> Self {
        Self::default()
    }

    /// The 64-bit value of stamp `t`; the first stamp seen is taken as is.
    pub fn unwrap(&mut self, t: u32) -> u64 {
        let v = match self.last {
            None => t as u64,
            Some(last) => {
                let diff = t.wrapping_sub(last as u32) as i32 as i64;
                // Never go below zero, even for a stamp that claims to precede the first one.
                (last as i64 + diff).max(0) as u64
            }
        };
        self.last = Some(v);
        v
    }

    /// The latest running time, if any stamp has been seen.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

/// One light pulse with its rise unwrapped to 64-bit ticks: the pulse every later stage uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Pulse {
    /// Input channel, 0-based, as wired on the board.
    pub channel: u8,
    /// Tick of the first clock edge the synchronised input showed light.
    pub rise: u64,
    /// Ticks the input showed light, saturating at 0xFFFF.
    pub width: u16,
}

/// A STATUS frame with its stamp unwrapped to 64-bit ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Status {
    /// Tick counter when the frame was queued.
    pub now: u64,
    /// Pulses lost since reset because a queue was full (saturating).
    pub dropped: u32,
    /// Tick rate in Hz.
    pub clock_hz: u32,
    /// Number of sensor inputs in the build.
    pub sensors: u8,
    /// Wire-format version.
    pub version: u8,
}

/// A frame with its stamp unwrapped to 64 bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    Pulse(Pulse),
    Status(Status),
}

impl Unwrapper {
    /// The frame as an event, its stamp unwrapped against the running time (frames must be
    /// fed in stream order).
    pub fn event(&mut self, f: Frame) -> Event {
        let t = self.unwrap(f.stamp());
        match f {
            Frame::Pulse(p) => Event::Pulse(Pulse {
                channel: p.channel,
                rise: t,
                width: p.width,
            }),
            Frame::Status(s) => Event::Status(Status {
                now: t,
                dropped: s.dropped,
                clock_hz: s.clock_hz,
                sensors: s.sensors,
                version: s.version,
            }),
        }
    }
}

/// Stream decoder and unwrapper together: bytes → [`Event`]s.
#[derive(Debug, Clone, Default)]
pub struct EventDecoder {
    frames: StreamDecoder,
    ticks: Unwrapper,
}

impl EventDecoder {
    pub fn new() -> Self {
        EventDecoder {
            frames: StreamDecoder::new(),
            ticks: Unwrapper::new(),
        }
    }

    pub fn stats(&self) -> &DecodeStats {
        self.frames.stats()
    }

    /// Feeds a chunk; `sink` gets every event in stream order.
    pub fn push(&mut self, bytes: &[u8], mut sink: impl FnMut(Event)) {
        self.push_with(bytes, &mut sink, |_| {})
    }

    /// Feeds a chunk; `sink` gets every event and `on_bad` every bad frame, in order.
    pub fn push_with(&mut self, bytes: &[u8], mut sink: impl FnMut(Event), on_bad: impl FnMut(DecodeError)) {
        let ticks = &mut self.ticks;
        self.frames.push_with(bytes, |f| sink(ticks.event(f)), on_bad)
    }

    /// Declares the end of the input (see [`StreamDecoder::finish`]).
    pub fn finish(&mut self) -> bool {
        self.frames.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwraps_through_the_wrap() {
        let mut u = Unwrapper::new();
        assert_eq!(u.unwrap(0xFFFF_FF00), 0xFFFF_FF00);
        assert_eq!(u.unwrap(0x0000_0100), 0x1_0000_0100);
        // A slightly older stamp (a pulse queued after a later status) goes back, not forward.
        assert_eq!(u.unwrap(0xFFFF_FFF0), 0xFFFF_FFF0);
        assert_eq!(u.unwrap(0x0080_0000), 0x1_0080_0000);
    }

    #[test]
    fn events_carry_every_field_with_the_stamp_unwrapped() {
        use crate::{PulseFrame, StatusFrame};
        let mut u = Unwrapper::new();
        let s = Frame::Status(StatusFrame {
            now: 0xFFFF_FFF0,
            dropped: 7,
            clock_hz: 48_000_000,
            sensors: 5,
            version: 1,
        });
        let p = Frame::Pulse(PulseFrame {
            channel: 3,
            rise: 0x10,
            width: 99,
        });
        assert_eq!(
            u.event(s),
            Event::Status(Status {
                now: 0xFFFF_FFF0,
                dropped: 7,
                clock_hz: 48_000_000,
                sensors: 5,
                version: 1
            })
        );
        assert_eq!(
            u.event(p),
            Event::Pulse(Pulse {
                channel: 3,
                rise: 0x1_0000_0010,
                width: 99
            })
        );
    }
}

//! Typed frames and their encoding: `COBS(payload ‖ crc8(payload)) ‖ 0x00`.

use crate::{cobs, crc8::crc8, DecodeError, DELIMITER, PULSE_PAYLOAD_LEN, STATUS_PAYLOAD_LEN};
use crate::{TYPE_PULSE, TYPE_STATUS};

/// A PULSE frame: one light pulse seen by one input channel, with its 32-bit stamp as on the
/// wire (the host unwraps it into a [`crate::Pulse`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PulseFrame {
    /// Input channel, 0-based, as wired on the board (the spec's `sensor` field).
    pub channel: u8,
    /// Tick counter at the first clock edge the synchronised input showed light.
    pub rise: u32,
    /// Ticks the input showed light, saturating at 0xFFFF.
    pub width: u16,
}

/// A STATUS frame: the gateware's periodic health report, with its 32-bit stamp as on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct StatusFrame {
    /// Tick counter when the frame was queued.
    pub now: u32,
    /// Pulses lost since reset because a queue was full (saturating).
    pub dropped: u32,
    /// Tick rate in Hz.
    pub clock_hz: u32,
    /// Number of sensor inputs in the build.
    pub sensors: u8,
    /// Wire-format version.
    pub version: u8,
}

/// A frame of the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Frame {
    Pulse(PulseFrame),
    Status(StatusFrame),
}

impl Frame {
    /// The frame's 32-bit tick stamp (rise of a pulse, `now` of a status).
    pub fn stamp(&self) -> u32 {
        match self {
            Frame::Pulse(p) => p.rise,
            Frame::Status(s) => s.now,
        }
    }

    /// The payload: type byte and body, without CRC.
    pub fn payload(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(STATUS_PAYLOAD_LEN);
        match self {
            Frame::Pulse(x) => {
                p.push(TYPE_PULSE);
                p.push(x.channel);
                p.extend_from_slice(&x.rise.to_le_bytes());
                p.extend_from_slice(&x.width.to_le_bytes());
            }
            Frame::Status(s) => {
                p.push(TYPE_STATUS);
                p.extend_from_slice(&s.now.to_le_bytes());
                p.extend_from_slice(&s.dropped.to_le_bytes());
                p.extend_from_slice(&s.clock_hz.to_le_bytes());
                p.push(s.sensors);
                p.push(s.version);
            }
        }
        p
    }

    /// Appends the frame as it goes on the wire, delimiter included.
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        let mut p = self.payload();
        p.push(crc8(&p));
        cobs::encode(&p, out);
        out.push(DELIMITER);
    }

    /// The frame as it goes on the wire, delimiter included.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(crate::STATUS_WIRE_LEN);
        self.encode_into(&mut v);
        v
    }

    /// Parses a de-stuffed block (`payload ‖ crc`).
    pub fn parse(block: &[u8]) -> Result<Frame, DecodeError> {
        if block.len() < 2 {
            return Err(DecodeError::Length);
        }
        let (payload, crc) = block.split_at(block.len() - 1);
        if crc8(payload) != crc[0] {
            return Err(DecodeError::Crc);
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([payload[i], payload[i + 1], payload[i + 2], payload[i + 3]]);
        match payload[0] {
            TYPE_PULSE if payload.len() == PULSE_PAYLOAD_LEN => Ok(Frame::Pulse(PulseFrame {
                channel: payload[1],
                rise: u32_at(2),
                width: u16::from_le_bytes([payload[6], payload[7]]),
            })),
            TYPE_STATUS if payload.len() == STATUS_PAYLOAD_LEN => Ok(Frame::Status(StatusFrame {
                now: u32_at(1),
                dropped: u32_at(5),
                clock_hz: u32_at(9),
                sensors: payload[13],
                version: payload[14],
            })),
            TYPE_PULSE | TYPE_STATUS => Err(DecodeError::Length),
            _ => Err(DecodeError::UnknownType),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_lengths_match_the_spec_table() {
        let p = Frame::Pulse(PulseFrame {
            channel: 3,
            rise: 0x0102_0304,
            width: 0x0506,
        });
        let s = Frame::Status(StatusFrame {
            now: 1,
            dropped: 2,
            clock_hz: 50_000_000,
            sensors: 8,
            version: 1,
        });
        assert_eq!(p.payload().len(), PULSE_PAYLOAD_LEN);
        assert_eq!(s.payload().len(), STATUS_PAYLOAD_LEN);
        assert_eq!(p.to_bytes().len(), crate::PULSE_WIRE_LEN);
        assert_eq!(s.to_bytes().len(), crate::STATUS_WIRE_LEN);
    }

    #[test]
    fn little_endian_layout() {
        let p = Frame::Pulse(PulseFrame {
            channel: 3,
            rise: 0x0102_0304,
            width: 0x0506,
        });
        assert_eq!(p.payload(), vec![0x01, 3, 4, 3, 2, 1, 6, 5]);
    }
}

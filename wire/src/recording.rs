//! A recording made from pulses that did not come through the capture board (a libsurvive
//! import, a converted data set): the byte stream the board would have sent for them, so every
//! tool reads it like any other `.lhs`.
//!
//! The stream follows the board's rules (`shared/spec/wire-format.md`): a STATUS frame at every
//! multiple of 2^23 ticks from the one at or before the first pulse's end, PULSE frames queued
//! in order of pulse end, 32-bit stamps, widths saturating at 0xFFFF. STATUS frames at that
//! cadence are what lets a reader unwrap the 32-bit stamps, whatever gaps the pulses have.

use crate::{Frame, Pulse, PulseFrame, StatusFrame, STATUS_PERIOD_BITS, VERSION};

/// The bytes of a recording of `pulses` (any order; 64-bit rise ticks) at `clock_hz`, from a
/// source with `channels` inputs.
pub fn encode_pulses(pulses: &[Pulse], clock_hz: u32, channels: u8) -> Vec<u8> {
    let mut by_end: Vec<(u64, Pulse)> = pulses.iter().map(|p| (p.rise + p.width as u64, *p)).collect();
    by_end.sort_by_key(|&(end, p)| (end, p.rise, p.channel));
    let period = 1u64 << STATUS_PERIOD_BITS;
    let mut out = Vec::with_capacity(pulses.len() * crate::PULSE_WIRE_LEN + 64);
    let Some(&(first_end, _)) = by_end.first() else {
        return out;
    };
    let status = |now: u64, out: &mut Vec<u8>| {
        Frame::Status(StatusFrame {
            now: now as u32,
            dropped: 0,
            clock_hz,
            sensors: channels,
            version: VERSION,
        })
        .encode_into(out)
    };
    let mut next_status = first_end / period * period;
    for (end, p) in by_end {
        while next_status <= end {
            status(next_status, &mut out);
            next_status += period;
        }
        Frame::Pulse(PulseFrame {
            channel: p.channel,
            rise: p.rise as u32,
            width: p.width,
        })
        .encode_into(&mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Event, EventDecoder};

    #[test]
    fn round_trips_through_the_event_decoder_across_a_wrap() {
        // Pulses spread over ~3 × 2^32 ticks with long gaps, unsorted.
        let mut pulses: Vec<Pulse> = (0..400u64)
            .map(|k| Pulse {
                channel: (k % 7) as u8,
                rise: 5_000_000_000 + k * 31_000_000 + (k % 3) * 1000,
                width: 100 + (k as u16 % 50) * 60,
            })
            .collect();
        pulses.reverse();
        let bytes = encode_pulses(&pulses, 48_000_000, 7);
        let mut d = EventDecoder::new();
        let (mut got, mut statuses) = (Vec::new(), Vec::new());
        d.push(&bytes, |e| match e {
            Event::Pulse(p) => got.push(p),
            Event::Status(s) => statuses.push(s),
        });
        assert!(!d.finish());
        assert_eq!(d.stats().bad_frames(), 0);
        let mut want = pulses.clone();
        want.sort_by_key(|p| (p.rise + p.width as u64, p.rise));
        // The reader's ticks start at the first stamp as sent (32 bits): the same pulses, the
        // same spacing, shifted by a multiple of 2^32.
        assert_eq!(got.len(), want.len());
        let shift = want[0].rise - got[0].rise;
        assert_eq!(shift % (1 << 32), 0);
        let same = got
            .iter()
            .zip(&want)
            .all(|(g, w)| (g.channel, g.rise + shift, g.width) == (w.channel, w.rise, w.width));
        assert!(same, "pulses differ after the round trip");
        // The first STATUS is at or before the first pulse's end, then every 2^23 ticks.
        assert!(statuses[0].now <= got[0].rise + got[0].width as u64);
        assert!(statuses.windows(2).all(|w| w[1].now - w[0].now == 1 << 23));
        assert!(statuses
            .iter()
            .all(|s| s.clock_hz == 48_000_000 && s.sensors == 7));
    }

    #[test]
    fn no_pulses_no_bytes() {
        assert!(encode_pulses(&[], 48_000_000, 1).is_empty());
    }
}

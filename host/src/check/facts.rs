//! What a stretch of the board's byte stream says about the board, the link and the light:
//! the facts a bring-up report is made of, before anything is judged a fault.

use lighthouse_decode::{decode_recording, flashes::sync_range, Mode};
use lighthouse_lh1::Slot;
use lighthouse_wire::{DecodeStats, Event, EventDecoder, DE0_NANO_CLOCK_HZ};
use serde::Serialize;

/// A pulse this long is no LH1 light: sync flashes last at most 135 µs and sweeps tens of µs,
/// so an input that shows pulses of a millisecond and more is lit between the flashes.
pub const LONG_PULSE_S: f64 = 1e-3;

/// Everything the report states, from one byte stream.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Facts {
    pub bytes: u64,
    /// The board's clock from the first intact frame to the last, seconds.
    pub seconds: f64,
    pub good_frames: u64,
    pub bad_frames: u64,
    pub bad_by_cause: BadByCause,
    pub status_frames: u64,
    /// From the STATUS frames (the first one; `None` without any).
    pub clock_hz: Option<u32>,
    pub sensors: Option<u8>,
    pub version: Option<u8>,
    /// The gateware's count of pulses lost in its queue: at the first and the last STATUS.
    pub dropped_first: Option<u32>,
    pub dropped_last: Option<u32>,
    /// Median board-clock seconds between STATUS frames (2^23 ticks by the wire format).
    pub status_interval: Option<f64>,
    pub channels: Vec<ChannelFacts>,
    pub mode: Mode,
    pub stations: Vec<StationFacts>,
    pub flashes: usize,
    /// Flashes that fit neither base station's timing.
    pub stray_flashes: usize,
    /// The verdict on the gateware's self-test pattern, when a station is the pattern (its OOTX
    /// id): the bring-up step before any sensor is wired reads it here as in `decode`.
    pub self_test: Option<lighthouse_decode::self_test::SelfTestVerdict>,
}

#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct BadByCause {
    pub crc: u64,
    pub cobs: u64,
    pub length: u64,
    pub unknown_type: u64,
    pub truncated: u64,
}

/// One input of the board.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct ChannelFacts {
    pub channel: u8,
    pub pulses: u64,
    /// Pulses of sync-flash length, and sweep hits the decoder made of this channel's pulses.
    pub flashes: u64,
    pub sweeps: u64,
    /// Pulses of [`LONG_PULSE_S`] or more (0xFFFF ticks, the width's ceiling, included).
    pub long_pulses: u64,
    /// Seconds (board clock from time zero) of the first and last rise.
    pub first: Option<f64>,
    pub last: Option<f64>,
}

/// One base station seen.
#[derive(Debug, Clone, Serialize)]
pub struct StationFacts {
    pub slot: Slot,
    /// From its OOTX info block, once a whole one has come.
    pub id: Option<u32>,
    pub fw_version: Option<u16>,
    pub flashes: u64,
    pub ootx_frames: u32,
}

impl Facts {
    /// The facts of `bytes`, a stretch of the stream as received (possibly cut mid-frame).
    pub fn of(bytes: &[u8]) -> Facts {
        let mut f = Facts {
            bytes: bytes.len() as u64,
            ..Facts::default()
        };
        let mut d = EventDecoder::new();
        let mut status_times = Vec::new();
        d.push(bytes, |e| {
            if let Event::Status(s) = e {
                f.clock_hz.get_or_insert(s.clock_hz);
                f.sensors.get_or_insert(s.sensors);
                f.version.get_or_insert(s.version);
                f.dropped_first.get_or_insert(s.dropped);
                f.dropped_last = Some(s.dropped);
                status_times.push(s.now);
            }
        });
        d.finish();
        let stats: DecodeStats = *d.stats();
        f.good_frames = stats.frames;
        f.bad_frames = stats.bad_frames();
        f.status_frames = stats.statuses;
        f.bad_by_cause = BadByCause {
            crc: stats.bad_crc,
            cobs: stats.bad_cobs,
            length: stats.bad_length,
            unknown_type: stats.bad_type,
            truncated: stats.truncated,
        };
        let hz = f.clock_hz.filter(|&c| c > 0).unwrap_or(DE0_NANO_CLOCK_HZ) as f64;
        let mut gaps: Vec<f64> = status_times
            .windows(2)
            .map(|w| w[1].saturating_sub(w[0]) as f64 / hz)
            .collect();
        if !gaps.is_empty() {
            gaps.sort_by(f64::total_cmp);
            f.status_interval = Some(gaps[gaps.len() / 2]);
        }

        let dec = decode_recording(bytes);
        f.seconds = dec.duration;
        f.mode = dec.mode;
        f.flashes = dec.flashes.len();
        f.stray_flashes = dec.stray_flashes;
        let top = dec
            .pulses
            .iter()
            .map(|p| p.channel as usize + 1)
            .max()
            .unwrap_or(0);
        let n = top.max(f.sensors.unwrap_or(0) as usize);
        f.channels = (0..n)
            .map(|c| ChannelFacts {
                channel: c as u8,
                ..ChannelFacts::default()
            })
            .collect();
        let (sync_min, sync_max) = sync_range(dec.clock_hz);
        let long = (LONG_PULSE_S * dec.clock_hz) as u64;
        for p in &dec.pulses {
            let c = &mut f.channels[p.channel as usize];
            let t = (p.rise as f64 - dec.origin as f64) / dec.clock_hz;
            c.pulses += 1;
            let w = p.width as u64;
            if (sync_min..=sync_max).contains(&w) {
                c.flashes += 1;
            }
            if w >= long.min(0xFFFF) {
                c.long_pulses += 1;
            }
            c.first = Some(c.first.map_or(t, |a: f64| a.min(t)));
            c.last = Some(c.last.map_or(t, |a: f64| a.max(t)));
        }
        for h in &dec.hits {
            f.channels[h.channel as usize].sweeps += 1;
        }
        f.stations = dec
            .base_stations
            .iter()
            .filter(|b| b.flashes > 0)
            .map(|b| StationFacts {
                slot: b.slot,
                id: b.info.as_ref().map(|i| i.id),
                fw_version: b.info.as_ref().map(|i| i.fw_version),
                flashes: b.flashes,
                ootx_frames: b.frames,
            })
            .collect();
        f.self_test = lighthouse_decode::self_test::check(&dec);
        f
    }

    /// Channels that see sync flashes: the evidence that light reaches the board at all.
    pub fn lit_channels(&self) -> impl Iterator<Item = &ChannelFacts> {
        self.channels.iter().filter(|c| c.flashes > 0)
    }

    /// Bad frames beyond the first one, which is usually the tail of a frame cut by the start
    /// of the stream.
    pub fn bad_beyond_first(&self) -> u64 {
        self.bad_frames.saturating_sub(1)
    }
}

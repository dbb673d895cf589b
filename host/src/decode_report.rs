//! The machine-readable summary of a decoded recording (`decode --json`), and its CSV of hits.

use lighthouse_decode::Decoded;
use lighthouse_lh1::{Fcal, Slot};
use serde::Serialize;
use std::fmt::Write as _;

/// `decode --json`: the keys of `shared/spec/cli-and-files.md`, then extras.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub bytes: u64,
    pub frames: u64,
    pub bad_frames: u64,
    pub pulses: u64,
    pub dropped: u32,
    pub clock_hz: f64,
    pub duration: f64,
    pub windows: usize,
    pub window_period: f64,
    pub base_stations: Vec<StationSummary>,
    pub bad_frames_by_cause: BadFrames,
    pub pulses_per_channel: Vec<u64>,
    pub flashes: usize,
    pub hits: usize,
    pub rejected_pulses: lighthouse_decode::hits::Rejected,
}

#[derive(Debug, Clone, Serialize)]
pub struct StationSummary {
    pub slot: Slot,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fw_version: Option<u16>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fcal: Option<Fcal>,
    pub ootx_frames: u32,
    pub ootx_bad_frames: u32,
}

#[derive(Debug, Clone, Serialize)]
pub struct BadFrames {
    pub crc: u64,
    pub cobs: u64,
    pub length: u64,
    pub unknown_type: u64,
    pub truncated: u64,
}

impl Summary {
    pub fn of(d: &Decoded) -> Summary {
        let s = &d.stats;
        Summary {
            bytes: s.bytes,
            frames: s.frames,
            bad_frames: s.bad_frames(),
            pulses: s.pulses,
            dropped: d.dropped,
            clock_hz: d.clock_hz,
            duration: d.duration,
            windows: d.windows,
            window_period: d.window_period,
            base_stations: d
                .base_stations
                .iter()
                .map(|b| StationSummary {
                    slot: b.slot,
                    id: b.info.as_ref().map(|i| i.id),
                    fw_version: b.info.as_ref().map(|i| i.fw_version),
                    fcal: b.info.as_ref().map(|i| i.fcal),
                    ootx_frames: b.frames,
                    ootx_bad_frames: b.bad_frames,
                })
                .collect(),
            bad_frames_by_cause: BadFrames {
                crc: s.bad_crc,
                cobs: s.bad_cobs,
                length: s.bad_length,
                unknown_type: s.bad_type,
                truncated: s.truncated,
            },
            pulses_per_channel: d.pulses_per_channel(),
            flashes: d.flashes.len(),
            hits: d.hits.len(),
            rejected_pulses: d.rejected,
        }
    }

    /// The human summary printed by `lighthouse decode`.
    pub fn text(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(t, "bytes          {}", self.bytes);
        let _ = writeln!(t, "duration       {:.3} s", self.duration);
        let _ = writeln!(t, "frames         {} good, {} bad", self.frames, self.bad_frames);
        if self.bad_frames > 0 {
            let b = &self.bad_frames_by_cause;
            let _ = writeln!(
                t,
                "  bad by cause  crc {}, cobs {}, length {}, unknown type {}, truncated {}",
                b.crc, b.cobs, b.length, b.unknown_type, b.truncated
            );
        }
        let _ = writeln!(t, "dropped        {} pulses (gateware queue full)", self.dropped);
        let _ = writeln!(t, "pulses         {}", self.pulses);
        for (ch, n) in self.pulses_per_channel.iter().enumerate() {
            let rate = if self.duration > 0.0 {
                *n as f64 / self.duration
            } else {
                0.0
            };
            let _ = writeln!(t, "  channel {ch:>2}   {n:>8}  ({rate:.1}/s)");
        }
        let _ = writeln!(t, "flashes        {}", self.flashes);
        let _ = writeln!(t, "windows        {}", self.windows);
        let _ = writeln!(
            t,
            "window period  {:.6} ms ({:+.1} ppm from nominal)",
            self.window_period * 1e3,
            (self.window_period / lighthouse_lh1::WINDOW_S - 1.0) * 1e6
        );
        let _ = writeln!(t, "sweep hits     {}", self.hits);
        let r = &self.rejected_pulses;
        if r.too_long + r.outside_window + r.in_flash + r.out_of_view > 0 {
            let _ = writeln!(
                t,
                "  not hits      too long {}, outside a window {}, during a flash {}, out of view {}",
                r.too_long, r.outside_window, r.in_flash, r.out_of_view
            );
        }
        if self.base_stations.is_empty() {
            let _ = writeln!(t, "base stations  none seen");
        }
        for b in &self.base_stations {
            match b.id {
                Some(id) => {
                    let _ = writeln!(
                        t,
                        "base station   slot {}: id {id} (0x{id:08X}), firmware {}, {} OOTX frames",
                        b.slot,
                        b.fw_version.unwrap_or(0),
                        b.ootx_frames
                    );
                }
                None => {
                    let _ = writeln!(t, "base station   slot {}: no complete OOTX frame yet", b.slot);
                }
            }
        }
        t
    }
}

/// `decode --csv`: one row per sweep hit, `time,channel,axis,angle,width`.
pub fn hits_csv(d: &Decoded) -> String {
    let mut s = String::with_capacity(d.hits.len() * 48 + 32);
    s.push_str("time,channel,axis,angle,width\n");
    for h in &d.hits {
        let _ = writeln!(s, "{},{},{},{},{}", h.time, h.channel, h.axis, h.angle, h.width);
    }
    s
}

/// `decode --pulses`: every pulse in stream order, `channel,rise,width`, rise in ticks from
/// time zero (the first intact frame).
pub fn pulses_csv(d: &Decoded) -> String {
    let mut s = String::with_capacity(d.pulses.len() * 20 + 32);
    s.push_str("channel,rise,width\n");
    for p in &d.pulses {
        let _ = writeln!(s, "{},{},{}", p.channel, p.rise as i64 - d.origin as i64, p.width);
    }
    s
}

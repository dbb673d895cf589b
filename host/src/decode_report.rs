//! What `lighthouse decode` reports: the summary (`decode --json` and the terminal text), the
//! CSV of hits and the CSV of pulses.

use lighthouse_decode::{Decoded, Mode, Pairing, SyncSource};
use lighthouse_geometry::consistency::SensorAgreement;
use lighthouse_lh1::{Fcal, Slot};
use serde::Serialize;
use std::fmt::Write as _;

/// `decode --json`: the keys of `shared/spec/cli-and-files.md`, then extras.
#[derive(Debug, Clone, Serialize)]
pub struct DecodeReport {
    pub bytes: u64,
    pub frames: u64,
    pub bad_frames: u64,
    pub pulses: u64,
    pub dropped: u32,
    pub clock_hz: f64,
    pub duration: f64,
    /// Sweep windows, and how many of them had their flash time inferred (a lost flash).
    pub windows: usize,
    pub inferred_windows: usize,
    pub window_period: f64,
    /// One base station or two.
    pub mode: Mode,
    /// Slot 0's flash to slot 1's in a window, seconds (two stations only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slot_offset: Option<f64>,
    pub base_stations: Vec<StationReport>,
    pub bad_frames_by_cause: BadFrames,
    pub pulses_per_channel: Vec<u64>,
    pub flashes: usize,
    /// Flashes that fit neither base station's phase (dropped).
    pub stray_flashes: usize,
    pub hits: usize,
    pub rejected_pulses: lighthouse_decode::hits::Rejected,
    /// With `--frame`: each station's sensors against the others' pose.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensor_agreement: Vec<AgreementReport>,
    /// When the recording is the gateware's self-test pattern: whether it came through.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub self_test: Option<lighthouse_decode::self_test::SelfTestVerdict>,
}

/// One sensor of one station in `decode --frame`: how far its angles stay from the pose of the
/// others (`lighthouse_geometry::consistency`).
#[derive(Debug, Clone, Serialize)]
pub struct AgreementReport {
    pub slot: Slot,
    #[serde(flatten)]
    pub sensor: SensorAgreement,
}

/// One base station of a recording: its OOTX identity and what it contributed.
#[derive(Debug, Clone, Serialize)]
pub struct StationReport {
    pub slot: Slot,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fw_version: Option<u16>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fcal: Option<Fcal>,
    pub ootx_frames: u32,
    pub ootx_bad_frames: u32,
    /// When no OOTX frame came whole and the info block was stacked from partial copies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub info_stacked_from: Option<usize>,
    pub flashes: u64,
    pub lost_flashes: u64,
    /// Windows this station swept, and of those how many had their flash time inferred.
    pub windows: usize,
    pub inferred_windows: usize,
    /// The station's measured window period, seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window_period: Option<f64>,
    pub hits: usize,
    /// θ window + φ window samples (default pairing).
    pub samples: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct BadFrames {
    pub crc: u64,
    pub cobs: u64,
    pub length: u64,
    pub unknown_type: u64,
    pub truncated: u64,
}

impl DecodeReport {
    pub fn of(d: &Decoded) -> DecodeReport {
        let s = &d.stats;
        let samples = lighthouse_decode::samples(&d.hits, Pairing::InterpolateTheta);
        let inferred = |w: &&lighthouse_decode::Window| w.sync == SyncSource::Inferred;
        DecodeReport {
            bytes: s.bytes,
            frames: s.frames,
            bad_frames: s.bad_frames(),
            pulses: s.pulses,
            dropped: d.dropped,
            clock_hz: d.clock_hz,
            duration: d.duration,
            windows: d.windows.len(),
            inferred_windows: d.windows.iter().filter(inferred).count(),
            window_period: d.window_period,
            mode: d.mode,
            slot_offset: (d.mode == Mode::TwoStations).then_some(d.slot_offset),
            base_stations: d
                .base_stations
                .iter()
                .map(|b| {
                    let swept = || d.windows.iter().filter(|w| w.slot == b.slot);
                    StationReport {
                        slot: b.slot,
                        id: b.info.as_ref().map(|i| i.id),
                        fw_version: b.info.as_ref().map(|i| i.fw_version),
                        fcal: b.info.as_ref().map(|i| i.fcal),
                        ootx_frames: b.frames,
                        ootx_bad_frames: b.bad_frames,
                        info_stacked_from: b.stacked_from,
                        flashes: b.flashes,
                        lost_flashes: b.lost_flashes,
                        windows: swept().count(),
                        inferred_windows: swept().filter(inferred).count(),
                        window_period: d.station_periods[b.slot.index()],
                        hits: d.hits.iter().filter(|h| h.slot == b.slot).count(),
                        samples: samples.iter().filter(|x| x.slot == b.slot).count(),
                    }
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
            stray_flashes: d.stray_flashes,
            hits: d.hits.len(),
            rejected_pulses: d.rejected,
            sensor_agreement: Vec::new(),
            self_test: lighthouse_decode::self_test::check(d),
        }
    }

    /// Checks every station's sensors against the others' pose (factory calibration undone).
    pub fn add_sensor_agreement(&mut self, d: &Decoded, frame: &lighthouse_geometry::rig::FrameSpec) {
        let object: Vec<(
            u8,
            lighthouse_geometry::frames::Point<lighthouse_geometry::frames::B>,
        )> = frame.sensors.iter().map(|s| (s.channel, s.position)).collect();
        for b in &d.base_stations {
            let opts = lighthouse_decode::SampleOptions {
                slot: Some(b.slot),
                ..Default::default()
            };
            let st = d.station_samples(&opts, &[]);
            let images = crate::validate::image_samples(&st.samples);
            for a in lighthouse_geometry::consistency::sensor_agreement(&object, &images) {
                self.sensor_agreement.push(AgreementReport {
                    slot: b.slot,
                    sensor: a,
                });
            }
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
        if self.stray_flashes > 0 {
            let _ = writeln!(
                t,
                "  dropped       {} that fit neither base station",
                self.stray_flashes
            );
        }
        let _ = writeln!(
            t,
            "windows        {} ({} with the flash time inferred from the sweeping rotor's own flashes)",
            self.windows, self.inferred_windows
        );
        let _ = writeln!(
            t,
            "window period  {:.6} ms ({:+.1} ppm from nominal)",
            self.window_period * 1e3,
            (self.window_period / lighthouse_lh1::WINDOW_S - 1.0) * 1e6
        );
        let _ = writeln!(t, "sweep hits     {}", self.hits);
        let r = &self.rejected_pulses;
        if r.total() > 0 {
            let _ = writeln!(
                t,
                "  not hits      too long {}, stray sync {}, outside a window {}, during a flash {}, out of view {}, \
                 duplicate {}",
                r.too_long, r.stray_sync, r.outside_window, r.in_flash, r.out_of_view, r.duplicate
            );
        }
        let mode = match self.mode {
            Mode::NoStation => "none seen".to_string(),
            Mode::OneStation => "one (mode A)".to_string(),
            Mode::TwoStations => format!(
                "two, the second flashing {:.1} µs after the first",
                self.slot_offset.unwrap_or(0.0) * 1e6
            ),
        };
        let _ = writeln!(t, "base stations  {mode}");
        for b in &self.base_stations {
            let who = match (b.id, b.info_stacked_from) {
                (Some(id), None) => format!("id {id} (0x{id:08X}), firmware {}", b.fw_version.unwrap_or(0)),
                (Some(id), Some(k)) => format!(
                    "id {id} (0x{id:08X}), firmware {}, its info block stacked from {k} partial OOTX frames",
                    b.fw_version.unwrap_or(0)
                ),
                (None, _) => "no complete OOTX frame yet".to_string(),
            };
            let _ = writeln!(
                t,
                "  slot {}        {who}; {} OOTX frames ({} broken), {} flashes ({} lost), {} windows swept, \
                 {} hits, {} samples",
                b.slot, b.ootx_frames, b.ootx_bad_frames, b.flashes, b.lost_flashes, b.windows, b.hits, b.samples
            );
        }
        if !self.sensor_agreement.is_empty() {
            let flagged: Vec<&AgreementReport> = self
                .sensor_agreement
                .iter()
                .filter(|a| a.sensor.flagged)
                .collect();
            let checked = self.sensor_agreement.len();
            if flagged.is_empty() {
                let _ = writeln!(
                    t,
                    "sensors        all {checked} (sensor, station) pairs agree with the others' pose"
                );
            }
            for a in flagged {
                let _ = writeln!(
                    t,
                    "sensor OFF     channel {} seen from slot {}: its angles stay ({:.0}, {:.0}) µrad from the \
                     others' pose (left out of {} of {} poses): damaged, shadowed or misplaced",
                    a.sensor.channel,
                    a.slot,
                    a.sensor.median_offset[0] * 1e6,
                    a.sensor.median_offset[1] * 1e6,
                    a.sensor.left_out,
                    a.sensor.samples
                );
            }
        }
        if let Some(v) = &self.self_test {
            let _ = writeln!(t, "{}", v.line());
        }
        t
    }
}

/// `decode --csv`: one row per sweep hit, `time,channel,axis,angle,width,station`.
pub fn hits_csv(d: &Decoded) -> String {
    crate::io::hits_csv::to_csv(d.hits.iter().map(|h| crate::io::hits_csv::HitRow {
        time: h.time,
        channel: h.channel,
        axis: h.axis,
        angle: h.angle,
        width: h.width,
        station: h.slot,
    }))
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

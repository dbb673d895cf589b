//! The lines of a libsurvive recording (`.rec`, one record a line, space separated), per
//! device, with each device's 32-bit timecodes unwrapped.
//!
//! The format (documented in `data/real/libsurvive-lh1/README.md`): first field seconds since
//! the start, second the device (or `INFO`, or a base-station index for `LH_POSE`), third the
//! record type. Lines are not in time order (they step back by up to ~5,000 ticks), each device
//! counts its own 48 MHz ticks in 32 bits, and a recording cut off mid-write ends in a partial
//! line. So timecodes are unwrapped per device against the latest one seen (a signed 32-bit
//! step, as the wire format does: a step back stays a step back), and every line that cannot
//! be read is counted by kind rather than stopping the import.

use serde_json::Value;
use std::collections::BTreeMap;

/// One raw light pulse (`C`): the device's raw channel, its 64-bit rise and its length (ticks).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawPulse {
    /// When the host printed it, seconds since the start of the recording.
    pub time: f64,
    pub channel: u8,
    pub rise: u64,
    pub length: u32,
}

/// One of libsurvive's own decoded sweep angles (`A`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepAngle {
    /// Model index (position in `channelMap`), not the raw channel.
    pub sensor: u8,
    /// `acode & 1`: 0 θ, 1 φ.
    pub axis: u8,
    /// The sweep pulse's rise, unwrapped like the device's `C` timecodes.
    pub rise: u64,
    /// Pulse length, seconds.
    pub length: f64,
    /// Radians, libsurvive's convention (nominal 400,000-tick window).
    pub angle: f64,
    /// libsurvive's base-station index.
    pub lh: u8,
}

/// A pose as libsurvive prints it: position, then the unit quaternion (w, x, y, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose7 {
    /// Seconds since the start of the recording.
    pub time: f64,
    pub position: [f64; 3],
    pub quaternion: [f64; 4],
}

/// Everything a recording says about one device.
#[derive(Debug, Clone, Default)]
pub struct Device {
    pub pulses: Vec<RawPulse>,
    pub angles: Vec<SweepAngle>,
    /// The device's `CONFIG` JSON (the last one, if several).
    pub config: Option<Value>,
    /// libsurvive's poses of the device (of its `head` frame) in its world frame.
    pub poses: Vec<Pose7>,
    /// Timecodes that stepped back from the latest one seen (lines out of time order).
    pub steps_back: u64,
    /// Times the unwrapped timecode crossed a multiple of 2^32.
    pub wraps: u64,
    latest: Option<u64>,
}

impl Device {
    /// The 64-bit value of timecode `t`: a signed 32-bit step from the latest timecode seen.
    fn unwrap(&mut self, t: u32) -> u64 {
        let v = match self.latest {
            None => t as u64,
            Some(latest) => {
                let step = t.wrapping_sub(latest as u32) as i32 as i64;
                (latest as i64 + step).max(0) as u64
            }
        };
        match self.latest {
            Some(l) if v < l => self.steps_back += 1,
            Some(l) if v >> 32 > l >> 32 => self.wraps += 1,
            _ => {}
        }
        self.latest = Some(self.latest.map_or(v, |l| l.max(v)));
        v
    }
}

/// What the import counted while reading.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct LineCounts {
    pub lines: u64,
    /// Records read, by type.
    pub records: BTreeMap<String, u64>,
    /// Lines whose type is known but whose fields are missing or not numbers (a line cut short).
    pub malformed: u64,
    /// Lines of a type this importer does not use (`R`, `L`, IMU, `LOG`, …), by type.
    pub ignored: BTreeMap<String, u64>,
    /// Empty lines and lines too short to have a type.
    pub blank: u64,
}

/// A whole recording.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// By device name, in name order.
    pub devices: BTreeMap<String, Device>,
    /// libsurvive's base-station poses (`LH_POSE`), the last of each index.
    pub stations: BTreeMap<u8, Pose7>,
    pub counts: LineCounts,
}

impl Recording {
    /// Reads every line of `text`.
    pub fn parse(text: &str) -> Recording {
        let mut r = Recording::default();
        for line in text.lines() {
            r.line(line);
        }
        r
    }

    /// Reads one line.
    pub fn line(&mut self, line: &str) {
        self.counts.lines += 1;
        let mut f = line.split_ascii_whitespace();
        let (Some(time), Some(device), Some(kind)) = (f.next(), f.next(), f.next()) else {
            self.counts.blank += 1;
            return;
        };
        let read = match kind {
            "C" | "A" | "POSE" | "LH_POSE" | "CONFIG" => self.record(time, device, kind, line, f),
            _ => {
                *self.counts.ignored.entry(kind.to_string()).or_default() += 1;
                return;
            }
        };
        if read.is_some() {
            *self.counts.records.entry(kind.to_string()).or_default() += 1;
        } else {
            self.counts.malformed += 1;
        }
    }

    fn record<'a>(
        &mut self,
        time: &str,
        device: &str,
        kind: &str,
        line: &str,
        mut f: impl Iterator<Item = &'a str>,
    ) -> Option<()> {
        let time: f64 = time.parse().ok().filter(|t: &f64| t.is_finite())?;
        let num = |f: &mut dyn Iterator<Item = &'a str>| -> Option<f64> {
            f.next()?.parse::<f64>().ok().filter(|v| v.is_finite())
        };
        match kind {
            "C" => {
                let channel: u8 = f.next()?.parse().ok()?;
                let timecode: u32 = f.next()?.parse().ok()?;
                let length: u32 = f.next()?.parse().ok()?;
                let d = self.devices.entry(device.to_string()).or_default();
                let rise = d.unwrap(timecode);
                d.pulses.push(RawPulse {
                    time,
                    channel,
                    rise,
                    length,
                });
            }
            "A" => {
                let sensor: u8 = f.next()?.parse().ok()?;
                let acode: u32 = f.next()?.parse().ok()?;
                let timecode: u32 = f.next()?.parse().ok()?;
                let length = num(&mut f)?;
                let angle = num(&mut f)?;
                let lh: u8 = f.next()?.parse().ok()?;
                let d = self.devices.entry(device.to_string()).or_default();
                // Unwrapped against the device's pulses without moving its latest timecode:
                // an `A` line is printed after the pulses it was made of.
                let latest = d.latest;
                let rise = d.unwrap(timecode);
                d.latest = latest.max(Some(rise));
                d.angles.push(SweepAngle {
                    sensor,
                    axis: (acode & 1) as u8,
                    rise,
                    length,
                    angle,
                    lh,
                });
            }
            "POSE" | "LH_POSE" => {
                let mut v = [0.0; 7];
                for x in &mut v {
                    *x = num(&mut f)?;
                }
                let pose = Pose7 {
                    time,
                    position: [v[0], v[1], v[2]],
                    quaternion: [v[3], v[4], v[5], v[6]],
                };
                if kind == "POSE" {
                    self.devices
                        .entry(device.to_string())
                        .or_default()
                        .poses
                        .push(pose);
                } else {
                    self.stations.insert(device.parse().ok()?, pose);
                }
            }
            "CONFIG" => {
                // The JSON is the rest of the line after the type.
                let at = line.find(" CONFIG ")? + " CONFIG ".len();
                let value: Value = serde_json::from_str(line[at..].trim()).ok()?;
                self.devices.entry(device.to_string()).or_default().config = Some(value);
            }
            _ => return None,
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_pulses_angles_poses_and_counts_the_rest() {
        let text = "\
0.1 INFO LOG Recording to 'x.rec'
0.2 T20 C 15 4294967000 3063
0.3 T20 C 12 4294960000 6045
0.4 T20 C 11 200 3560
0.5 T20 A 0 4 300 0.000002 -0.563924 1
0.6 T20 R 1 2 3
0.7 0 LH_POSE -0.0 2.44 1.46 -0.09 -0.09 0.70 0.69
0.8 T20 POSE 1.25 0.20 0.61 -0.35 -0.14 -0.58 -0.71
0.9 T20 CONFIG {\"lighthouse_config\": {\"channelMap\": [1, 2]}}
1.0 T20 C 15 4000
1.1 T20 C x 1 2

";
        let r = Recording::parse(text);
        let d = &r.devices["T20"];
        // The second pulse steps back; the third wraps past 2^32.
        assert_eq!(
            d.pulses.iter().map(|p| p.rise).collect::<Vec<_>>(),
            vec![4294967000, 4294960000, (1 << 32) + 200]
        );
        assert_eq!((d.steps_back, d.wraps), (1, 1));
        assert_eq!(d.angles[0].rise, (1 << 32) + 300);
        assert_eq!((d.angles[0].sensor, d.angles[0].axis, d.angles[0].lh), (0, 0, 1));
        assert_eq!(d.poses.len(), 1);
        assert_eq!(r.stations[&0].position, [-0.0, 2.44, 1.46]);
        assert_eq!(
            d.config.as_ref().unwrap()["lighthouse_config"]["channelMap"][1],
            2
        );
        assert_eq!(r.counts.lines, 12);
        assert_eq!(r.counts.malformed, 2);
        assert_eq!(r.counts.blank, 1);
        assert_eq!(r.counts.ignored["LOG"], 1);
        assert_eq!(r.counts.ignored["R"], 1);
        assert_eq!(r.counts.records["C"], 3);
    }
}

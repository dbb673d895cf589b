//! Recognising the gateware's self-test pattern (`lighthouse_lh1::selftest`) in a decoded
//! recording, and saying whether it came through as generated.
//!
//! A recording is the pattern when a base station's OOTX frame carries the pattern's id. It
//! came through when the link lost nothing (no bad frame but those that the recording's start
//! and end cut, no pulse dropped while recording, no lost flash), the
//! station's info block is the pattern's, and every channel the gateware reports has sweep hits
//! on both axes, each within one clock tick of the pattern's angle. The first and the last
//! window the station swept are not judged: KEY1 pressed or released, or a recording started
//! or stopped, in the middle of a window cuts its pulses.

use crate::Decoded;
use lighthouse_lh1::selftest::{self_test_info, SELF_TEST, SELF_TEST_ID};
use lighthouse_lh1::Axis;

/// What the self-test check found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SelfTestVerdict {
    /// Pulses in the recording.
    pub pulses: u64,
    /// Bad frames in the recording, less those that its start or end cut.
    pub bad_frames: u64,
    /// Channels judged (the gateware's sensor count, or the channels seen).
    pub channels: usize,
    /// Sweep hits compared with the pattern's angles.
    pub hits_checked: usize,
    /// The largest difference from a generated angle, radians.
    pub max_angle_error: f64,
    /// What differs from the pattern, one phrase each; empty when it came through.
    pub problems: Vec<String>,
}

impl SelfTestVerdict {
    pub fn ok(&self) -> bool {
        self.problems.is_empty()
    }

    /// `self-test pattern: OK, N pulses, 0 bad frames, angles as generated`, or `FAIL, …`
    /// with what differs.
    pub fn line(&self) -> String {
        if self.ok() {
            format!(
                "self-test pattern: OK, {} pulses, {} bad frames, angles as generated",
                self.pulses, self.bad_frames
            )
        } else {
            format!("self-test pattern: FAIL, {}", self.problems.join("; "))
        }
    }
}

/// Judged problems per kind at most (a broken channel would otherwise fill the line).
const MAX_REPORTED: usize = 4;

/// The verdict on a recording of the self-test pattern, or `None` when no base station in it
/// sent the pattern's id.
pub fn check(d: &Decoded) -> Option<SelfTestVerdict> {
    let station = d
        .base_stations
        .iter()
        .find(|b| b.info.as_ref().is_some_and(|i| i.id == SELF_TEST_ID))?;
    let mut problems = Vec::new();
    let bad_frames = d.stats.bad_frames() - d.cut_frames;
    if bad_frames > 0 {
        problems.push(format!("{bad_frames} bad frames"));
    }
    let dropped = d.dropped - d.dropped_at_start;
    if dropped > 0 {
        problems.push(format!("{dropped} pulses dropped in the gateware"));
    }
    if d.base_stations.len() > 1 {
        problems.push("flashes of a second base station".to_string());
    }
    if station.info.as_ref() != Some(&self_test_info()) {
        problems.push("its info block differs from the pattern's".to_string());
    }
    if station.bad_frames > 0 {
        problems.push(format!("{} broken OOTX frames", station.bad_frames));
    }
    if station.lost_flashes > 0 {
        problems.push(format!("{} flashes lost", station.lost_flashes));
    }
    let swept: Vec<u64> = d
        .windows
        .iter()
        .filter(|w| w.slot == station.slot)
        .map(|w| w.number)
        .collect();
    let judged = |n: u64| swept.first() != Some(&n) && swept.last() != Some(&n);
    let channels = d
        .sensors
        .map(usize::from)
        .unwrap_or_else(|| d.pulses_per_channel().len());
    // One tick, in angle: the sweep turns π in a window.
    let tick = std::f64::consts::PI / SELF_TEST.window_ticks() as f64;
    let (mut hits_checked, mut max_angle_error) = (0, 0.0f64);
    let mut missing = Vec::new();
    let mut off = Vec::new();
    for c in 0..channels as u8 {
        for axis in [Axis::Theta, Axis::Phi] {
            let want = SELF_TEST.angle(axis, c);
            let errors: Vec<f64> = d
                .hits
                .iter()
                .filter(|h| h.slot == station.slot && h.channel == c && h.axis == axis && judged(h.window))
                .map(|h| h.angle - want)
                .collect();
            hits_checked += errors.len();
            let worst = errors
                .iter()
                .copied()
                .fold(0.0f64, |m, e| if e.abs() > m.abs() { e } else { m });
            max_angle_error = max_angle_error.max(worst.abs());
            if errors.is_empty() {
                missing.push(format!("channel {c} has no {} hits", axis_name(axis)));
            } else if worst.abs() > tick {
                let n = errors.iter().filter(|e| e.abs() > tick).count();
                off.push(format!(
                    "channel {c} {} angle off by {:+.1} µrad ({:+.1} ticks) in {n} of {} windows",
                    axis_name(axis),
                    worst * 1e6,
                    worst / tick,
                    errors.len()
                ));
            }
        }
    }
    for list in [missing, off] {
        let more = list.len().saturating_sub(MAX_REPORTED);
        problems.extend(list.into_iter().take(MAX_REPORTED));
        if more > 0 {
            problems.push(format!("{more} more like it"));
        }
    }
    Some(SelfTestVerdict {
        pulses: d.stats.pulses,
        bad_frames,
        channels,
        hits_checked,
        max_angle_error,
        problems,
    })
}

fn axis_name(axis: Axis) -> &'static str {
    match axis {
        Axis::Theta => "θ",
        Axis::Phi => "φ",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_wire::recording::encode_pulses;
    use lighthouse_wire::Pulse;

    /// The pattern's pulses as the gateware stamps them (rise = the generator cycle the light
    /// starts in), for 370 windows on `channels` channels, minus those `drop` refuses.
    fn recording(channels: u8, drop: impl Fn(&Pulse) -> bool) -> Vec<u8> {
        let until = 370 * SELF_TEST.window_ticks();
        let pulses: Vec<Pulse> = SELF_TEST
            .lights(channels, until)
            .into_iter()
            .map(|l| Pulse {
                channel: l.channel,
                rise: l.start,
                width: (l.end - l.start) as u16,
            })
            .filter(|p| !drop(p))
            .collect();
        encode_pulses(&pulses, 50_000_000, channels)
    }

    #[test]
    fn the_pattern_is_recognised_and_ok() {
        let d = crate::decode_recording(&recording(6, |_| false));
        let v = check(&d).expect("the pattern's id");
        assert!(v.ok(), "{}", v.line());
        assert_eq!(v.channels, 6);
        // One axis per window, the first and the last not judged.
        assert_eq!(v.hits_checked, 6 * (370 - 2));
        assert!(v.max_angle_error < 1e-9, "{}", v.max_angle_error);
        assert_eq!(
            v.line(),
            format!(
                "self-test pattern: OK, {} pulses, 0 bad frames, angles as generated",
                2 * 6 * 370
            )
        );
    }

    #[test]
    fn a_silent_channel_is_named_and_other_recordings_are_not_the_pattern() {
        // Channel 2 never reports a φ sweep (the gateware reports 6 inputs).
        let w = SELF_TEST.window_ticks();
        let d = crate::decode_recording(&recording(6, |p| {
            p.channel == 2 && (p.rise / w) % 2 == 1 && p.width as u32 == SELF_TEST.unit_ticks
        }));
        let v = check(&d).unwrap();
        assert_eq!(v.line(), "self-test pattern: FAIL, channel 2 has no φ hits");
        assert!(check(&crate::decode_recording(&[])).is_none());
    }

    #[test]
    fn frames_cut_by_the_recording_are_no_link_error() {
        let bytes = recording(3, |_| false);
        // Started in the middle of the second frame and stopped in the middle of the last.
        let first = bytes.iter().position(|&b| b == 0).unwrap();
        let second = first + 1 + bytes[first + 1..].iter().position(|&b| b == 0).unwrap();
        let cut = &bytes[second - 4..bytes.len() - 5];
        let d = crate::decode_recording(cut);
        assert_eq!((d.stats.bad_frames(), d.cut_frames), (2, 2));
        let v = check(&d).unwrap();
        assert!(v.ok(), "{}", v.line());
        assert_eq!(v.bad_frames, 0);
        // A frame broken in the middle is the link's.
        let mut broken = cut.to_vec();
        let mut mid = broken.len() / 2;
        while matches!(broken[mid], 0x00 | 0x80) {
            mid += 1;
        }
        broken[mid] ^= 0x80;
        let v = check(&crate::decode_recording(&broken)).unwrap();
        assert!(
            v.line().starts_with("self-test pattern: FAIL, 1 bad frames"),
            "{}",
            v.line()
        );
    }
}

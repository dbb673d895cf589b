//! Sweep pulses → angles.
//!
//! A hit belongs to the latest window opened before it; its time is the pulse centre (rise +
//! width/2) and its angle `π·(t − t_sync)/period − π/2` with the window's measured period.

use super::period::Window;
use super::pulses::Pulses;
use super::Flash;
use lighthouse_lh1::{sweep_angle, FIELD_OF_VIEW, SYNC_MAX_S, SYNC_MIN_S};

/// One sweep hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Window number (see [`Window::number`]).
    pub window: u64,
    pub channel: u8,
    /// 0: θ (horizontal), 1: φ (vertical).
    pub axis: u8,
    /// Base-station slot that swept.
    pub station: u8,
    /// Radians.
    pub angle: f64,
    /// Seconds from time zero to the centre of the hit.
    pub time: f64,
    /// Seconds.
    pub width: f64,
}

/// Pulses that are neither sync pulses nor usable hits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Rejected {
    /// Longer than any sync pulse: sunlight, a stuck input.
    pub too_long: u64,
    /// Before the first window, or more than a period after the last one.
    pub outside_window: u64,
    /// During the sync flash that opens its window.
    pub in_flash: u64,
    /// Angle outside the field of view: reflections or noise.
    pub out_of_view: u64,
}

/// Classifies the non-sync pulses of a recording into hits.
pub fn classify(p: &Pulses, _flashes: &[Flash], windows: &[Window]) -> (Vec<Hit>, Rejected) {
    let hz = p.clock_hz;
    let (min, max) = ((SYNC_MIN_S * hz) as u64, (SYNC_MAX_S * hz).ceil() as u64);
    let mut rejected = Rejected::default();
    let mut hits = Vec::new();
    for q in &p.pulses {
        let w = q.width as u64;
        if w > max {
            rejected.too_long += 1;
            continue;
        }
        if w >= min {
            continue; // a sync pulse
        }
        let rise = q.rise as f64;
        // Latest window whose flash started at or before this rise.
        let k = windows.partition_point(|win| win.rise <= rise);
        if k == 0 {
            rejected.outside_window += 1;
            continue;
        }
        let win = &windows[k - 1];
        let centre = rise + q.width as f64 / 2.0;
        let dt = (centre - win.rise) / hz;
        if dt > win.period {
            rejected.outside_window += 1;
            continue;
        }
        if (rise - win.rise) / hz < win.length {
            rejected.in_flash += 1;
            continue;
        }
        let angle = sweep_angle(dt, win.period);
        if angle.abs() > FIELD_OF_VIEW {
            rejected.out_of_view += 1;
            continue;
        }
        hits.push(Hit {
            window: win.number,
            channel: q.channel,
            axis: win.axis,
            station: win.station,
            angle,
            time: p.seconds(centre),
            width: q.width as f64 / hz,
        });
    }
    hits.sort_by(|a, b| a.time.total_cmp(&b.time).then(a.channel.cmp(&b.channel)));
    (hits, rejected)
}

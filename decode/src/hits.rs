//! Sweep pulses → angles.
//!
//! A hit belongs to the latest window whose sweep started at or before it; its time is the
//! pulse centre (rise + width/2) and its angle `π·(t − t_sync)/period − π/2` with the sweeping
//! station's measured period. Pulses that start inside a flash (late, truncated sync pulses of
//! weakly lit sensors are as short as hits) are part of that flash, not hits. A sensor keeps its
//! longest sweep pulse of a window: a reflection is weaker, hence shorter, than the direct hit.

use crate::flashes::{sync_range, Flash};
use crate::pulses::Pulses;
use crate::windows::Window;
use lighthouse_lh1::{sweep_angle, Axis, Slot, FIELD_OF_VIEW};
use lighthouse_wire::Pulse;

/// One sweep hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Window number (see [`Window::number`]).
    pub window: u64,
    pub channel: u8,
    /// θ (horizontal) or φ (vertical).
    pub axis: Axis,
    /// Base-station slot that swept.
    pub slot: Slot,
    /// Radians.
    pub angle: f64,
    /// Seconds from time zero to the centre of the hit.
    pub time: f64,
    /// Seconds.
    pub width: f64,
}

/// Pulses that are neither part of a flash nor usable hits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Rejected {
    /// Longer than any sync pulse: sunlight, a stuck input.
    pub too_long: u64,
    /// Sync-length but in no flash (a flash that fit no base station's phase).
    pub stray_sync: u64,
    /// Before the first window, or more than a period after the start of its window.
    pub outside_window: u64,
    /// Started inside a flash: a late, truncated sync pulse.
    pub in_flash: u64,
    /// Angle outside the field of view: reflections or noise.
    pub out_of_view: u64,
    /// A second, shorter pulse of the same sensor in the same window (a reflection).
    pub duplicate: u64,
}

impl Rejected {
    /// All rejected pulses.
    pub fn total(&self) -> u64 {
        self.too_long
            + self.stray_sync
            + self.outside_window
            + self.in_flash
            + self.out_of_view
            + self.duplicate
    }
}

/// The hit a sweep pulse makes in `win`: the angle of the pulse's centre within the window's
/// period, or none when the centre falls outside the window or the field of view (counted in
/// `rejected`). One function for the batch and the live decoder, so both read a pulse alike.
pub(crate) fn sweep_hit(
    win: &Window,
    q: &Pulse,
    hz: f64,
    seconds: impl Fn(f64) -> f64,
    rejected: &mut Rejected,
) -> Option<Hit> {
    let centre = q.rise as f64 + q.width as f64 / 2.0;
    let dt = (centre - win.rise) / hz;
    if !(0.0..=win.period).contains(&dt) {
        rejected.outside_window += 1;
        return None;
    }
    let angle = sweep_angle(dt, win.period);
    if angle.abs() > FIELD_OF_VIEW {
        rejected.out_of_view += 1;
        return None;
    }
    Some(Hit {
        window: win.number,
        channel: q.channel,
        axis: win.axis,
        slot: win.slot,
        angle,
        time: seconds(centre),
        width: q.width as f64 / hz,
    })
}

/// Classifies the pulses of a recording that are not sync pulses into hits, in time order.
///
/// Pulses come in stream order, close to time order, so the flash and the window of each are
/// found by moving a cursor rather than by a search, and a sensor's second pulse in a window is
/// recognised by remembering each channel's last hit.
pub fn classify(p: &Pulses, flashes: &[Flash], windows: &[Window]) -> (Vec<Hit>, Rejected) {
    let hz = p.clock_hz;
    let (min, max) = sync_range(hz);
    let mut rejected = Rejected::default();
    let mut hits: Vec<Hit> = Vec::with_capacity(p.pulses.len() / 2);
    // Per channel: the window of its last hit and where that hit is, with its width in ticks.
    let mut last: Vec<Option<(u64, usize, u16)>> = vec![None; 256];
    // `fc`: number of flashes that started at or before the pulse; `wc` the same for windows.
    let (mut fc, mut wc) = (0usize, 0usize);
    for q in &p.pulses {
        let w = q.width as u64;
        if w > max {
            rejected.too_long += 1;
            continue;
        }
        let rise = q.rise as f64;
        fc = seek(fc, flashes.len(), |i| flashes[i].rise <= rise);
        if fc > 0 && q.rise <= flashes[fc - 1].end {
            if w < min {
                rejected.in_flash += 1;
            }
            continue;
        }
        if w >= min {
            rejected.stray_sync += 1;
            continue;
        }
        wc = seek(wc, windows.len(), |i| windows[i].rise <= rise);
        if wc == 0 {
            rejected.outside_window += 1;
            continue;
        }
        let win = &windows[wc - 1];
        let Some(hit) = sweep_hit(win, q, hz, |t| p.seconds(t), &mut rejected) else {
            continue;
        };
        let slot = &mut last[q.channel as usize];
        match slot {
            Some((n, at, width)) if *n == win.number => {
                // The same sensor again in this window: keep the longest (the first of equals).
                rejected.duplicate += 1;
                if q.width > *width {
                    hits[*at] = hit;
                    *width = q.width;
                }
            }
            _ => {
                *slot = Some((win.number, hits.len(), q.width));
                hits.push(hit);
            }
        }
    }
    // Queued at their falls, the hits are in time order but for neighbours.
    crate::order::sort_nearly_sorted_by(&mut hits, |a, b| {
        a.time.total_cmp(&b.time).then(a.channel.cmp(&b.channel)).is_lt()
    });
    (hits, rejected)
}

/// The number of leading items of a sorted list for which `before(i)` holds, starting the
/// search at `from` (the answer for the previous, nearby query).
fn seek(mut from: usize, len: usize, before: impl Fn(usize) -> bool) -> usize {
    while from > 0 && !before(from - 1) {
        from -= 1;
    }
    while from < len && before(from) {
        from += 1;
    }
    from
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::windows::SyncSource;
    use lighthouse_lh1::{sweep_time, SyncCode};
    use lighthouse_wire::Pulse;

    const HZ: f64 = 48e6;

    #[test]
    fn angles_from_the_centre_flash_members_skipped_longest_kept() {
        let period = 400_000.0 / HZ;
        let flash = Flash {
            rise: 1000.0,
            t0: 1000.0 / HZ,
            end: 5000,
            length: 4000.0 / HZ,
            code: SyncCode::default(),
            sensors: 2,
            agreeing: 1,
            slot: Slot::Second,
        };
        let win = Window {
            number: 7,
            slot: Slot::Second,
            axis: Axis::Phi,
            rise: 1000.0,
            t0: 1000.0 / HZ,
            period,
            sync: SyncSource::Flash,
            flash: Some(0),
        };
        let at = |angle: f64| 1000 + (sweep_time(angle, period) * HZ) as u64;
        let pulses = vec![
            Pulse {
                channel: 0,
                rise: 1000,
                width: 4000,
            },
            // A late, truncated sync pulse, as short as a hit.
            Pulse {
                channel: 1,
                rise: 4800,
                width: 200,
            },
            Pulse {
                channel: 2,
                rise: at(0.1),
                width: 300,
            },
            // A weaker reflection of channel 2 later in the window.
            Pulse {
                channel: 2,
                rise: at(0.5),
                width: 120,
            },
            Pulse {
                channel: 3,
                rise: at(1.2),
                width: 100,
            },
            Pulse {
                channel: 4,
                rise: 1000 + 410_000,
                width: 100,
            },
            Pulse {
                channel: 5,
                rise: at(0.0),
                width: 5000,
            },
        ];
        let p = Pulses {
            pulses,
            clock_hz: HZ,
            first_stamp: Some(0),
            ..Default::default()
        };
        let (hits, r) = classify(&p, &[flash], &[win]);
        assert_eq!(hits.len(), 1);
        let h = hits[0];
        assert_eq!(
            (h.window, h.channel, h.axis, h.slot),
            (7, 2, Axis::Phi, Slot::Second)
        );
        let centre = (at(0.1) as f64 + 150.0 - 1000.0) / HZ;
        assert!((h.angle - sweep_angle(centre, period)).abs() < 1e-15);
        assert_eq!(
            r,
            Rejected {
                too_long: 0,
                stray_sync: 1,
                outside_window: 1,
                in_flash: 1,
                out_of_view: 1,
                duplicate: 1,
            }
        );
    }
}

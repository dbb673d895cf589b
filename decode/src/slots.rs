//! Which base station each flash came from: one station (mode A) or two, detected from the
//! light alone.
//!
//! With two base stations every window holds two flashes, the first station's and the
//! second's about 20,000 ticks at 48 MHz (417 µs) later (p1–p99 19,600–20,430 on real data):
//! the first is slot 0, the second slot 1 (`shared/spec/lighthouse-v1.md`, "Two base
//! stations"). Real recordings lose flashes, so a flash without a partner is placed by its phase
//! in the window: how far it lies from the nearest paired flash of each slot, modulo the window
//! period. A flash that fits neither slot (a reflection, a stray sync-length pulse) is dropped.

use crate::flashes::{median_in_place, Flash};
use lighthouse_lh1::{Slot, WINDOW_S};

/// The two flashes of a window are at least this far apart …
pub(crate) const PAIR_MIN_S: f64 = 200e-6;
/// … and at most this far.
pub(crate) const PAIR_MAX_S: f64 = 1.5e-3;
/// A session is a two-station one when at least this share of its flashes are pairs (a
/// one-station session has none; a reflection now and then makes a few).
const TWO_STATION_SHARE: f64 = 0.05;
/// A lone flash must be this close to a slot's phase (seconds; the flash time jitters by µs).
pub(crate) const PHASE_TOLERANCE_S: f64 = 50e-6;

/// How many base stations a session has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// No flash at all.
    #[default]
    NoStation,
    /// One base station (mode A): one flash a window, every one sweeping.
    OneStation,
    /// Two base stations (A/B, or B and C): two flashes a window, the stations sweeping in turn.
    TwoStations,
}

impl Mode {
    /// Windows from one θ sweep of a station to its next: A-axis0, A-axis1 with one station;
    /// A-axis0, A-axis1, B-axis0, B-axis1 with two.
    pub fn cycle(self) -> u64 {
        match self {
            Mode::TwoStations => 4,
            _ => 2,
        }
    }
}

/// What slot assignment found.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Layout {
    pub mode: Mode,
    /// Median time from slot 0's flash to slot 1's in a window, ticks (0 with one station).
    pub offset: f64,
    /// Flashes dropped because they fit neither slot.
    pub stray: usize,
}

/// Sets every flash's slot, drops the flashes that fit no slot, and says what it found.
/// `hz` is the tick rate.
pub fn assign(flashes: &mut Vec<Flash>, hz: f64) -> Layout {
    if flashes.is_empty() {
        return Layout::default();
    }
    let (lo, hi) = (PAIR_MIN_S * hz, PAIR_MAX_S * hz);
    let paired = |a: &Flash, b: &Flash| (lo..=hi).contains(&(b.rise - a.rise));
    // Pairs, taken greedily in time order: a flash is a partner at most once.
    let mut pair_of: Vec<Option<Slot>> = vec![None; flashes.len()];
    let mut gaps = Vec::new();
    let mut i = 0;
    while i + 1 < flashes.len() {
        if paired(&flashes[i], &flashes[i + 1]) {
            pair_of[i] = Some(Slot::First);
            pair_of[i + 1] = Some(Slot::Second);
            gaps.push(flashes[i + 1].rise - flashes[i].rise);
            i += 2;
        } else {
            i += 1;
        }
    }
    let pairs = gaps.len();
    let window = WINDOW_S * hz;
    let tol = PHASE_TOLERANCE_S * hz;
    let phase = |d: f64| (d - (d / window).round() * window).abs();
    if (pairs as f64) < TWO_STATION_SHARE * flashes.len() as f64 || pairs < 2 {
        // One station: a flash that fits the phase of neither neighbour is not a flash of it
        // (a pulse damaged on the link that passed for a sync pulse, a reflection).
        let keep: Vec<bool> = (0..flashes.len())
            .map(|k| {
                let near = [k.checked_sub(1), (k + 1 < flashes.len()).then_some(k + 1)];
                let mut any = false;
                let fits = near.into_iter().flatten().any(|j| {
                    any = true;
                    phase(flashes[k].rise - flashes[j].rise) <= tol
                });
                fits || !any
            })
            .collect();
        let stray = keep.iter().filter(|&&k| !k).count();
        let mut k = 0;
        flashes.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        for f in flashes.iter_mut() {
            f.slot = Slot::First;
        }
        return Layout {
            mode: Mode::OneStation,
            offset: 0.0,
            stray,
        };
    }
    let offset = median_in_place(&mut gaps);
    // Rise of each flash as if it were slot 0's (slot 1's shifted back by the offset); a lone
    // flash takes the slot whose phase fits it against its nearest paired neighbour.
    let anchors: Vec<(usize, f64)> = (0..flashes.len())
        .filter_map(|k| {
            pair_of[k].map(|s| (k, flashes[k].rise - if s == Slot::Second { offset } else { 0.0 }))
        })
        .collect();
    let mut keep = vec![true; flashes.len()];
    for k in 0..flashes.len() {
        if let Some(s) = pair_of[k] {
            flashes[k].slot = s;
            continue;
        }
        let a = anchors.partition_point(|&(j, _)| j < k);
        let near = [a.checked_sub(1), (a < anchors.len()).then_some(a)]
            .into_iter()
            .flatten()
            .map(|n| anchors[n].1)
            .min_by(|x, y| {
                (x - flashes[k].rise)
                    .abs()
                    .total_cmp(&(y - flashes[k].rise).abs())
            });
        let Some(anchor) = near else {
            keep[k] = false;
            continue;
        };
        let (p0, p1) = (
            phase(flashes[k].rise - anchor),
            phase(flashes[k].rise - offset - anchor),
        );
        if p0.min(p1) > tol {
            keep[k] = false;
        } else {
            flashes[k].slot = if p0 <= p1 { Slot::First } else { Slot::Second };
        }
    }
    let stray = keep.iter().filter(|&&k| !k).count();
    let mut k = 0;
    flashes.retain(|_| {
        k += 1;
        keep[k - 1]
    });
    Layout {
        mode: Mode::TwoStations,
        offset,
        stray,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_lh1::SyncCode;

    const HZ: f64 = 48e6;

    fn flash(rise: f64) -> Flash {
        Flash {
            rise,
            t0: rise / HZ,
            end: rise as u64 + 3000,
            length: 62.5e-6,
            code: SyncCode::default(),
            sensors: 1,
            agreeing: 1,
            slot: Slot::First,
        }
    }

    #[test]
    fn one_station_has_every_flash_in_slot_zero_and_drops_strays() {
        let mut f: Vec<Flash> = (0..100).map(|k| flash(k as f64 * 400_000.0)).collect();
        // A damaged pulse that passed for a sync pulse, mid-window.
        f.insert(51, flash(50.5 * 400_000.0));
        let l = assign(&mut f, HZ);
        assert_eq!((l.mode, l.stray), (Mode::OneStation, 1));
        assert!(f.iter().all(|x| x.slot == Slot::First));
        assert_eq!(f.len(), 100);
        assert!(f.iter().all(|x| (x.rise / 400_000.0).fract() == 0.0));
    }

    #[test]
    fn lone_flashes_of_two_stations_are_placed_by_their_phase() {
        // Two stations, 20,000 ticks apart; slot 0 lost in window 10, slot 1 in window 20, a
        // stray flash in window 30.
        let w = 400_004.0;
        let mut f = Vec::new();
        for k in 0..60 {
            let t = k as f64 * w;
            if k != 10 {
                f.push(flash(t));
            }
            if k != 20 {
                f.push(flash(t + 20_010.0));
            }
            if k == 30 {
                f.push(flash(t + 150_000.0));
            }
        }
        let l = assign(&mut f, HZ);
        assert_eq!(l.mode, Mode::TwoStations);
        assert_eq!(l.offset, 20_010.0);
        assert_eq!(l.stray, 1);
        assert_eq!(f.len(), 118);
        for x in &f {
            let phase = x.rise - (x.rise / w).floor() * w;
            let want = if phase < 10_000.0 {
                Slot::First
            } else {
                Slot::Second
            };
            assert_eq!(x.slot, want, "flash at {}", x.rise);
        }
    }
}

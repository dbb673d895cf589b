//! Sync pulses of all sensors → flashes with a decided code.
//!
//! Every sensor in view sees a flash at nearly the same instant; its time is the median rise
//! and its code the majority of the sensors' nearest codes. Near the base station the pulses
//! stretch by a few µs, so each channel's stretch (how much longer than nominal its recent
//! sync pulses were) is tracked and taken off before rounding.

use super::pulses::Pulses;
use lighthouse_lh1::{SyncCode, SYNC_MAX_S, SYNC_MIN_S};

/// Sync pulses whose rises are this close belong to one flash (flashes of two base stations
/// are ~400 µs apart; one flash reaches all sensors within well under a µs).
pub const GROUP_TOLERANCE_S: f64 = 30e-6;
/// Two flashes closer than this are the two base stations of one window.
pub const SECOND_STATION_S: f64 = 1.5e-3;
/// Sync pulses per channel over which the stretch is tracked.
const STRETCH_HISTORY: usize = 32;

/// One sync flash.
#[derive(Debug, Clone, PartialEq)]
pub struct Flash {
    /// Median rise, ticks (may be a half tick).
    pub rise: f64,
    /// Median rise, seconds from time zero.
    pub t0: f64,
    /// Median pulse length, seconds.
    pub length: f64,
    /// The decided code.
    pub code: SyncCode,
    /// How many sensors saw it, and how many of them agreed with the code.
    pub sensors: u8,
    pub agreeing: u8,
    /// Base-station slot: 0 for the first flash of a window, 1 for a second one ~400 µs later.
    pub station: u8,
}

/// Groups the sync pulses of a recording into flashes, in time order.
pub fn group(p: &Pulses) -> Vec<Flash> {
    let hz = p.clock_hz;
    let (min, max) = ((SYNC_MIN_S * hz) as u64, (SYNC_MAX_S * hz).ceil() as u64);
    let mut sync: Vec<(u64, u8, u16)> = p
        .pulses
        .iter()
        .filter(|q| (min..=max).contains(&(q.width as u64)))
        .map(|q| (q.rise, q.channel, q.width))
        .collect();
    sync.sort_by_key(|s| (s.0, s.1));
    let tol = (GROUP_TOLERANCE_S * hz) as u64;
    let mut stretch = Stretch::default();
    let mut scratch = Scratch::default();
    let mut flashes: Vec<Flash> = Vec::new();
    let mut i = 0;
    while i < sync.len() {
        let start = sync[i].0;
        let mut j = i + 1;
        while j < sync.len() && sync[j].0 - start <= tol {
            j += 1;
        }
        let mut f = decide(&sync[i..j], hz, &mut stretch, &mut scratch);
        f.t0 = p.seconds(f.rise);
        if let Some(prev) = flashes.last() {
            if f.t0 - prev.t0 < SECOND_STATION_S {
                f.station = prev.station.saturating_add(1);
            }
        }
        flashes.push(f);
        i = j;
    }
    flashes
}

/// Buffers [`decide`] reuses from flash to flash: a recording has ~120 flashes a second, and
/// allocating three vectors per flash cost more than deciding it.
#[derive(Default)]
struct Scratch {
    lengths: Vec<f64>,
    corrected: Vec<f64>,
    rises: Vec<f64>,
}

/// Decides one flash from its sensors' pulses and updates the stretch estimates.
fn decide(group: &[(u64, u8, u16)], hz: f64, stretch: &mut Stretch, buf: &mut Scratch) -> Flash {
    let mut votes = [0u8; 8];
    buf.lengths.clear();
    buf.corrected.clear();
    buf.rises.clear();
    for &(rise, ch, w) in group {
        let len = w as f64 / hz;
        buf.lengths.push(len);
        let corrected = len - stretch.of(ch);
        buf.corrected.push(corrected);
        buf.rises.push(rise as f64);
        let (code, _) = SyncCode::nearest(corrected);
        votes[code.index() as usize] += 1;
    }
    // Majority; a tie goes to the code nearest the median stretch-corrected length.
    let best = *votes.iter().max().unwrap_or(&0);
    let (median_code, _) = SyncCode::nearest(median_in_place(&mut buf.corrected));
    let index = if votes[median_code.index() as usize] == best {
        median_code.index()
    } else {
        votes.iter().position(|&v| v == best).unwrap_or(0) as u8
    };
    let code = SyncCode::from_index(index);
    for &(_, ch, w) in group {
        stretch.record(ch, w as f64 / hz - code.nominal_length_s());
    }
    Flash {
        rise: median_in_place(&mut buf.rises),
        t0: 0.0,
        length: median_in_place(&mut buf.lengths),
        code,
        sensors: group.len().min(255) as u8,
        agreeing: best,
        station: 0,
    }
}

/// Median of a non-empty slice (mean of the middle two for an even count); 0 for empty.
pub fn median(v: &[f64]) -> f64 {
    median_in_place(&mut v.to_vec())
}

/// [`median`] without the copy: sorts `v`.
pub fn median_in_place(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    median_of_sorted(v)
}

/// [`median`] of values already sorted by `total_cmp`.
fn median_of_sorted(s: &[f64]) -> f64 {
    let n = s.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Per-channel running median of (measured − nominal) sync length.
///
/// Each channel keeps its last [`STRETCH_HISTORY`] residuals in arrival order and the same
/// values sorted, updated by one removal and one insertion per pulse, so the median costs no
/// sort (re-sorting the history for every sync pulse was a fifth of the decoding time).
#[derive(Default)]
struct Stretch {
    history: Vec<std::collections::VecDeque<f64>>,
    sorted: Vec<Vec<f64>>,
    current: Vec<f64>,
}

impl Stretch {
    fn of(&self, ch: u8) -> f64 {
        self.current.get(ch as usize).copied().unwrap_or(0.0)
    }

    fn record(&mut self, ch: u8, residual: f64) {
        let c = ch as usize;
        if self.history.len() <= c {
            self.history.resize_with(c + 1, Default::default);
            self.sorted.resize_with(c + 1, Default::default);
            self.current.resize(c + 1, 0.0);
        }
        let (h, s) = (&mut self.history[c], &mut self.sorted[c]);
        if h.len() == STRETCH_HISTORY {
            if let Some(old) = h.pop_front() {
                // The value is in `s`: find one copy of it (total_cmp equality is bit equality).
                let k = s.partition_point(|x| x.total_cmp(&old).is_lt());
                s.remove(k);
            }
        }
        h.push_back(residual);
        let k = s.partition_point(|x| x.total_cmp(&residual).is_lt());
        s.insert(k, residual);
        self.current[c] = median_of_sorted(s);
    }
}

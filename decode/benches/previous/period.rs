//! The window period, measured from the flashes.
//!
//! The gateware's crystal is not the base station's: 50 ppm of mismatch is 80 µrad at the edge
//! of the field of view. The base station's rotors are locked to its own crystal, so the true
//! period in gateware ticks is constant up to slow drift; it is measured as a running robust
//! mean (median, then the mean of the spacings close to it) of sync-to-sync spacings of the same
//! base station over ~1 s around each window. Averaging, rather than a plain median, takes the
//! 20 ns tick quantisation out of the estimate.

use super::flashes::{median, Flash};
use lighthouse_lh1::WINDOW_S;

/// Half-width, in spacings, of the running window (±60 spacings ≈ 1 s).
const HALF_SPAN: usize = 60;
/// Spacings farther than this from the nominal period (relative) are not a window apart.
const MAX_OFFSET: f64 = 0.01;
/// Spacings farther than this from the running median are outliers.
const INLIER_S: f64 = 0.5e-6;

/// A sweep window: opened by a flash of the base station that sweeps in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Index of the opening flash in the flash list.
    pub flash: usize,
    /// Start (median rise of the flash), ticks and seconds.
    pub rise: f64,
    pub t0: f64,
    /// Pulse length of the opening flash, seconds.
    pub length: f64,
    /// Which rotor sweeps: 0 (θ) or 1 (φ).
    pub axis: u8,
    /// Base-station slot of the opening flash.
    pub station: u8,
    /// Local window period, seconds.
    pub period: f64,
    /// Window number counted from the first window, in periods (gaps from missed flashes kept).
    pub number: u64,
}

/// The sweep windows of a recording with their local period.
pub fn measure(flashes: &[Flash]) -> Vec<Window> {
    let sweeping: Vec<usize> = (0..flashes.len()).filter(|&i| !flashes[i].code.skip).collect();
    // Spacing samples between successive flashes of the same slot, per period (missed flashes
    // leave gaps of 2 or 3 periods, still usable).
    let mut spacings: Vec<(usize, f64)> = Vec::new(); // (flash index, spacing per period)
    let mut last_of_slot: Vec<Option<usize>> = Vec::new();
    for (i, f) in flashes.iter().enumerate() {
        let s = f.station as usize;
        if last_of_slot.len() <= s {
            last_of_slot.resize(s + 1, None);
        }
        if let Some(j) = last_of_slot[s] {
            let d = f.t0 - flashes[j].t0;
            let k = (d / WINDOW_S).round();
            if (1.0..=3.0).contains(&k) && ((d / k) / WINDOW_S - 1.0).abs() < MAX_OFFSET {
                spacings.push((i, d / k));
            }
        }
        last_of_slot[s] = Some(i);
    }
    let mut out = Vec::with_capacity(sweeping.len());
    let first_t0 = sweeping.first().map(|&i| flashes[i].t0).unwrap_or(0.0);
    let mut cursor = 0;
    let mut running = SortedWindow::default();
    for &i in &sweeping {
        while cursor < spacings.len() && spacings[cursor].0 < i {
            cursor += 1;
        }
        let lo = cursor.saturating_sub(HALF_SPAN);
        let hi = (cursor + HALF_SPAN).min(spacings.len());
        running.slide(&spacings, lo, hi);
        let period = running.robust_mean(&spacings[lo..hi]).unwrap_or(WINDOW_S);
        let f = &flashes[i];
        out.push(Window {
            flash: i,
            rise: f.rise,
            t0: f.t0,
            length: f.length,
            axis: f.code.axis as u8,
            station: f.station,
            period,
            number: ((f.t0 - first_t0) / period).round().max(0.0) as u64,
        });
    }
    out
}

/// Median of the windows' local periods (the figure reported for a recording).
pub fn overall(windows: &[Window]) -> f64 {
    if windows.is_empty() {
        return WINDOW_S;
    }
    median(&windows.iter().map(|w| w.period).collect::<Vec<_>>())
}

/// The spacings `[lo, hi)` of the running window, kept sorted as the window slides. Both
/// bounds only grow, so each spacing is inserted and removed once: the median needs no sort per
/// window (sorting ~120 spacings for each of ~120 windows a second was a tenth of the decoding).
#[derive(Default)]
struct SortedWindow {
    sorted: Vec<f64>,
    lo: usize,
    hi: usize,
}

impl SortedWindow {
    fn slide(&mut self, spacings: &[(usize, f64)], lo: usize, hi: usize) {
        if lo >= self.hi {
            self.sorted.clear();
            self.lo = lo;
            self.hi = lo;
        }
        for s in &spacings[self.lo..lo] {
            // Present by construction; total_cmp equality is bit equality.
            let k = self.sorted.partition_point(|x| x.total_cmp(&s.1).is_lt());
            self.sorted.remove(k);
        }
        for s in &spacings[self.hi.max(lo)..hi] {
            let k = self.sorted.partition_point(|x| x.total_cmp(&s.1).is_lt());
            self.sorted.insert(k, s.1);
        }
        self.lo = lo;
        self.hi = self.hi.max(hi);
    }

    /// Median of the window, then the mean of the spacings within [`INLIER_S`] of it, summed
    /// in time order (`window` is the same spacings unsorted) so the result does not depend on
    /// how the median was found.
    fn robust_mean(&self, window: &[(usize, f64)]) -> Option<f64> {
        let n = self.sorted.len();
        if n == 0 {
            return None;
        }
        let m = if n % 2 == 1 {
            self.sorted[n / 2]
        } else {
            0.5 * (self.sorted[n / 2 - 1] + self.sorted[n / 2])
        };
        let (sum, k) = window
            .iter()
            .map(|s| s.1)
            .filter(|x| (x - m).abs() <= INLIER_S)
            .fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
        Some(if k > 0 { sum / k as f64 } else { m })
    }
}

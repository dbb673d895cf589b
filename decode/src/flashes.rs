//! Sync pulses of all sensors → flashes, each with its code and its time.
//!
//! Every sensor in view sees a base station's flash, but not at the same instant: on real
//! sensors the rises of one flash spread by up to ~3,000 ticks at 48 MHz (62 µs; a weakly lit
//! sensor triggers late) while their falls agree within ~80 ticks
//! (`shared/spec/lighthouse-v1.md`, "Sync pulses"). So pulses are grouped by **overlap** — a
//! pulse that starts before the flash's latest fall belongs to it — not by a fixed window of
//! rises; the flash's time is its **earliest** rise (the convention libsurvive's angles and the
//! factory calibration's phase are defined in), and its code that of its **longest** pulse (a
//! late-triggered pulse is short and rounds to a wrong code: on real data 7–23 % of single
//! pulses do, so a majority of the sensors fails when only a few still catch the flash).
//!
//! Near the base station pulses stretch by a few µs, so the stretch of the channel that gave the
//! longest pulse (the running median of how much longer than nominal its recent sync pulses
//! were) is taken off before rounding to the nearest code.
//!
//! Any pulse that starts inside a flash's span is part of it (a late, truncated sync pulse can be
//! as short as a sweep hit), so [`Flash::end`] is also what tells the hit classifier to skip it.

use crate::pulses::Pulses;
use lighthouse_lh1::{Slot, SyncCode, SYNC_MAX_S, SYNC_MIN_S};

/// Sync pulses per channel over which the stretch is tracked.
const STRETCH_HISTORY: usize = 32;
/// The falls of one flash's pulses agree within ~80 ticks at 48 MHz on real sensors (1.7 µs);
/// a pulse ending farther from the flash's median fall than this was damaged on the link.
pub const FALL_TOLERANCE_S: f64 = 4e-6;

/// One sync flash.
#[derive(Debug, Clone, PartialEq)]
pub struct Flash {
    /// Earliest rise, ticks: the flash time `t_sync` (an integer, held as f64 like every tick
    /// time that may also be inferred).
    pub rise: f64,
    /// The same in seconds from time zero.
    pub t0: f64,
    /// Latest fall, ticks: pulses starting at or before it belong to the flash.
    pub end: u64,
    /// Length of the longest pulse, seconds (the one the code was read from).
    pub length: f64,
    /// The decided code.
    pub code: SyncCode,
    /// Sync-length pulses in the flash (one per sensor that caught it), and how many of them
    /// round to the flash's code on their own.
    pub sensors: u8,
    pub agreeing: u8,
    /// Base-station slot (set by [`crate::slots`]): the first flash of a window, or the one
    /// ~20,000 ticks (417 µs) after it.
    pub slot: Slot,
}

/// Groups the sync pulses of a recording into flashes, in time order. Slots are all
/// [`Slot::First`] here; [`crate::slots::assign`] decides them.
pub fn group(p: &Pulses) -> Vec<Flash> {
    let hz = p.clock_hz;
    let (min, max) = sync_range(hz);
    let mut sync: Vec<(u64, u8, u16)> = p
        .pulses
        .iter()
        .filter(|q| (min..=max).contains(&(q.width as u64)))
        .map(|q| (q.rise, q.channel, q.width))
        .collect();
    // The gateware queues a pulse at its fall, so sync pulses come in order of fall: sorted by
    // rise but for the few of one flash.
    crate::order::sort_nearly_sorted_by(&mut sync, |a, b| (a.0, a.1) < (b.0, b.1));
    let mut stretch = Stretch::default();
    let mut flashes: Vec<Flash> = Vec::with_capacity(sync.len() / 4 + 1);
    let mut i = 0;
    while i < sync.len() {
        let mut end = sync[i].0 + sync[i].2 as u64;
        let mut j = i + 1;
        while j < sync.len() && sync[j].0 <= end {
            end = end.max(sync[j].0 + sync[j].2 as u64);
            j += 1;
        }
        let mut f = decide(&sync[i..j], hz, &mut stretch);
        f.end = end;
        f.t0 = p.seconds(f.rise);
        flashes.push(f);
        i = j;
    }
    flashes
}

/// Pulse lengths, in ticks of `hz`, that can be sync pulses.
pub fn sync_range(hz: f64) -> (u64, u64) {
    ((SYNC_MIN_S * hz) as u64, (SYNC_MAX_S * hz).ceil() as u64)
}

/// Decides one flash from its pulses (sorted by rise) and updates the stretch estimates.
///
/// The code and time come from the pulses whose fall agrees with the flash's (its median fall,
/// within [`FALL_TOLERANCE_S`]): every real sensor's pulse ends with the flash, so a pulse that
/// does not is one damaged on the link (a width or rise changed and not caught by the CRC), and
/// the longest pulse or the earliest rise of a flash must not be taken from it.
pub(crate) fn decide(group: &[(u64, u8, u16)], hz: f64, stretch: &mut Stretch) -> Flash {
    let fall = |g: &(u64, u8, u16)| g.0 + g.2 as u64;
    // The median fall, on the stack for the usual flash of up to 32 sensors.
    let median_fall = if group.len() <= 32 {
        let mut buf = [0u64; 32];
        for (b, g) in buf.iter_mut().zip(group) {
            *b = fall(g);
        }
        let v = &mut buf[..group.len()];
        let k = v.len() / 2;
        *v.select_nth_unstable(k).1
    } else {
        let mut v: Vec<u64> = group.iter().map(fall).collect();
        let k = v.len() / 2;
        *v.select_nth_unstable(k).1
    };
    let tol = (FALL_TOLERANCE_S * hz) as u64;
    let agrees = |g: &&(u64, u8, u16)| fall(g).abs_diff(median_fall) <= tol;
    // The longest agreeing pulse; the first of equals (the earliest rise).
    let &(_, ch, w) = group
        .iter()
        .filter(agrees)
        .reduce(|a, b| if b.2 > a.2 { b } else { a })
        .expect("the median pulse agrees with itself");
    let rise = group.iter().find(agrees).map_or(group[0].0, |g| g.0);
    let length = w as f64 / hz;
    let (code, _) = SyncCode::nearest(length - stretch.of(ch));
    // Only the deciding pulse says how much its channel stretches: a sensor that is usually
    // late makes pulses short by less than half a code step often enough to pull its estimate
    // down, and then misreads the flash the one time it is the best lit.
    stretch.record(ch, length - code.nominal_length_s());
    let agreeing = group
        .iter()
        .filter(|&&(_, c, w)| SyncCode::nearest(w as f64 / hz - stretch.of(c)).0 == code)
        .count()
        .min(255) as u8;
    Flash {
        rise: rise as f64,
        t0: 0.0,
        end: 0,
        length,
        code,
        sensors: group.len().min(255) as u8,
        agreeing,
        slot: Slot::First,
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

/// [`median`] without the copy and without a sort: `v` is left reordered. The same value as
/// [`median_in_place`], in linear time.
pub(crate) fn median_by_selection(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    let (below, &mut mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        mid
    } else {
        // The lower middle value is the largest of those before the upper one.
        let lower = below.iter().copied().max_by(f64::total_cmp).unwrap_or(mid);
        0.5 * (lower + mid)
    }
}

/// [`median`] of values already sorted by `total_cmp`.
pub(crate) fn median_of_sorted(s: &[f64]) -> f64 {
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
/// sort.
#[derive(Default)]
pub(crate) struct Stretch {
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

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_wire::Pulse;

    const HZ: f64 = 48e6;

    fn pulses_of(list: &[(u8, u64, u16)]) -> Pulses {
        Pulses {
            pulses: list
                .iter()
                .map(|&(channel, rise, width)| Pulse { channel, rise, width })
                .collect(),
            clock_hz: HZ,
            first_stamp: Some(0),
            ..Default::default()
        }
    }

    proptest::proptest! {
        #[test]
        fn the_selected_median_is_the_sorted_one(v in proptest::collection::vec(-1e3f64..1e3, 0..60)) {
            let by_sort = median(&v);
            let by_selection = median_by_selection(&mut v.clone());
            proptest::prop_assert_eq!(by_sort.to_bits(), by_selection.to_bits());
        }
    }

    fn ticks(code: u8, stretch_us: f64) -> u16 {
        ((SyncCode::from_index(code).nominal_length_s() + stretch_us * 1e-6) * HZ).round() as u16
    }

    #[test]
    fn late_weak_sensors_join_by_overlap_and_the_longest_pulse_decides() {
        // A code-5 flash: the strong sensor rises first; weak ones rise up to 3,000 ticks late
        // and fall with it, so their pulses are shorter and round to lower codes (a majority of
        // them says code 1). One late pulse is as short as a sweep hit.
        let long = ticks(5, 1.0) as u64;
        let fall = 10_000 + long;
        let p = pulses_of(&[
            (0, 10_000, long as u16),
            (1, 11_900, (fall - 11_900 + 20) as u16),
            (2, 12_000, (fall - 12_000) as u16),
            (3, 12_050, (fall - 12_050 - 30) as u16),
            (4, fall - 300, 300),
            (0, 410_000, ticks(2, 0.0)),
        ]);
        let f = group(&p);
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].code, SyncCode::from_index(5));
        assert_eq!(f[0].rise, 10_000.0);
        assert_eq!(f[0].end, fall + 20);
        assert_eq!((f[0].sensors, f[0].agreeing), (4, 1));
        assert!((f[0].length - long as f64 / HZ).abs() < 1e-12);
        assert_eq!(f[1].code, SyncCode::from_index(2));
    }

    #[test]
    fn a_pulse_damaged_on_the_link_decides_nothing() {
        // Four sensors of a code-2 flash; one pulse's width was changed on the link (its fall
        // no longer agrees with the flash's), making it the longest, of code 6.
        let w = ticks(2, 0.0);
        let p = pulses_of(&[
            (0, 1000, w),
            (1, 1010, w - 10),
            (2, 1005, ticks(6, 0.0)),
            (3, 1020, w - 20),
        ]);
        let f = group(&p);
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].code, SyncCode::from_index(2));
        assert_eq!(f[0].rise, 1000.0);
    }

    #[test]
    fn flashes_of_two_stations_stay_apart() {
        // The second station's flash 20,000 ticks after the first: two flashes.
        let p = pulses_of(&[
            (0, 0, ticks(4, 0.0)),
            (1, 1500, ticks(1, 0.0)),
            (0, 20_000, ticks(0, 0.0)),
            (0, 400_000, ticks(1, 0.0)),
        ]);
        let f = group(&p);
        assert_eq!(
            f.iter().map(|x| x.rise).collect::<Vec<_>>(),
            vec![0.0, 20_000.0, 400_000.0]
        );
        assert_eq!(f[0].code, SyncCode::from_index(4));
    }

    #[test]
    fn tracked_stretch_keeps_codes_right_beyond_half_a_step() {
        // A sensor whose sync pulses grow slowly to 7 µs longer than nominal (more than half
        // the 10.4 µs code step) is still decoded right because its stretch is tracked.
        let mut list = Vec::new();
        for k in 0..200u64 {
            let s = 7.0 * k as f64 / 200.0;
            list.push((0u8, k * 400_000, ticks((k % 4) as u8, s)));
        }
        let f = group(&pulses_of(&list));
        assert_eq!(f.len(), 200);
        for (k, fl) in f.iter().enumerate() {
            assert_eq!(fl.code.index(), (k % 4) as u8, "flash {k}");
        }
    }

    #[test]
    fn running_stretch_is_the_median_of_the_last_pulses() {
        let mut st = Stretch::default();
        let mut seed = 99u64;
        let mut all: Vec<f64> = Vec::new();
        for k in 0..300 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Few distinct values, so the history holds repeats.
            let r = ((seed >> 60) as f64 - 8.0) * 1e-7;
            st.record(2, r);
            all.push(r);
            let from = all.len().saturating_sub(STRETCH_HISTORY);
            assert_eq!(st.of(2), median(&all[from..]), "pulse {k}");
        }
        assert_eq!(st.of(0), 0.0);
    }
}

//! Flashes → sweep windows: which station swept in each window, about which axis, from when,
//! and over what period.
//!
//! **Period.** A window's is the momentary speed of the rotor that sweeps in it, from that
//! rotor's own flashes ([`crate::period`]): a window's flash is timed by the rotor that sweeps
//! next, and each rotor wanders on its own. The station's line over ~4 s is reported, and used
//! where a rotor has too few flashes nearby.
//!
//! **Sweeper.** In each window the flash whose `skip` bit is 0 belongs to the station that
//! sweeps. When that flash is missing but the other station's is there (its `skip` set), the
//! other station swept, about the same axis (both flashes of a window carry the same `axis`
//! bit), and its flash time is inferred from **that rotor's** curve through its own flashes —
//! never from the other station's flash (its rotors jitter independently, ~300 µrad), nor from
//! this station's previous flash, which its other rotor timed (on the real recording successive
//! flashes of a station differ by 200–270 ticks from a line, its flashes two windows apart by
//! ~10). A window with no flash at all takes its sweeper and axis from the
//! window one cycle earlier or later (A0 A1 B0 B1 with two stations, A0 A1 with one) and its time
//! the same way. Flash times are never smoothed: a window's sweep moves with its own flash.

use crate::flashes::{median_by_selection, Flash};
use crate::period;
use crate::slots::{Layout, Mode};
use lighthouse_lh1::{Axis, Slot, WINDOW_S};

/// Windows without any flash are filled in only inside gaps up to this long (windows, ~1 s).
const MAX_FILLED_GAP: u64 = 120;

/// How a window's flash time is known.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SyncSource {
    /// The sweeping station's own flash (its earliest rise).
    Flash,
    /// Inferred from the sweeping station's previous (or, at the start, next) flash plus its
    /// measured period: its own flash was lost.
    Inferred,
}

/// A sweep window.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Window number, counted from the first window of the recording (gaps kept).
    pub number: u64,
    /// The sweeping station.
    pub slot: Slot,
    /// Which rotor sweeps.
    pub axis: Axis,
    /// The sweep's start `t_sync`, ticks (a flash's earliest rise, or inferred).
    pub rise: f64,
    /// The same in seconds from time zero.
    pub t0: f64,
    /// The sweeping station's local window period, seconds.
    pub period: f64,
    pub sync: SyncSource,
    /// Index of the sweeping station's flash in the flash list, when it was seen.
    pub flash: Option<usize>,
}

/// The windows of a recording, in order, and the window number of every flash.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Windows {
    pub windows: Vec<Window>,
    /// `numbers[i]`: window number of flash `i`.
    pub numbers: Vec<u64>,
    /// Per slot: median of its local periods, seconds (`None` for a slot never seen).
    pub periods: [Option<f64>; 2],
}

/// Builds the sweep windows of `flashes` (slots assigned by [`crate::slots::assign`]).
/// `seconds` turns a tick into seconds from time zero.
pub fn build(flashes: &[Flash], layout: &Layout, hz: f64, seconds: impl Fn(f64) -> f64) -> Windows {
    if flashes.is_empty() {
        return Windows::default();
    }
    let nominal = WINDOW_S * hz;
    // Window numbers: each flash one or more windows after the previous flash of its slot (or,
    // for the first of slot 1, after the last slot-0 flash shifted by the offset).
    let offset = |s: Slot| if s == Slot::Second { layout.offset } else { 0.0 };
    let mut numbers = Vec::with_capacity(flashes.len());
    let mut last: Option<(u64, f64)> = None; // (number, slot-0-equivalent rise)
    for f in flashes {
        let t = f.rise - offset(f.slot);
        let n = match last {
            None => 0,
            Some((n0, t0)) => n0 + ((t - t0) / nominal).round().max(0.0) as u64,
        };
        numbers.push(n);
        last = Some((n, t));
    }
    // Each station's period over ~4 s (the figure reported, and the fallback), then each
    // rotor's curve around each of its flashes.
    let station_periods = local_periods(flashes, &numbers, hz);
    let medians = [Slot::First, Slot::Second].map(|s| {
        let mut v: Vec<f64> = (0..flashes.len())
            .filter(|&i| flashes[i].slot == s)
            .map(|i| station_periods[i])
            .collect();
        (!v.is_empty()).then(|| median_by_selection(&mut v))
    });
    let rotors = Rotors::new(flashes, &numbers, hz);
    let periods: Vec<f64> = (0..flashes.len())
        .map(|i| {
            rotors.curve[i]
                .map(|c| c.slope_at(numbers[i]) / hz)
                .filter(|p| (p / WINDOW_S - 1.0).abs() < 0.01)
                .unwrap_or(station_periods[i])
        })
        .collect();

    // The flashes of each window.
    let mut by_window: Vec<(u64, [Option<usize>; 2])> = Vec::new();
    for (i, f) in flashes.iter().enumerate() {
        let n = numbers[i];
        if by_window.last().map(|w| w.0) != Some(n) {
            by_window.push((n, [None, None]));
        }
        let entry = by_window.last_mut().expect("just pushed");
        entry.1[f.slot.index()].get_or_insert(i);
    }
    let two = layout.mode == Mode::TwoStations;
    let mut out: Vec<Window> = Vec::with_capacity(by_window.len() + 16);
    // Previous flash of each slot: (index).
    let mut prev: [Option<usize>; 2] = [None, None];
    let next_of_slot = |from: usize, s: Slot| (from..flashes.len()).find(|&j| flashes[j].slot == s);
    // A lost flash of rotor (s, a) in window n: that rotor's curve there; without one (too few
    // of its flashes nearby), the station's previous flash plus its period.
    let infer = |s: Slot, a: Axis, n: u64, prev: &[Option<usize>; 2], from: usize| -> Option<(f64, f64)> {
        if let Some(c) = rotors.near(s, a, n, flashes, hz) {
            let p = c.slope_at(n) / hz;
            if (p / WINDOW_S - 1.0).abs() < 0.01 {
                return Some((c.rise_at(n), p));
            }
        }
        let j = prev[s.index()].or_else(|| next_of_slot(from, s))?;
        let p = station_periods[j] * hz;
        Some((
            flashes[j].rise + (n as f64 - numbers[j] as f64) * p,
            station_periods[j],
        ))
    };
    for (wi, &(n, present)) in by_window.iter().enumerate() {
        let first_here = present.iter().flatten().copied().min().unwrap_or(0);
        // Fill whole windows that no sensor saw a flash of, from one cycle before or after.
        if let Some(&(pn, _)) = wi.checked_sub(1).map(|k| &by_window[k]) {
            if n - pn > 1 && n - pn <= MAX_FILLED_GAP {
                for m in pn + 1..n {
                    let cycle = layout.mode.cycle();
                    let like = out
                        .iter()
                        .rev()
                        .find(|w| w.number + cycle == m)
                        .map(|w| (w.slot, w.axis));
                    if let Some((slot, axis)) = like {
                        if let Some((rise, period)) = infer(slot, axis, m, &prev, first_here) {
                            out.push(Window {
                                number: m,
                                slot,
                                axis,
                                rise,
                                t0: seconds(rise),
                                period,
                                sync: SyncSource::Inferred,
                                flash: None,
                            });
                        }
                    }
                }
            }
        }
        let sweeping: Vec<usize> = present
            .iter()
            .flatten()
            .copied()
            .filter(|&i| !flashes[i].code.skip)
            .collect();
        let chosen = match (sweeping.as_slice(), two) {
            ([i], _) => Some((flashes[*i].slot, flashes[*i].code.axis, Some(*i))),
            ([a, b], _) => {
                // Both claim the sweep (a code misread): the one that swept a cycle ago.
                let cycle_ago = out.iter().rev().find(|w| w.number + 4 == n).map(|w| w.slot);
                let i = if cycle_ago == Some(flashes[*b].slot) {
                    *b
                } else {
                    *a
                };
                Some((flashes[i].slot, flashes[i].code.axis, Some(i)))
            }
            ([], true) => present
                .iter()
                .flatten()
                .next()
                .map(|&i| (flashes[i].slot.other(), flashes[i].code.axis, None)),
            _ => None,
        };
        if let Some((slot, axis, flash)) = chosen {
            let known = match flash {
                Some(i) => Some((flashes[i].rise, periods[i], SyncSource::Flash)),
                None => infer(slot, axis, n, &prev, first_here).map(|(r, p)| (r, p, SyncSource::Inferred)),
            };
            if let Some((rise, period, sync)) = known {
                out.push(Window {
                    number: n,
                    slot,
                    axis,
                    rise,
                    t0: seconds(rise),
                    period,
                    sync,
                    flash,
                });
            }
        }
        for &i in present.iter().flatten() {
            prev[flashes[i].slot.index()] = Some(i);
        }
    }
    Windows {
        windows: out,
        numbers,
        periods: medians,
    }
}

/// Every rotor's curve around each of its flashes, and where to find a rotor's flashes.
struct Rotors {
    /// By flash index.
    curve: Vec<Option<period::Rotor>>,
    /// Per (slot, axis): (window number, flash index) in window order.
    of: [[Vec<(u64, usize)>; 2]; 2],
}

impl Rotors {
    fn new(flashes: &[Flash], numbers: &[u64], hz: f64) -> Rotors {
        let mut of: [[Vec<(u64, usize)>; 2]; 2] = Default::default();
        for (i, f) in flashes.iter().enumerate() {
            of[f.slot.index()][f.code.axis.index()].push((numbers[i], i));
        }
        let mut curve = vec![None; flashes.len()];
        for list in of.iter().flatten() {
            let points: Vec<(u64, f64)> = list.iter().map(|&(n, i)| (n, flashes[i].rise)).collect();
            for (&(_, i), c) in list.iter().zip(period::rotor_curves(&points, hz)) {
                curve[i] = c;
            }
        }
        Rotors { curve, of }
    }

    /// The curve of rotor (`slot`, `axis`) around window `n` (which has no flash of it): fitted
    /// to the rotor's flashes within the span on both sides of `n`, so a lost flash is
    /// interpolated between its rotor's neighbours rather than extrapolated from one of them.
    fn near(&self, slot: Slot, axis: Axis, n: u64, flashes: &[Flash], hz: f64) -> Option<period::Rotor> {
        let list = &self.of[slot.index()][axis.index()];
        let lo = list.partition_point(|&(m, _)| m + period::ROTOR_HALF_SPAN < n);
        let hi = list.partition_point(|&(m, _)| m <= n + period::ROTOR_HALF_SPAN);
        let near: Vec<(u64, f64)> = list[lo..hi].iter().map(|&(m, i)| (m, flashes[i].rise)).collect();
        if near.len() < 5 {
            return None;
        }
        // Centre the fit on `n`, offset by the nearest flash (for the numbers' sake only).
        let &(m0, t0) = near.iter().min_by_key(|p| p.0.abs_diff(n))?;
        let centre = (n, t0 + (n as f64 - m0 as f64) * WINDOW_S * hz);
        period::Rotor::fit(&near, centre, hz)
    }
}

/// The local window period (seconds) at every flash, from its slot's flash times.
fn local_periods(flashes: &[Flash], numbers: &[u64], hz: f64) -> Vec<f64> {
    let mut out = vec![WINDOW_S; flashes.len()];
    for slot in [Slot::First, Slot::Second] {
        let idx: Vec<usize> = (0..flashes.len()).filter(|&i| flashes[i].slot == slot).collect();
        let points: Vec<(u64, f64)> = idx.iter().map(|&i| (numbers[i], flashes[i].rise)).collect();
        for (&i, p) in idx.iter().zip(period::centred(&points, hz)) {
            out[i] = p;
        }
    }
    out
}

/// Median of the windows' local periods (the figure reported for a recording).
pub fn overall(windows: &[Window]) -> f64 {
    if windows.is_empty() {
        return WINDOW_S;
    }
    let mut v: Vec<f64> = windows.iter().map(|w| w.period).collect();
    median_by_selection(&mut v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slots;
    use lighthouse_lh1::SyncCode;

    const HZ: f64 = 50e6;

    fn flash(rise: f64, slot: Slot, axis: Axis, skip: bool) -> Flash {
        Flash {
            rise,
            t0: rise / HZ,
            end: rise as u64 + 3000,
            length: 65e-6,
            code: SyncCode {
                axis,
                data: false,
                skip,
            },
            sensors: 4,
            agreeing: 4,
            slot,
        }
    }

    fn one_station(layout_mode: Mode) -> Layout {
        Layout {
            mode: layout_mode,
            offset: 0.0,
            stray: 0,
        }
    }

    #[test]
    fn tracks_a_clock_offset_to_sub_tick_precision_and_infers_a_lost_flash() {
        // Board 80 ppm fast: a window lasts 8.3333 ms × (1 + 80e-6) in board seconds. Flash
        // times quantised to 20 ns ticks; flash 300 missing.
        let w = WINDOW_S * (1.0 + 80e-6);
        let flashes: Vec<Flash> = (0..600)
            .filter(|&k| k != 300)
            .map(|k| {
                let axis = Axis::from_bit(k % 2 == 1);
                flash(((k as f64 * w) * HZ).round(), Slot::First, axis, false)
            })
            .collect();
        let built = build(&flashes, &one_station(Mode::OneStation), HZ, |t| t / HZ);
        assert_eq!(built.windows.len(), 600);
        for win in &built.windows {
            assert!((win.period - w).abs() < 2e-9, "period {} vs {}", win.period, w);
        }
        let lost = &built.windows[300];
        assert_eq!(
            (lost.number, lost.sync, lost.axis),
            (300, SyncSource::Inferred, Axis::Theta)
        );
        assert!(
            (lost.rise - 300.0 * w * HZ).abs() < 1.0,
            "{}",
            lost.rise - 300.0 * w * HZ
        );
        assert_eq!(built.windows[301].number, 301);
        assert!((overall(&built.windows) - w).abs() < 1e-9);
    }

    #[test]
    fn two_stations_each_sweep_from_their_own_flash() {
        // A0 A1 B0 B1 …; slot 1 lags by 20,000 ticks and runs on its own crystal (+30 ppm).
        // Window 9: slot 0's (sweeping) flash lost, slot 1's (skip) present. Window 14: both lost.
        let (w0, w1) = (WINDOW_S * HZ, WINDOW_S * HZ * (1.0 + 30e-6));
        let mut f = Vec::new();
        for k in 0..40u64 {
            let sweeper = if (k / 2).is_multiple_of(2) {
                Slot::First
            } else {
                Slot::Second
            };
            let axis = Axis::from_bit(k % 2 == 1);
            if k != 9 && k != 14 {
                f.push(flash(
                    (k as f64 * w0).round(),
                    Slot::First,
                    axis,
                    sweeper != Slot::First,
                ));
            }
            if k != 14 {
                let t = (20_000.0 + k as f64 * w1).round();
                f.push(flash(t, Slot::Second, axis, sweeper != Slot::Second));
            }
        }
        let layout = slots::assign(&mut f, HZ);
        assert_eq!(layout.mode, Mode::TwoStations);
        let built = build(&f, &layout, HZ, |t| t / HZ);
        assert_eq!(built.windows.len(), 40);
        for (k, win) in built.windows.iter().enumerate() {
            let k = k as u64;
            let sweeper = if (k / 2).is_multiple_of(2) {
                Slot::First
            } else {
                Slot::Second
            };
            assert_eq!(win.number, k);
            assert_eq!(
                (win.slot, win.axis),
                (sweeper, Axis::from_bit(k % 2 == 1)),
                "window {k}"
            );
            let truth = if sweeper == Slot::First {
                k as f64 * w0
            } else {
                20_000.0 + k as f64 * w1
            };
            assert!(
                (win.rise - truth).abs() < 1.0,
                "window {k}: {} vs {truth}",
                win.rise
            );
            let inferred = k == 9 || k == 14;
            assert_eq!(win.sync == SyncSource::Inferred, inferred, "window {k}");
        }
        let p1 = built.periods[1].unwrap();
        assert!((p1 * HZ - w1).abs() < 0.01, "{}", p1 * HZ - w1);
    }
}

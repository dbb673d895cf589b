//! Closing a flash and the window it opens: the flash's code, slot, window number and OOTX
//! bit, the window's sweeper, and windows whose flashes were lost.

use super::{fresh_hits, LiveDecoder, LiveEvent, Open, Placed, PAIRS_FOR_TWO_STATIONS};
use crate::flashes::{decide, median_of_sorted};
use crate::slots::{Mode, PAIR_MAX_S, PAIR_MIN_S, PHASE_TOLERANCE_S};
use crate::windows::{SyncSource, Window};
use lighthouse_lh1::{Slot, WINDOW_S};

impl LiveDecoder {
    /// Closes the flash being assembled: its code, slot, window number, OOTX bit.
    pub(super) fn close_flash(&mut self, out: &mut impl FnMut(LiveEvent)) {
        if self.group.is_empty() {
            return;
        }
        let hz = self.hz();
        self.group.sort_unstable_by_key(|g| (g.0, g.1));
        let mut f = decide(&self.group, hz, &mut self.stretch);
        self.group.clear();
        f.end = self.group_end;
        f.t0 = self.seconds(f.rise);
        // Pairs and the session's mode.
        let (lo, hi) = (PAIR_MIN_S * hz, PAIR_MAX_S * hz);
        let paired = matches!(self.last_flash, Some((t, Slot::First)) if (lo..=hi).contains(&(f.rise - t)));
        if paired {
            if let Some((t, _)) = self.last_flash {
                self.pairs += 1;
                self.gaps.push_back(f.rise - t);
                if self.gaps.len() > 64 {
                    self.gaps.pop_front();
                }
            }
        }
        if self.mode != Mode::TwoStations {
            self.mode = if self.pairs >= PAIRS_FOR_TWO_STATIONS {
                Mode::TwoStations
            } else {
                Mode::OneStation
            };
        }
        let offset = self.offset();
        let window = WINDOW_S * hz;
        let tol = PHASE_TOLERANCE_S * hz;
        let slot = if self.mode != Mode::TwoStations {
            // One station: a flash off the phase of the last one is a stray — unless the strays
            // agree among themselves a few times running (then the last flash was the stray).
            let fits = |t: f64| {
                let d = f.rise - t;
                (d - (d / window).round() * window).abs() <= tol
            };
            match self.last_of[0].as_ref().map(|l| l.flash.rise) {
                Some(t) if !fits(t) => {
                    let consistent = self.rejected_flash.is_some_and(fits);
                    self.rejected_streak = if consistent { self.rejected_streak + 1 } else { 1 };
                    self.rejected_flash = Some(f.rise);
                    (self.rejected_streak >= 3).then_some(Slot::First)
                }
                _ => {
                    self.rejected_streak = 0;
                    Some(Slot::First)
                }
            }
        } else if paired {
            Some(Slot::Second)
        } else {
            // A lone flash (or the first of a pair): by its phase against each slot's last flash.
            let phase = |s: Slot| -> Option<f64> {
                let last = self.last_of[s.index()].as_ref()?;
                let d = f.rise - last.flash.rise;
                Some((d - (d / window).round() * window).abs())
            };
            let p0 = phase(Slot::First).or_else(|| {
                let l = self.last_of[1].as_ref()?;
                let d = f.rise - (l.flash.rise - offset);
                Some((d - (d / window).round() * window).abs())
            });
            let p1 = phase(Slot::Second).or_else(|| {
                let l = self.last_of[0].as_ref()?;
                let d = f.rise - (l.flash.rise + offset);
                Some((d - (d / window).round() * window).abs())
            });
            match (p0, p1) {
                (Some(a), Some(b)) if a.min(b) <= tol => {
                    Some(if a <= b { Slot::First } else { Slot::Second })
                }
                (Some(a), None) if a <= tol => Some(Slot::First),
                (None, Some(b)) if b <= tol => Some(Slot::Second),
                (None, None) => Some(Slot::First),
                _ => None,
            }
        };
        self.last_flash = Some((f.rise, slot.unwrap_or(Slot::First)));
        let Some(slot) = slot else {
            self.stray_flashes += 1;
            return;
        };
        f.slot = slot;
        // Window number: after the last flash of any slot, on slot 0's time.
        let shift = |s: Slot| if s == Slot::Second { offset } else { 0.0 };
        let t = f.rise - shift(slot);
        let latest = self
            .last_of
            .iter()
            .flatten()
            .max_by(|a, b| a.flash.rise.total_cmp(&b.flash.rise));
        let number = match latest {
            None => 0,
            Some(l) => {
                let tl = l.flash.rise - shift(l.flash.slot);
                l.number + ((t - tl) / window).round().max(0.0) as u64
            }
        };
        // This slot's period, from its flash times up to this one.
        if self.last_of[slot.index()]
            .as_ref()
            .is_none_or(|p| number > p.number)
        {
            self.periods[slot.index()].push(number, f.rise, hz);
            self.rotors[slot.index()][f.code.axis.index()].push(number, f.rise, hz);
        }
        // The window's period is its rotor's momentary speed (the station's line without one).
        let period = self.rotors[slot.index()][f.code.axis.index()]
            .at(number, hz)
            .map_or_else(|| self.periods[slot.index()].get(), |(_, p)| p);
        // OOTX: lost flashes of this slot are lost bits.
        let stream = &mut self.ootx[slot.index()];
        stream.station.flashes += 1;
        let had = stream.station.info.clone();
        let last_number = self.last_of[slot.index()].as_ref().map(|p| p.number);
        let fresh = match last_number {
            Some(l) if number <= l => false,
            Some(l) => {
                if number > l + 1 {
                    stream.lost(number - l - 1);
                }
                true
            }
            None => true,
        };
        if fresh {
            stream.push(f.code.data);
            if stream.station.info != had {
                out(LiveEvent::Station(stream.station.clone()));
            }
        }
        let placed = Placed {
            flash: f,
            number,
            period,
        };
        self.last_of[slot.index()] = Some(placed.clone());
        // Into its window.
        if self.open.as_ref().is_some_and(|o| o.number != number) {
            self.close_open(out);
        }
        let start = placed.flash.rise - shift(slot);
        let open = self.open.get_or_insert_with(|| Open {
            number,
            present: [None, None],
            start,
            decided: None,
            hits: Vec::new(),
            emitted: 0,
        });
        open.present[slot.index()].get_or_insert(placed);
        // Everything a window's flashes can say is known after slot 1's, or at once with one.
        if slot == Slot::Second || self.mode != Mode::TwoStations {
            self.decide_open();
        }
    }

    pub(super) fn offset(&self) -> f64 {
        if self.gaps.is_empty() {
            return 20_000.0 * self.hz() / 48e6;
        }
        let mut v: Vec<f64> = self.gaps.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        median_of_sorted(&v)
    }

    /// The sweeper, axis and sweep start of the open window, from its flashes.
    pub(super) fn decide_open(&mut self) {
        let two = self.mode == Mode::TwoStations;
        let hz = self.hz();
        let Some(open) = self.open.as_mut() else { return };
        if open.decided.is_some() {
            return;
        }
        let n = open.number;
        let sweeping: Vec<&Placed> = open
            .present
            .iter()
            .flatten()
            .filter(|p| !p.flash.code.skip)
            .collect();
        let chosen = match (sweeping.as_slice(), two) {
            ([p], _) => Some((p.flash.slot, p.flash.code.axis, Some(*p))),
            ([a, b], _) => {
                let cycle_ago = self.recent.iter().rev().find(|w| w.0 + 4 == n).map(|w| w.1);
                let p = if cycle_ago == Some(b.flash.slot) { *b } else { *a };
                Some((p.flash.slot, p.flash.code.axis, Some(p)))
            }
            ([], true) => open
                .present
                .iter()
                .flatten()
                .next()
                .map(|p| (p.flash.slot.other(), p.flash.code.axis, None)),
            _ => None,
        };
        let Some((slot, axis, own)) = chosen else { return };
        let (rise, period, sync) = match own {
            Some(p) => (p.flash.rise, p.period, SyncSource::Flash),
            None => match self.rotors[slot.index()][axis.index()].at(n, hz) {
                // The lost flash on its own rotor's curve.
                Some((rise, p)) => (rise, p, SyncSource::Inferred),
                None => {
                    let Some(prev) = &self.last_of[slot.index()] else {
                        return;
                    };
                    let p = self.periods[slot.index()].get();
                    (
                        prev.flash.rise + (n as f64 - prev.number as f64) * p * hz,
                        p,
                        SyncSource::Inferred,
                    )
                }
            },
        };
        let flash_index = None;
        let t0 = (rise - self.origin.unwrap_or(0) as f64) / hz;
        open.decided = Some(Window {
            number: n,
            slot,
            axis,
            rise,
            t0,
            period,
            sync,
            flash: flash_index,
        });
    }

    /// Hands out the open window and its hits.
    pub(super) fn close_open(&mut self, out: &mut impl FnMut(LiveEvent)) {
        self.decide_open();
        let Some(open) = self.open.take() else { return };
        if let Some(w) = open.decided {
            self.recent.push_back((w.number, w.slot, w.axis));
            if self.recent.len() > 8 {
                self.recent.pop_front();
            }
            // A window flushed before gives only what came since (possibly nothing: then no
            // event at all, as its hits are out).
            if open.emitted == 0 || open.emitted < open.hits.len() {
                let hits = fresh_hits(&open.hits[open.emitted..]);
                out(LiveEvent::Window { window: w, hits });
            }
        }
    }

    /// A window without any flash of its own, from one cycle earlier.
    pub(super) fn inferred_window(&self, number: u64) -> Option<Window> {
        let cycle = self.mode.cycle();
        let &(_, slot, axis) = self.recent.iter().rev().find(|w| w.0 + cycle == number)?;
        let hz = self.hz();
        let (rise, p) = match self.rotors[slot.index()][axis.index()].at(number, hz) {
            Some(x) => x,
            None => {
                let prev = self.last_of[slot.index()].as_ref()?;
                let p = self.periods[slot.index()].get();
                (prev.flash.rise + (number as f64 - prev.number as f64) * p * hz, p)
            }
        };
        Some(Window {
            number,
            slot,
            axis,
            rise,
            t0: self.seconds(rise),
            period: p,
            sync: SyncSource::Inferred,
            flash: None,
        })
    }
}

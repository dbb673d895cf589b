//! The decoder for a live link: bytes in as they arrive, each window's hits out as soon as the
//! window is over, with only the past to go on.
//!
//! It follows the corrected contract exactly as the batch pipeline does — flashes grouped by
//! overlap, code of the longest pulse, time of the earliest rise, slots from pairs and phase,
//! the sweeper from the skip bits, lost flashes inferred from the station's own previous flash,
//! whole lost windows from the cycle, the longest pulse of a sensor in a window — and shares its
//! pieces (`flashes::decide`, `period::fit`, `stations::Stream`). What it cannot do is look
//! ahead: a rotor's momentary speed is the line through its flashes of the last ~0.2 s instead of
//! a curve centred on the window (on real light, whose rotors wander, the live angles differ from
//! the batch decoder's by ~10 µrad RMS; on steady rotors by well under a µrad), and a session is known to have two stations only once
//! three pairs of flashes have come (the first ~25 ms of such a session are taken as one
//! station's). The batch pipeline stays the reference for recordings.
//!
//! A window is closed — its hits handed out, longest pulse per sensor — when a flash of a later
//! window arrives, or when the caller says the line has been quiet ([`LiveDecoder::close_window`]),
//! which is what keeps the latency of a live tracker below a window.

use crate::flashes::{decide, median_of_sorted, sync_range, Flash, Stretch};
use crate::hits::{Hit, Rejected};
use crate::period;
use crate::slots::{Mode, PAIR_MAX_S, PAIR_MIN_S, PHASE_TOLERANCE_S};
use crate::stations::{BaseStation, Stream};
use crate::windows::{SyncSource, Window};
use lighthouse_lh1::{sweep_angle, Slot, FIELD_OF_VIEW, WINDOW_S};
use lighthouse_wire::{DecodeStats, Event, EventDecoder, Pulse, Status};
use std::collections::VecDeque;

/// Pairs of flashes after which a session counts as a two-station one.
const PAIRS_FOR_TWO_STATIONS: usize = 3;
/// Pulses held before the first STATUS frame says the tick rate.
const MAX_HELD: usize = 100_000;

/// What the live decoder hands out.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveEvent {
    /// The hits of one closed window, in time order (possibly none), with the window.
    Window { window: Window, hits: Vec<Hit> },
    /// A base station's info block arrived for the first time (or changed).
    Station(BaseStation),
    /// A STATUS frame of the board.
    Status(Status),
}

/// One station's recent flash times, and the period of the line through them.
#[derive(Default)]
struct Period {
    recent: VecDeque<(u64, f64)>,
    sums: period::Sums,
    current: Option<f64>,
}

impl Period {
    fn push(&mut self, number: u64, rise: f64, hz: f64) {
        // A flash far off the line of the last ones is not the station's.
        if self.recent.len() >= 8
            && self
                .sums
                .residual(number, rise)
                .is_some_and(|r| r.abs() > period::OUTLIER_S * hz)
        {
            return;
        }
        if self.recent.len() == 2 * period::HALF_SPAN {
            if let Some((n, t)) = self.recent.pop_front() {
                self.sums.add(n, t, -1);
            }
        }
        self.recent.push_back((number, rise));
        self.sums.add(number, rise, 1);
        if let Some(p) = self.sums.period(hz) {
            self.current = Some(p);
        }
    }

    /// Seconds; nominal until two flashes were seen.
    fn get(&self) -> f64 {
        self.current.unwrap_or(WINDOW_S)
    }
}

/// One rotor's recent flashes and its curve through them, centred on the latest.
#[derive(Default)]
struct RotorTrail {
    recent: VecDeque<(u64, f64)>,
    curve: Option<period::Rotor>,
}

impl RotorTrail {
    fn push(&mut self, number: u64, rise: f64, hz: f64) {
        while self
            .recent
            .front()
            .is_some_and(|&(n, _)| n + 2 * period::ROTOR_HALF_SPAN < number)
        {
            self.recent.pop_front();
        }
        self.recent.push_back((number, rise));
        let v: Vec<(u64, f64)> = self.recent.iter().copied().collect();
        self.curve = (v.len() >= 5)
            .then(|| period::Rotor::fit_line(&v, (number, rise), hz))
            .flatten();
    }

    /// The rotor's (flash time, period in seconds) at window `n`, when its curve is recent.
    fn at(&self, n: u64, hz: f64) -> Option<(f64, f64)> {
        let c = self.curve?;
        if n.abs_diff(c.centre) > 2 * period::ROTOR_HALF_SPAN {
            return None;
        }
        let p = c.slope_at(n) / hz;
        ((p / WINDOW_S - 1.0).abs() < 0.01).then(|| (c.rise_at(n), p))
    }
}

/// A flash placed in its window.
#[derive(Debug, Clone)]
struct Placed {
    flash: Flash,
    number: u64,
    period: f64,
}

/// The window being filled.
struct Open {
    number: u64,
    present: [Option<Placed>; 2],
    /// Start of the window (slot 0's time, or slot 1's shifted back), ticks.
    start: f64,
    decided: Option<Window>,
    /// Hits so far, one per channel (the longest), with their widths in ticks.
    hits: Vec<(Hit, u16)>,
}

/// Bytes → closed windows and their hits, causally.
pub struct LiveDecoder {
    events: EventDecoder,
    hz: Option<f64>,
    origin: Option<u64>,
    held: Vec<Pulse>,
    sync: (u64, u64),
    /// Pulses waiting, in rise order, until every pulse that rose before them has arrived.
    waiting: VecDeque<Pulse>,
    /// The latest pulse end seen, ticks.
    latest_end: u64,
    stretch: Stretch,
    /// The flash being assembled: its pulses (rise, channel, width) and latest fall.
    group: Vec<(u64, u8, u16)>,
    group_end: u64,
    /// The last flash closed, for pairing.
    last_flash: Option<(f64, Slot)>,
    /// Per slot: the last placed flash.
    last_of: [Option<Placed>; 2],
    periods: [Period; 2],
    /// Per (slot, axis): that rotor's recent flashes.
    rotors: [[RotorTrail; 2]; 2],
    pairs: usize,
    gaps: VecDeque<f64>,
    mode: Mode,
    open: Option<Open>,
    /// (number, slot, axis) of recent windows, for windows without any flash.
    recent: VecDeque<(u64, Slot, lighthouse_lh1::Axis)>,
    ootx: [Stream; 2],
    /// Pulses that were neither part of a flash nor usable hits.
    pub rejected: Rejected,
    pub stray_flashes: usize,
    /// The last flash taken for a stray, and how many in a row agreed with each other.
    rejected_flash: Option<f64>,
    rejected_streak: usize,
    pub dropped: u32,
}

impl Default for LiveDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl LiveDecoder {
    pub fn new() -> LiveDecoder {
        LiveDecoder {
            events: EventDecoder::new(),
            hz: None,
            origin: None,
            held: Vec::new(),
            sync: (0, 0),
            waiting: VecDeque::new(),
            latest_end: 0,
            stretch: Stretch::default(),
            group: Vec::new(),
            group_end: 0,
            last_flash: None,
            last_of: [None, None],
            periods: [Period::default(), Period::default()],
            rotors: Default::default(),
            pairs: 0,
            gaps: VecDeque::new(),
            mode: Mode::NoStation,
            open: None,
            recent: VecDeque::new(),
            ootx: [Stream::new(Slot::First), Stream::new(Slot::Second)],
            rejected: Rejected::default(),
            stray_flashes: 0,
            rejected_flash: None,
            rejected_streak: 0,
            dropped: 0,
        }
    }

    /// The link's counts so far.
    pub fn stats(&self) -> &DecodeStats {
        self.events.stats()
    }

    /// One station or two, as far as the light has said.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Tick rate, once a STATUS frame said it.
    pub fn clock_hz(&self) -> Option<f64> {
        self.hz
    }

    /// What each slot sent over OOTX so far.
    pub fn stations(&self) -> [&BaseStation; 2] {
        [&self.ootx[0].station, &self.ootx[1].station]
    }

    /// Feeds bytes; `out` gets every closed window, new info block and STATUS, in order.
    pub fn push(&mut self, bytes: &[u8], out: &mut impl FnMut(LiveEvent)) {
        let mut evs = Vec::new();
        self.events.push(bytes, |e| evs.push(e));
        for e in evs {
            let stamp = match e {
                Event::Pulse(p) => p.rise,
                Event::Status(s) => s.now,
            };
            self.origin.get_or_insert(stamp);
            match e {
                Event::Status(s) => {
                    if self.hz.is_none() && s.clock_hz > 0 {
                        let hz = s.clock_hz as f64;
                        self.hz = Some(hz);
                        self.sync = sync_range(hz);
                        for p in std::mem::take(&mut self.held) {
                            self.arrive(p, out);
                        }
                    }
                    self.dropped = self.dropped.max(s.dropped);
                    out(LiveEvent::Status(s));
                }
                Event::Pulse(p) if self.hz.is_some() => self.arrive(p, out),
                Event::Pulse(p) => {
                    if self.held.len() < MAX_HELD {
                        self.held.push(p);
                    }
                }
            }
        }
    }

    /// The line has been quiet: take every waiting pulse, close the open flash and window now.
    pub fn close_window(&mut self, out: &mut impl FnMut(LiveEvent)) {
        if self.hz.is_none() {
            return;
        }
        while let Some(p) = self.waiting.pop_front() {
            self.pulse(p, out);
        }
        self.close_flash(out);
        self.close_open(out);
    }

    /// End of input: as [`LiveDecoder::close_window`].
    pub fn finish(&mut self, out: &mut impl FnMut(LiveEvent)) {
        self.events.finish();
        if self.hz.is_none() && !self.held.is_empty() {
            // No STATUS at all: the DE0-Nano's clock, as the batch decoder assumes.
            self.hz = Some(lighthouse_wire::DE0_NANO_CLOCK_HZ as f64);
            self.sync = sync_range(lighthouse_wire::DE0_NANO_CLOCK_HZ as f64);
            for p in std::mem::take(&mut self.held) {
                self.arrive(p, out);
            }
        }
        self.close_window(out);
    }

    fn hz(&self) -> f64 {
        self.hz.unwrap_or(lighthouse_wire::DE0_NANO_CLOCK_HZ as f64)
    }

    fn seconds(&self, tick: f64) -> f64 {
        (tick - self.origin.unwrap_or(0) as f64) / self.hz()
    }

    /// A pulse as it arrives (in order of its end). Pulses are handled in order of their rise,
    /// as the batch decoder does: a pulse waits until one has arrived that ended more than the
    /// longest sync pulse after it rose, by when every pulse that rose before it is in (a late,
    /// truncated sync pulse ends before the flash's long ones and would otherwise look like a hit).
    fn arrive(&mut self, q: Pulse, out: &mut impl FnMut(LiveEvent)) {
        let k = self
            .waiting
            .partition_point(|w| (w.rise, w.channel) <= (q.rise, q.channel));
        self.waiting.insert(k, q);
        self.latest_end = self.latest_end.max(q.rise + q.width as u64);
        let horizon = self.sync.1;
        while let Some(front) = self.waiting.front() {
            if front.rise + horizon >= self.latest_end {
                break;
            }
            let p = self.waiting.pop_front().expect("front exists");
            self.pulse(p, out);
        }
    }

    fn pulse(&mut self, q: Pulse, out: &mut impl FnMut(LiveEvent)) {
        let (min, max) = self.sync;
        let w = q.width as u64;
        if w > max {
            self.rejected.too_long += 1;
            return;
        }
        // Part of the flash being assembled?
        if !self.group.is_empty() && q.rise <= self.group_end {
            if w >= min {
                self.group.push((q.rise, q.channel, q.width));
                self.group_end = self.group_end.max(q.rise + w);
            } else {
                self.rejected.in_flash += 1;
            }
            return;
        }
        self.close_flash(out);
        if w >= min {
            self.group.push((q.rise, q.channel, q.width));
            self.group_end = q.rise + w;
            return;
        }
        self.hit(q, out);
    }

    /// Closes the flash being assembled: its code, slot, window number, OOTX bit.
    fn close_flash(&mut self, out: &mut impl FnMut(LiveEvent)) {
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
        });
        open.present[slot.index()].get_or_insert(placed);
        // Everything a window's flashes can say is known after slot 1's, or at once with one.
        if slot == Slot::Second || self.mode != Mode::TwoStations {
            self.decide_open();
        }
    }

    fn offset(&self) -> f64 {
        if self.gaps.is_empty() {
            return 20_000.0 * self.hz() / 48e6;
        }
        let mut v: Vec<f64> = self.gaps.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        median_of_sorted(&v)
    }

    /// The sweeper, axis and sweep start of the open window, from its flashes.
    fn decide_open(&mut self) {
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
    fn close_open(&mut self, out: &mut impl FnMut(LiveEvent)) {
        self.decide_open();
        let Some(open) = self.open.take() else { return };
        if let Some(w) = open.decided {
            self.recent.push_back((w.number, w.slot, w.axis));
            if self.recent.len() > 8 {
                self.recent.pop_front();
            }
            let mut hits: Vec<Hit> = open.hits.into_iter().map(|h| h.0).collect();
            hits.sort_by(|a, b| a.time.total_cmp(&b.time).then(a.channel.cmp(&b.channel)));
            out(LiveEvent::Window { window: w, hits });
        }
    }

    /// A window without any flash of its own, from one cycle earlier.
    fn inferred_window(&self, number: u64) -> Option<Window> {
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

    fn hit(&mut self, q: Pulse, out: &mut impl FnMut(LiveEvent)) {
        let hz = self.hz();
        let rise = q.rise as f64;
        // Both flashes of the open window are past: decide it.
        if let Some(open) = &self.open {
            if open.decided.is_none() && rise > open.start + PAIR_MAX_S * hz {
                self.decide_open();
            }
        }
        let Some(mut win) = self.open.as_ref().and_then(|o| o.decided.clone()) else {
            self.rejected.outside_window += 1;
            return;
        };
        // Whole windows without a flash since: close the open one and infer the one this is in.
        let elapsed = (rise - win.rise) / hz;
        if elapsed > win.period {
            let skipped = (elapsed / win.period).floor() as u64;
            let number = win.number + skipped;
            self.close_open(out);
            match self.inferred_window(number) {
                Some(w) if skipped as f64 <= 120.0 => {
                    self.open = Some(Open {
                        number,
                        present: [None, None],
                        start: w.rise,
                        decided: Some(w.clone()),
                        hits: Vec::new(),
                    });
                    win = w;
                }
                _ => {
                    self.rejected.outside_window += 1;
                    return;
                }
            }
        }
        let centre = rise + q.width as f64 / 2.0;
        let dt = (centre - win.rise) / hz;
        if dt > win.period || dt < 0.0 {
            self.rejected.outside_window += 1;
            return;
        }
        let angle = sweep_angle(dt, win.period);
        if angle.abs() > FIELD_OF_VIEW {
            self.rejected.out_of_view += 1;
            return;
        }
        let hit = Hit {
            window: win.number,
            channel: q.channel,
            axis: win.axis,
            slot: win.slot,
            angle,
            time: self.seconds(centre),
            width: q.width as f64 / hz,
        };
        let Some(open) = self.open.as_mut() else { return };
        match open.hits.iter_mut().find(|h| h.0.channel == q.channel) {
            Some(h) => {
                self.rejected.duplicate += 1;
                if q.width > h.1 {
                    *h = (hit, q.width);
                }
            }
            None => open.hits.push((hit, q.width)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The live decoder's hits on `bytes`, fed in chunks of `chunk`.
    pub(crate) fn live_hits(bytes: &[u8], chunk: usize) -> (Vec<Hit>, LiveDecoder) {
        let mut d = LiveDecoder::new();
        let mut hits = Vec::new();
        let mut sink = |e: LiveEvent| {
            if let LiveEvent::Window { hits: h, .. } = e {
                hits.extend(h);
            }
        };
        for c in bytes.chunks(chunk) {
            d.push(c, &mut sink);
        }
        d.finish(&mut sink);
        (hits, d)
    }

    #[test]
    fn agrees_with_the_batch_decoder_on_the_vectors() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/vectors/swivel-paper-noisy/swivel-l1.lhs"
        );
        let bytes = std::fs::read(path).unwrap();
        let batch = crate::decode_recording(&bytes);
        let (live, d) = live_hits(&bytes, 777);
        assert_eq!(d.mode(), Mode::OneStation);
        assert_eq!(live.len(), batch.hits.len());
        let (mut worst, mut sum, mut n) = (0.0f64, 0.0, 0);
        for (a, b) in live.iter().zip(&batch.hits) {
            assert_eq!(
                (a.window, a.channel, a.axis, a.slot),
                (b.window, b.channel, b.axis, b.slot)
            );
            assert!((a.time - b.time).abs() < 1e-12);
            // A rotor's curve trails its flash live and is centred on it in a recording: with
            // this vector's 40 ns edge jitter the two periods differ by a fraction of a ppm.
            if a.time > 1.0 {
                let e = (a.angle - b.angle).abs();
                worst = worst.max(e);
                sum += e * e;
                n += 1;
            }
        }
        let rms = (sum / n as f64).sqrt();
        assert!(rms < 1e-6 && worst < 5e-6, "RMS {rms:e}, worst {worst:e}");
        assert_eq!(d.stations()[0].frames, batch.base_stations[0].frames);
    }
}

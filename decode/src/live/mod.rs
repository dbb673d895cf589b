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
//! window arrives, or when the caller says the line has been quiet ([`LiveDecoder::close_window`]).
//! A caller that knows which sensors to expect need not wait that long: it can look at the open
//! window ([`LiveDecoder::open_window`]) and take its hits so far ([`LiveDecoder::flush_window`])
//! the moment the last expected sensor is in. For that a sweep pulse must not wait either: a
//! pulse normally waits until the stream has moved on by the longest sync pulse (so that a
//! truncated sync pulse, which ends before its flash's long ones, is not taken for a hit), but a
//! short pulse that rose where no flash can be — after the flashes under way have ended, and
//! between the flashes each station's period predicts — is taken at once.

use crate::flashes::{sync_range, Flash, Stretch};
use crate::hits::{sweep_hit, Hit, Rejected};
use crate::slots::{Mode, PAIR_MAX_S};
use crate::stations::{BaseStation, Stream};
use crate::windows::Window;
use lighthouse_lh1::Slot;
use lighthouse_wire::{DecodeStats, Event, EventDecoder, Pulse, Status};
use std::collections::VecDeque;
use trail::{Period, RotorTrail};

mod flash;
mod trail;

/// Pairs of flashes after which a session counts as a two-station one.
const PAIRS_FOR_TWO_STATIONS: usize = 3;
/// Pulses held before the first STATUS frame says the tick rate.
const MAX_HELD: usize = 100_000;
/// How far, in seconds, a short pulse must stay from any flash under way or predicted to be
/// taken at once: well above the period's error over a few windows (< 1 µs) and a flash
/// pulse's spread of ends across sensors (a few µs).
const EAGER_MARGIN_S: f64 = 50e-6;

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
    /// `hits[..emitted]` were handed out by [`LiveDecoder::flush_window`]: they stay as they
    /// are (a later, longer pulse of the same sensor counts as a duplicate).
    emitted: usize,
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

    /// The open window, once its flashes have said which station sweeps which axis, and its
    /// hits so far (handed out or not), one per channel.
    pub fn open_window(&self) -> Option<(&Window, impl Iterator<Item = &Hit> + '_)> {
        let open = self.open.as_ref()?;
        let w = open.decided.as_ref()?;
        Some((w, open.hits.iter().map(|h| &h.0)))
    }

    /// Hands out the open window's hits not handed out yet, in time order, without closing it:
    /// hits that come later in the window follow in another `Window` event of the same number
    /// (at the next flush, or when the window closes). Nothing happens when there are none.
    pub fn flush_window(&mut self, out: &mut impl FnMut(LiveEvent)) {
        let Some(open) = self.open.as_mut() else { return };
        let Some(w) = open.decided.as_ref() else { return };
        if open.emitted == open.hits.len() {
            return;
        }
        let hits = fresh_hits(&open.hits[open.emitted..]);
        open.emitted = open.hits.len();
        out(LiveEvent::Window {
            window: w.clone(),
            hits,
        });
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
        let eager = self.clear_of_flashes(&q);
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
        if eager {
            while self
                .waiting
                .front()
                .is_some_and(|w| (w.rise, w.channel) <= (q.rise, q.channel))
            {
                let p = self.waiting.pop_front().expect("front exists");
                self.pulse(p, out);
            }
        }
    }

    /// Whether `q` is a short pulse that no flash can take: it rose after every flash pulse
    /// seen so far ended (by the longest sync pulse and a margin, so no unseen pulse of that
    /// flash can be longer), and between the flashes each placed station's period predicts.
    /// Before any flash is placed nothing is predicted, and pulses wait as usual.
    fn clear_of_flashes(&self, q: &Pulse) -> bool {
        let (min, max) = self.sync;
        let Some(hz) = self.hz else { return false };
        if q.width as u64 >= min {
            return false;
        }
        let rise = q.rise as f64;
        let margin = EAGER_MARGIN_S * hz;
        let after_flash = |end: u64| rise > (end + max) as f64 + margin;
        if !self.group.is_empty() && !after_flash(self.group_end) {
            return false;
        }
        if self
            .waiting
            .iter()
            .any(|p| p.width as u64 >= min && !after_flash(p.rise + p.width as u64))
        {
            return false;
        }
        let mut predicted = false;
        for l in self.last_of.iter().flatten() {
            let period = l.period * hz;
            let k = ((rise - l.flash.rise) / period).floor();
            if k < 0.0 {
                return false;
            }
            let due = l.flash.rise + k * period;
            if rise <= due + max as f64 + margin || rise >= due + period - margin {
                return false;
            }
            predicted = true;
        }
        predicted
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
                        emitted: 0,
                    });
                    win = w;
                }
                _ => {
                    self.rejected.outside_window += 1;
                    return;
                }
            }
        }
        // `seconds` without borrowing `self`, whose rejection counts the call updates.
        let origin = self.origin.unwrap_or(0) as f64;
        let Some(hit) = sweep_hit(&win, &q, hz, |t| (t - origin) / hz, &mut self.rejected) else {
            return;
        };
        let Some(open) = self.open.as_mut() else { return };
        match open.hits.iter().position(|h| h.0.channel == q.channel) {
            Some(i) => {
                self.rejected.duplicate += 1;
                if i >= open.emitted && q.width > open.hits[i].1 {
                    open.hits[i] = (hit, q.width);
                }
            }
            None => open.hits.push((hit, q.width)),
        }
    }
}

/// Hits in time order (channel order at equal times), as a window hands them out.
fn fresh_hits(hits: &[(Hit, u16)]) -> Vec<Hit> {
    let mut v: Vec<Hit> = hits.iter().map(|h| h.0).collect();
    v.sort_by(|a, b| a.time.total_cmp(&b.time).then(a.channel.cmp(&b.channel)));
    v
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

    fn vector(name: &str) -> Vec<u8> {
        let path = format!("{}/../data/vectors/{name}", env!("CARGO_MANIFEST_DIR"));
        std::fs::read(path).unwrap()
    }

    /// The byte stream cut after every frame's delimiter, as a link delivers it at its slowest.
    fn frames(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
        bytes.split_inclusive(|&b| b == 0)
    }

    /// A sweep pulse is decoded when its own frame arrives, not when the stream has moved on by
    /// the longest sync pulse: after each frame, the pulses still waiting are only those next to
    /// a flash (on this one-station vector, none once the first flashes are placed).
    #[test]
    fn sweep_pulses_are_taken_when_their_frame_arrives() {
        let bytes = vector("swivel-paper-noisy/swivel-l1.lhs");
        let mut d = LiveDecoder::new();
        let (mut pushes, mut held) = (0usize, 0usize);
        for f in frames(&bytes) {
            d.push(f, &mut |_| {});
            if d.last_of[0].is_some() {
                pushes += 1;
                let min = d.sync.0;
                held += d.waiting.iter().filter(|p| (p.width as u64) < min).count();
            }
        }
        let total = crate::decode_recording(&bytes).hits.len();
        eprintln!("{held} short pulses left waiting over {pushes} frames ({total} hits)");
        assert!(pushes > total);
        assert!(held * 1000 < total, "{held} of {total}");
    }

    /// Flushing the open window after every frame hands out the same hits as closing windows at
    /// the next flash, window by window (a window flushed whole then gives no second event).
    #[test]
    fn flushing_after_every_frame_hands_out_the_same_hits() {
        for name in ["swivel-paper-noisy/swivel-l1.lhs", "swivel-paper/swivel-l2.lhs"] {
            let bytes = vector(name);
            let (closed, _) = live_hits(&bytes, 777);
            let mut d = LiveDecoder::new();
            let (mut flushed, mut events) = (Vec::new(), 0usize);
            let mut sink = |e: LiveEvent| {
                if let LiveEvent::Window { hits, .. } = e {
                    events += 1;
                    flushed.extend(hits);
                }
            };
            for f in frames(&bytes) {
                d.push(f, &mut sink);
                d.flush_window(&mut sink);
            }
            d.finish(&mut sink);
            let key = |h: &Hit| (h.window, h.channel);
            flushed.sort_by_key(key);
            let mut closed = closed;
            closed.sort_by_key(key);
            assert_eq!(flushed, closed, "{name}");
            assert!(events > closed.len() / 8, "{name}: {events} events");
        }
    }
}

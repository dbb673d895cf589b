//! One sensor input: polarity, two-flop synchroniser, glitch filter, pulse capture and a
//! one-pulse holding slot that the arbiter empties.
//!
//! The glitch filter is a symmetric run-length filter: the filtered state changes only after
//! the synchronised input has disagreed with it for `G` consecutive ticks (history.rs). Both
//! edges are therefore delayed by the same amount, which keeps widths and relative timing
//! exact.
//!
//! A channel holds no adder of its own (LUTs are what a 32-channel build runs out of; flip-flops
//! with a load enable cost none): it stamps the counter at the filter's rise (`start`) and the
//! counter's low 17 bits at its fall, and the arbiter computes the width once, after its
//! multiplexer. Only the saturation of the 16-bit width needs per-channel state: `epochs`
//! counts the cycles since the rise at which the counter's low 16 bits read zero (at most 2).
//! Two such cycles mean the pulse lasted more than 2^16 ticks (saturated, however long the
//! input was stuck); fewer mean it lasted less than 2^17, so the 17-bit difference is exact.
//!
//! In step with the software model: `model.rs` (`filter_channel`) applies the same filter to
//! the light runs and fills a slot in the cycle after the filter falls, losing the pulse if
//! the slot is still full and not granted (rules 2–4 of the behaviour contract, README.md);
//! the unit tests below and `tests/model_vs_sim.rs` hold them together.

use rust_hdl::prelude::*;

use super::history::History;

/// Largest glitch filter length: the filter keeps the last `G` samples in flip-flops and ANDs
/// them (`history.rs`); a longer filter would be a design change.
pub const MAX_GLITCH_TICKS: u32 = 16;

/// Per-channel conditioning and capture.
#[derive(LogicBlock)]
pub struct Channel {
    pub clock: Signal<In, Clock>,
    /// Synchronous reset (already synchronised).
    pub rst: Signal<In, Bit>,
    /// Raw pin, before polarity correction.
    pub pin: Signal<In, Bit>,
    /// Free-running tick counter.
    pub now: Signal<In, Bits<32>>,
    /// The counter's low 16 bits are zero in this cycle.
    pub epoch: Signal<In, Bit>,
    /// The arbiter takes the slot in this cycle.
    pub grant: Signal<In, Bit>,
    /// The slot holds a finished pulse.
    pub pending: Signal<Out, Bit>,
    /// The slot will hold a pulse in the next cycle (the arbiter registers its grant).
    pub pend_next: Signal<Out, Bit>,
    /// Counter value at the filter's rise.
    pub rise: Signal<Out, Bits<32>>,
    /// Low 17 bits of the counter at the filter's fall.
    pub fall: Signal<Out, Bits<17>>,
    /// The pulse lasted more than 2^16 ticks: its width saturates.
    pub sat: Signal<Out, Bit>,
    /// A pulse finished while the slot was still full: it is lost (strobe).
    pub lost: Signal<Out, Bit>,
    /// Filtered light state, for the activity LEDs.
    pub light: Signal<Out, Bit>,
    pub(crate) invert: Constant<Bit>,
    pub(crate) hist: History,
    pub(crate) state: DFF<Bit>,
    start: DFF<Bits<32>>,
    pub(crate) epochs: DFF<Bits<2>>,
    pub(crate) slot_valid: DFF<Bit>,
    slot_rise: DFF<Bits<32>>,
    slot_fall: DFF<Bits<17>>,
    slot_sat: DFF<Bit>,
    /// Synchronised input after polarity: light.
    seen: Signal<Local, Bit>,
    flip: Signal<Local, Bit>,
    falls: Signal<Local, Bit>,
    free: Signal<Local, Bit>,
    full_next: Signal<Local, Bit>,
}

impl Channel {
    /// `glitch_ticks` in 1..=[`MAX_GLITCH_TICKS`]; `active_high == false` inverts the pin.
    pub fn new(active_high: bool, glitch_ticks: u32) -> Self {
        assert!((1..=MAX_GLITCH_TICKS).contains(&glitch_ticks));
        Self {
            clock: Default::default(),
            rst: Default::default(),
            pin: Default::default(),
            now: Default::default(),
            epoch: Default::default(),
            grant: Default::default(),
            pending: Default::default(),
            pend_next: Default::default(),
            rise: Default::default(),
            fall: Default::default(),
            sat: Default::default(),
            lost: Default::default(),
            light: Default::default(),
            invert: Constant::new(!active_high),
            hist: History::new(glitch_ticks as usize, active_high),
            state: Default::default(),
            start: Default::default(),
            epochs: Default::default(),
            slot_valid: Default::default(),
            slot_rise: Default::default(),
            slot_fall: Default::default(),
            slot_sat: Default::default(),
            seen: Default::default(),
            flip: Default::default(),
            falls: Default::default(),
            free: Default::default(),
            full_next: Default::default(),
        }
    }
}

impl Logic for Channel {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, state, start, epochs, slot_valid, slot_rise, slot_fall, slot_sat);
        clock!(self, clock, hist);
        // The synchroniser and the filter's sample memory (history.rs); polarity is applied
        // there, after the synchroniser (free in the filter's LUT). The flops power up at 0,
        // which reads as light on an active-low input, but the top level holds reset for the
        // two edges that load the synchroniser with the real pin.
        self.hist.pin.next = self.pin.val();
        self.seen.next = self.hist.seen.val();
        self.pending.next = self.slot_valid.q.val();
        self.rise.next = self.slot_rise.q.val();
        self.fall.next = self.slot_fall.q.val();
        self.sat.next = self.slot_sat.q.val();
        self.light.next = self.state.q.val();
        // The filter flips at the next edge; a falling flip fills the slot if it is free (or
        // being granted in this cycle) and is lost otherwise.
        self.flip.next = self.hist.all_light.val();
        if self.state.q.val() {
            self.flip.next = self.hist.all_dark.val();
        }
        self.falls.next = self.flip.val() & !self.seen.val() & !self.rst.val();
        self.free.next = !self.slot_valid.q.val() | self.grant.val();
        self.lost.next = self.falls.val() & !self.free.val();
        self.full_next.next = !self.rst.val()
            & ((self.falls.val() & self.free.val()) | (self.slot_valid.q.val() & !self.grant.val()));
        self.pend_next.next = self.full_next.val();
        self.slot_valid.d.next = self.full_next.val();
        // Epochs seen while lit, saturating at 2 (the flip below overrides it at a rise).
        if self.state.q.val() & self.epoch.val() & !self.epochs.q.val().get_bit(1) {
            self.epochs.d.next = self.epochs.q.val() + 1;
        }
        if self.flip.val() {
            self.state.d.next = self.seen.val();
            if self.seen.val() {
                self.start.d.next = self.now.val();
                self.epochs.d.next = 0.into();
                if self.epoch.val() {
                    self.epochs.d.next = 1.into();
                }
            } else if self.free.val() {
                self.slot_rise.d.next = self.start.q.val();
                self.slot_fall.d.next = bit_cast::<17, 32>(self.now.val());
                self.slot_sat.d.next = self.epochs.q.val().get_bit(1);
            }
        }
        if self.rst.val() {
            self.state.d.next = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::arbiter::width;

    /// One clock period with `light` on the pin (before polarity) at this edge and the counter
    /// at `now` in the cycle before it.
    fn tick(c: &mut Channel, light: bool, now: u64, grant: bool) {
        c.pin.next = !light; // active-low
        c.now.next = now.into();
        c.epoch.next = now & 0xFFFF == 0;
        c.grant.next = grant;
        c.clock.next = Clock { clk: false };
        assert!(simulate(c, 100));
        c.clock.next = Clock { clk: true };
        assert!(simulate(c, 100));
    }

    /// Runs ticks 0..n with the counter reading k in cycle k; returns per cycle (pending, lost).
    fn run(c: &mut Channel, light: impl Fn(u64) -> bool, n: u64, grant_at: &[u64]) -> Vec<(bool, bool)> {
        c.connect_all();
        // Two reset edges, as in the top level: they load the synchroniser with the pin.
        c.rst.next = true;
        tick(c, false, 0, false);
        tick(c, false, 0, false);
        c.rst.next = false;
        let mut out = Vec::new();
        for k in 0..n {
            // The counter value in cycle k - 1 is k - 1; grant decisions are for cycle k - 1.
            tick(
                c,
                light(k),
                k.saturating_sub(1),
                grant_at.contains(&(k.saturating_sub(1))),
            );
            out.push((c.pending.val(), c.lost.val()));
        }
        out
    }

    /// (stamp at the filter's rise, width) of the pulse in the slot.
    fn slot(c: &Channel) -> (u64, u64) {
        let rise = c.rise.val().to_u64();
        (rise, width(rise, c.fall.val().to_u64(), c.sat.val()))
    }

    #[test]
    fn rise_and_width_are_exact_and_glitches_vanish() {
        let mut c = Channel::new(false, 3);
        // Light at edges 10..40 with a 2-tick dropout at 20..22, then a 2-tick glitch at 60.
        let light = |k: u64| (10..40).contains(&k) && !(20..22).contains(&k) || (60..62).contains(&k);
        let trace = run(&mut c, light, 100, &[]);
        // The filter falls in cycle 40 + 3; the slot is full from the next cycle on.
        let first = trace.iter().position(|t| t.0).unwrap();
        assert_eq!(first, 44);
        // Stamped at the filter's decision (cycle 10 + 1 + G - 1); the arbiter subtracts G - 1.
        assert_eq!(slot(&c), (13, 30));
        assert!(trace.iter().all(|t| !t.1));
    }

    #[test]
    fn full_slot_loses_the_next_pulse_and_a_grant_frees_it() {
        let mut c = Channel::new(false, 1);
        let light = |k: u64| (10..15).contains(&k) || (20..25).contains(&k) || (30..35).contains(&k);
        // Grant in cycle 27 only: the second pulse (falls in cycle 26) is lost, the third kept.
        let trace = run(&mut c, light, 50, &[27]);
        let lost: Vec<_> = trace
            .iter()
            .enumerate()
            .filter(|(_, t)| t.1)
            .map(|(k, _)| k)
            .collect();
        assert_eq!(lost, vec![26]);
        assert_eq!(slot(&c), (31, 5));
    }

    #[test]
    fn stuck_input_saturates_once_and_the_boundary_is_exact() {
        let mut c = Channel::new(false, 3);
        let trace = run(&mut c, |k| (5..70_005).contains(&k), 70_020, &[]);
        assert_eq!(trace.iter().filter(|t| t.0).count(), 70_020 - 70_009);
        assert_eq!(slot(&c), (8, 0xFFFF));
        // Widths around 2^16 with the epoch boundary inside the pulse.
        for len in [65_534u64, 65_535, 65_536, 65_537] {
            let mut c = Channel::new(false, 3);
            run(&mut c, |k| (100..100 + len).contains(&k), 100 + len + 10, &[]);
            assert_eq!(slot(&c), (103, len.min(0xFFFF)), "len {len}");
        }
    }
}

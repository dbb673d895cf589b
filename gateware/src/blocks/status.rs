//! The STATUS scheduler: raises a request at every STATUS rollover of the counter (cycle 0
//! after reset, then every 2^STATUS_PERIOD_BITS ticks), holds it until the framer takes it,
//! and keeps the request's `now` and `dropped` for the frame.
//!
//! Why registers, not the live values: the frame must carry the counter and the drop count of
//! the cycle the request was raised, while the framer reads them (in place, byte by byte) up to
//! a frame time later. They hold still until the next request, 2^STATUS_PERIOD_BITS ticks on,
//! and `params::MAX_DIVISOR` keeps a STATUS frame well inside that. A request is never
//! dropped: it waits, and the framer sends it before any pulse.
//!
//! In step with the software model: `model.rs` queues a request at every multiple of the
//! period, visible to the framer from the next cycle, with `now` = the request's cycle and
//! `dropped` = the drops of all earlier cycles (rule 7 of the behaviour contract, README.md);
//! `tests/model_vs_sim.rs` holds them together across a rollover with drops.

use rust_hdl::prelude::*;

#[derive(LogicBlock, Default)]
pub struct StatusScheduler {
    pub clock: Signal<In, Clock>,
    pub rst: Signal<In, Bit>,
    /// The counter's STATUS bits roll over in this cycle (`Ticker::status_rollover`).
    pub rollover: Signal<In, Bit>,
    /// The tick counter.
    pub now: Signal<In, Bits<32>>,
    /// Drops of all earlier cycles (`DropCounter::dropped`).
    pub dropped: Signal<In, Bits<32>>,
    /// Strobe from the framer: it took the pending request.
    pub take: Signal<In, Bit>,
    /// A request waits for the framer.
    pub pending: Signal<Out, Bit>,
    /// `now` and `dropped` of the latest request.
    pub request_now: Signal<Out, Bits<32>>,
    pub request_dropped: Signal<Out, Bits<32>>,
    pub(crate) waiting: DFF<Bit>,
    held_now: DFF<Bits<32>>,
    held_dropped: DFF<Bits<32>>,
}

impl Logic for StatusScheduler {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, waiting, held_now, held_dropped);
        self.pending.next = self.waiting.q.val();
        self.request_now.next = self.held_now.q.val();
        self.request_dropped.next = self.held_dropped.q.val();
        if self.take.val() {
            self.waiting.d.next = false;
        }
        if self.rollover.val() & !self.rst.val() {
            self.waiting.d.next = true;
            self.held_now.d.next = self.now.val();
            self.held_dropped.d.next = self.dropped.val();
        }
        if self.rst.val() {
            self.waiting.d.next = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period with these inputs in the cycle before the edge; returns
    /// (pending, request_now, request_dropped) in the cycle after it.
    fn tick(s: &mut StatusScheduler, rst: bool, rollover: bool, now: u64, take: bool) -> (bool, u64, u64) {
        s.rst.next = rst;
        s.rollover.next = rollover;
        s.now.next = now.into();
        s.dropped.next = (now / 10).into();
        s.take.next = take;
        s.clock.next = Clock { clk: false };
        assert!(simulate(s, 100));
        s.clock.next = Clock { clk: true };
        assert!(simulate(s, 100));
        (
            s.pending.val(),
            s.request_now.val().to_u64(),
            s.request_dropped.val().to_u64(),
        )
    }

    #[test]
    fn a_request_waits_until_taken_and_keeps_its_fields() {
        let mut s = StatusScheduler::default();
        s.connect_all();
        assert!(!tick(&mut s, true, false, 0, false).0);
        // Raised in cycle 0, visible from cycle 1.
        assert_eq!(tick(&mut s, false, true, 0, false), (true, 0, 0));
        // The fields hold while the counter runs on; taking it clears the request only.
        assert_eq!(tick(&mut s, false, false, 1, false), (true, 0, 0));
        assert_eq!(tick(&mut s, false, false, 2, true), (false, 0, 0));
        assert_eq!(tick(&mut s, false, false, 3, false), (false, 0, 0));
        // The next rollover: new fields.
        assert_eq!(tick(&mut s, false, true, 1000, false), (true, 1000, 100));
        // A take and a new request in the same cycle: the new one waits.
        assert_eq!(tick(&mut s, false, true, 2000, true), (true, 2000, 200));
    }

    #[test]
    fn reset_clears_and_raises_nothing() {
        let mut s = StatusScheduler::default();
        s.connect_all();
        tick(&mut s, false, true, 50, false);
        assert!(s.pending.val());
        // In reset a rollover (the counter reads 0 throughout) raises nothing.
        assert!(!tick(&mut s, true, true, 0, false).0);
        assert!(!tick(&mut s, true, true, 0, false).0);
        // The first cycle out of reset is a rollover again.
        assert_eq!(tick(&mut s, false, true, 0, false), (true, 0, 0));
    }
}

//! Reset synchroniser: KEY0 (`reset_n`, low while pressed) through two flip-flops into the
//! synchronous reset `rst` that every other block takes.
//!
//! Why: the key is asynchronous to the clock. Two flops keep a metastable first sample away
//! from the logic and give every block the same reset cycles. The flops power up at 0
//! (rust-hdl's `DFF`, and the `initial` value Quartus loads), so the FPGA starts in reset: with
//! `reset_n` high from power-up, edge −1 clocks the first flop, edge 0 the second, and cycle 0
//! is the first cycle out of reset. `reset_n` low at edges `a..b` holds `rst` high in cycles
//! `a + 1 ..= b`.
//!
//! In step with the software model: `model.rs` counts ticks from that first cycle out of reset
//! (rule 1 of the behaviour contract in README.md), which is why the stepping loop
//! (`harness.rs`) simulates edge −1 before tick 0; `tests/stress.rs` checks a reset mid-run.

use rust_hdl::prelude::*;

#[derive(LogicBlock, Default)]
pub struct ResetSync {
    pub clock: Signal<In, Clock>,
    /// KEY0, low while pressed.
    pub reset_n: Signal<In, Bit>,
    /// Synchronous reset, high in reset.
    pub rst: Signal<Out, Bit>,
    first: DFF<Bit>,
    second: DFF<Bit>,
}

impl Logic for ResetSync {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, first, second);
        self.first.d.next = self.reset_n.val();
        self.second.d.next = self.first.q.val();
        self.rst.next = !self.second.q.val();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period with `reset_n` at the edge; returns `rst` in the cycle after it.
    fn tick(r: &mut ResetSync, reset_n: bool) -> bool {
        r.reset_n.next = reset_n;
        r.clock.next = Clock { clk: false };
        assert!(simulate(r, 100));
        r.clock.next = Clock { clk: true };
        assert!(simulate(r, 100));
        r.rst.val()
    }

    #[test]
    fn starts_in_reset_and_delays_the_key_by_one_cycle() {
        let mut r = ResetSync::default();
        r.connect_all();
        assert!(simulate(&mut r, 100));
        // Power-up: in reset before any edge.
        assert!(r.rst.val());
        // Edge -1 and edge 0 with the key released: cycle -1 still in reset, cycle 0 out.
        assert!(tick(&mut r, true));
        assert!(!tick(&mut r, true));
        // Edges 1..=10 with the key pressed at edges 4..7: rst in cycles 5..=7.
        let trace: Vec<bool> = (1..=10).map(|k| tick(&mut r, !(4..7).contains(&k))).collect();
        let high: Vec<u64> = (1..=10).filter(|&k| trace[k as usize - 1]).collect();
        assert_eq!(high, vec![5, 6, 7]);
    }
}

//! The arbiter's grant: the lowest-numbered channel whose slot will be full in the next cycle,
//! as a one-hot vector, registered.
//!
//! Why registered and a cycle ahead: the priority chain (`x & -x` over up to 32 bits) then
//! ends at a flip-flop instead of feeding the select lines of the arbiter's multiplexer, which
//! stays a plain AND-OR (`arbiter.rs`). The channel granted in a cycle is the same as if the
//! grant were computed in that cycle from the slots themselves.
//!
//! In step with the software model: `model.rs` takes, in every cycle in which some slot is
//! full, the lowest-numbered such channel (rule 5 of the behaviour contract, README.md);
//! `tests/stress.rs` checks that a flash on 32 channels leaves in channel order.

use rust_hdl::prelude::*;

#[derive(LogicBlock, Default)]
pub struct Grant {
    pub clock: Signal<In, Clock>,
    /// Per channel: the slot will hold a pulse in the next cycle (`Channel::pend_next`,
    /// packed by `Gather`).
    pub full_next: Signal<In, Bits<32>>,
    /// One-hot: the channel granted in this cycle (zero when no slot is full).
    pub grant: Signal<Out, Bits<32>>,
    lowest: DFF<Bits<32>>,
}

impl Logic for Grant {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, lowest);
        self.grant.next = self.lowest.q.val();
        self.lowest.d.next = self.full_next.val() & (!self.full_next.val() + 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period with `full_next` before the edge; returns the grant after it.
    fn tick(g: &mut Grant, full_next: u64) -> u64 {
        g.full_next.next = full_next.into();
        g.clock.next = Clock { clk: false };
        assert!(simulate(g, 100));
        g.clock.next = Clock { clk: true };
        assert!(simulate(g, 100));
        g.grant.val().to_u64()
    }

    #[test]
    fn grants_the_lowest_full_slot_one_cycle_later() {
        let mut g = Grant::default();
        g.connect_all();
        assert_eq!(tick(&mut g, 0), 0);
        assert_eq!(tick(&mut g, 0b1011_0100), 0b100);
        // A flash on every channel drains in channel order, one per cycle.
        let mut full = 0xFFFF_FFFFu64;
        for c in 0..32 {
            assert_eq!(tick(&mut g, full), 1 << c);
            full &= !(1 << c);
        }
        assert_eq!(tick(&mut g, full), 0);
        assert_eq!(tick(&mut g, 1 << 31), 1 << 31);
    }
}

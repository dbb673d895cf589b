//! The drop counter: pulses lost since reset, saturating at 2^32 − 1, for the STATUS frame's
//! `dropped` field, and a flag that latches the first drop for the overflow LED.
//!
//! A pulse is lost in one of two places, both counted in the cycle they happen: a channel's
//! slot still held a pulse when the next one ended (`lost_count`, the number of such channels
//! in this cycle, from `Gather::count`), or the FIFO was full when the arbiter offered a pulse
//! (`rejected`). The addend is at most N + 1, so the 32-bit sum wrapped iff bit 31 fell: that
//! one test replaces a second 32-bit comparator for the saturation.
//!
//! In step with the software model: `model.rs` keeps the cycle of every drop and reports, in a
//! STATUS requested in cycle r, the drops of all cycles before r (rules 4, 5 and 7 of the
//! behaviour contract, README.md); this block's `dropped` in cycle r is exactly that count.
//! `tests/stress.rs` checks pulses in = pulses out + `dropped` under sustained overload.

use rust_hdl::prelude::*;

#[derive(LogicBlock)]
pub struct DropCounter {
    pub clock: Signal<In, Clock>,
    pub rst: Signal<In, Bit>,
    /// Channels whose pulse was lost in their slot in this cycle.
    pub lost_count: Signal<In, Bits<8>>,
    /// The FIFO refused the granted pulse in this cycle.
    pub rejected: Signal<In, Bit>,
    /// Pulses dropped in all earlier cycles since reset, saturating.
    pub dropped: Signal<Out, Bits<32>>,
    /// Some pulse was dropped since reset (latched: the overflow LED).
    pub any_dropped: Signal<Out, Bit>,
    saturated: Constant<Bits<32>>,
    pub(crate) count: DFF<Bits<32>>,
    latched: DFF<Bit>,
    /// Drops in this cycle.
    new_drops: Signal<Local, Bits<32>>,
    sum: Signal<Local, Bits<32>>,
}

impl Default for DropCounter {
    fn default() -> Self {
        Self {
            clock: Default::default(),
            rst: Default::default(),
            lost_count: Default::default(),
            rejected: Default::default(),
            dropped: Default::default(),
            any_dropped: Default::default(),
            saturated: Constant::new(0xFFFF_FFFF_u64.into()),
            count: Default::default(),
            latched: Default::default(),
            new_drops: Default::default(),
            sum: Default::default(),
        }
    }
}

impl Logic for DropCounter {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, count, latched);
        self.dropped.next = self.count.q.val();
        self.any_dropped.next = self.latched.q.val();
        self.new_drops.next = bit_cast::<32, 8>(self.lost_count.val()) + self.rejected.val();
        self.sum.next = self.count.q.val() + self.new_drops.val();
        self.count.d.next = self.sum.val();
        if self.count.q.val().get_bit(31) & !self.sum.val().get_bit(31) {
            self.count.d.next = self.saturated.val();
        }
        if self.new_drops.val().any() {
            self.latched.d.next = true;
        }
        if self.rst.val() {
            self.count.d.next = 0.into();
            self.latched.d.next = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period with these drops in the cycle before the edge; returns
    /// (dropped, any_dropped) in the cycle after it.
    fn tick(d: &mut DropCounter, rst: bool, lost: u64, rejected: bool) -> (u64, bool) {
        d.rst.next = rst;
        d.lost_count.next = lost.into();
        d.rejected.next = rejected;
        d.clock.next = Clock { clk: false };
        assert!(simulate(d, 100));
        d.clock.next = Clock { clk: true };
        assert!(simulate(d, 100));
        (d.dropped.val().to_u64(), d.any_dropped.val())
    }

    #[test]
    fn counts_both_causes_from_the_next_cycle_and_reset_clears() {
        let mut d = DropCounter::default();
        d.connect_all();
        assert_eq!(tick(&mut d, true, 0, false), (0, false));
        assert_eq!(tick(&mut d, false, 0, false), (0, false));
        assert_eq!(tick(&mut d, false, 0, true), (1, true));
        assert_eq!(tick(&mut d, false, 3, true), (5, true));
        assert_eq!(tick(&mut d, false, 32, false), (37, true));
        assert_eq!(tick(&mut d, false, 0, false), (37, true));
        // Reset wins over drops in the same cycle.
        assert_eq!(tick(&mut d, true, 2, true), (0, false));
        assert_eq!(tick(&mut d, false, 0, false), (0, false));
    }

    #[test]
    fn saturates_instead_of_wrapping() {
        let mut d = DropCounter::default();
        d.connect_all();
        tick(&mut d, true, 0, false);
        d.count.q.next = (0xFFFF_FFFF_u64 - 3).into();
        assert!(simulate(&mut d, 100));
        assert_eq!(tick(&mut d, false, 2, false).0, 0xFFFF_FFFF - 1);
        assert_eq!(tick(&mut d, false, 1, true).0, 0xFFFF_FFFF);
        assert_eq!(tick(&mut d, false, 32, true).0, 0xFFFF_FFFF);
        assert_eq!(tick(&mut d, false, 0, false).0, 0xFFFF_FFFF);
        // Bit 31 set without a wrap is no saturation.
        d.count.q.next = 0x8000_0000_u64.into();
        assert!(simulate(&mut d, 100));
        assert_eq!(tick(&mut d, false, 4, false).0, 0x8000_0004);
    }
}

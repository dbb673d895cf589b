//! The pulse FIFO: two block RAMs (rise stamp, and channel ‖ width) behind one pair of
//! pointers, which takes the arbiter's pulse unless it is full and is flushed by reset.
//!
//! rust-hdl's `SynchronousFIFO` holds one word, and a single 56-bit word would fall out of
//! rust-hdl's fast 32-bit representation; two FIFOs side by side duplicate the pointer and
//! flag logic. This block reuses rust-hdl's FIFO read and write logic once and drives both
//! RAMs from it, so its timing is exactly `SynchronousFIFO`'s (first-word fall through; a
//! write in cycle w is visible from cycle w + 2).
//!
//! A pulse offered (`push`) while the FIFO is full is refused (`rejected`, counted by
//! `drops.rs`). rust-hdl's FIFO logic has no reset, so reset pops one pulse per cycle: a press
//! of KEY0 lasts far longer than the deepest FIFO, and stamps from before a reset belong to the
//! old counter and must not follow the new STATUS.
//!
//! In step with the software model: `model.rs` holds the pulses in a queue of 2^F, counts
//! writes of earlier cycles minus reads of earlier cycles for "full", and lets the framer see
//! a write `FIFO_LATENCY` = 2 cycles later (rules 5 and 6 of the behaviour contract,
//! README.md); `tests/stress.rs` overflows it.

use rust_hdl::prelude::*;
use rust_hdl::widgets::fifo::fifo_logic::{FIFOReadLogic, FIFOWriteLogic};
use rust_hdl::widgets::ramrom::ram::RAM;

#[derive(LogicBlock, Default)]
pub struct PulseFifo<const N: usize, const NP1: usize> {
    pub clock: Signal<In, Clock>,
    /// Synchronous reset: flush.
    pub rst: Signal<In, Bit>,
    /// Pop the head (first-word fall-through).
    pub read: Signal<In, Bit>,
    pub rise_out: Signal<Out, Bits<32>>,
    pub meta_out: Signal<Out, Bits<24>>,
    pub empty: Signal<Out, Bit>,
    /// A pulse is offered in this cycle: written unless the FIFO is full.
    pub push: Signal<In, Bit>,
    pub rise_in: Signal<In, Bits<32>>,
    pub meta_in: Signal<In, Bits<24>>,
    /// The pulse offered in this cycle found the FIFO full: it is dropped.
    pub rejected: Signal<Out, Bit>,
    ram_rise: RAM<Bits<32>, N>,
    ram_meta: RAM<Bits<24>, N>,
    read_logic: FIFOReadLogic<Bits<32>, N, NP1, 1>,
    write_logic: FIFOWriteLogic<Bits<32>, N, NP1, 1>,
}

impl<const N: usize, const NP1: usize> Logic for PulseFifo<N, NP1> {
    #[hdl_gen]
    fn update(&mut self) {
        clock!(self, clock, read_logic, write_logic);
        self.read_logic.read.next = self.read.val() | (self.rst.val() & !self.read_logic.empty.val());
        self.empty.next = self.read_logic.empty.val();
        self.rise_out.next = self.read_logic.data_out.val();
        self.meta_out.next = self.ram_meta.read_data.val();
        self.write_logic.write.next = self.push.val() & !self.write_logic.full.val();
        self.rejected.next = self.push.val() & self.write_logic.full.val();
        self.write_logic.data_in.next = self.rise_in.val();
        self.ram_rise.write_clock.next = self.clock.val();
        self.ram_rise.write_enable.next = self.write_logic.ram_write_enable.val();
        self.ram_rise.write_address.next = self.write_logic.ram_write_address.val();
        self.ram_rise.write_data.next = self.write_logic.ram_write_data.val();
        self.ram_rise.read_clock.next = self.clock.val();
        self.ram_rise.read_address.next = self.read_logic.ram_read_address.val();
        self.read_logic.ram_read_data.next = self.ram_rise.read_data.val();
        self.ram_meta.write_clock.next = self.clock.val();
        self.ram_meta.write_enable.next = self.write_logic.ram_write_enable.val();
        self.ram_meta.write_address.next = self.write_logic.ram_write_address.val();
        self.ram_meta.write_data.next = self.meta_in.val();
        self.ram_meta.read_clock.next = self.clock.val();
        self.ram_meta.read_address.next = self.read_logic.ram_read_address.val();
        self.read_logic.write_address_delayed.next = self.write_logic.write_address_delayed.val();
        self.write_logic.read_address.next = self.read_logic.read_address_out.val();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period with these inputs in the cycle before the edge.
    fn tick(f: &mut PulseFifo<4, 5>, rst: bool, push: Option<u64>, read: bool) {
        f.rst.next = rst;
        f.push.next = push.is_some();
        f.rise_in.next = push.unwrap_or(0).into();
        f.meta_in.next = (push.unwrap_or(0) & 0xFF_FFFF).into();
        f.read.next = read;
        f.clock.next = Clock { clk: false };
        assert!(simulate(f, 100));
        f.clock.next = Clock { clk: true };
        assert!(simulate(f, 100));
        // Inputs as the next cycle starts: nothing offered.
        f.push.next = false;
        f.read.next = false;
        assert!(simulate(f, 100));
    }

    #[test]
    fn a_write_shows_two_cycles_later_and_a_full_fifo_refuses() {
        let mut f = PulseFifo::<4, 5>::default();
        f.connect_all();
        assert!(simulate(&mut f, 100));
        assert!(f.empty.val());
        // Written in cycle 0 (the edge ending it), visible from cycle 2 (first word falls through).
        tick(&mut f, false, Some(0x1234_5678), false);
        assert!(f.empty.val());
        tick(&mut f, false, None, false);
        assert!(!f.empty.val());
        assert_eq!(f.rise_out.val().to_u64(), 0x1234_5678);
        assert_eq!(f.meta_out.val().to_u64(), 0x34_5678);
        // Fill to 16; the 17th offer is refused in its own cycle.
        for k in 1..16u64 {
            f.push.next = true;
            assert!(simulate(&mut f, 100));
            assert!(!f.rejected.val(), "pulse {k}");
            tick(&mut f, false, Some(k), false);
        }
        f.push.next = true;
        assert!(simulate(&mut f, 100));
        assert!(f.rejected.val());
        tick(&mut f, false, Some(99), false);
        // First in, first out: the head and then 1..16, the refused one never.
        let mut out = Vec::new();
        while !f.empty.val() {
            out.push(f.rise_out.val().to_u64());
            tick(&mut f, false, None, true);
        }
        let want: Vec<u64> = std::iter::once(0x1234_5678).chain(1..16).collect();
        assert_eq!(out, want);
    }

    #[test]
    fn reset_flushes_one_pulse_per_cycle() {
        let mut f = PulseFifo::<4, 5>::default();
        f.connect_all();
        for k in 0..5 {
            tick(&mut f, false, Some(k), false);
        }
        tick(&mut f, false, None, false);
        assert!(!f.empty.val());
        let mut cycles = 0;
        while !f.empty.val() {
            tick(&mut f, true, None, false);
            cycles += 1;
        }
        assert_eq!(cycles, 5);
        // Reset with an empty FIFO pops nothing (no underflow).
        tick(&mut f, true, None, false);
        tick(&mut f, false, Some(42), false);
        tick(&mut f, false, None, false);
        assert_eq!(f.rise_out.val().to_u64(), 42);
    }
}

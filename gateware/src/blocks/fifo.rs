//! The pulse FIFO: two block RAMs (rise stamp, and channel ‖ width) behind one pair of
//! pointers.
//!
//! rust-hdl's `SynchronousFIFO` holds one word, and a single 56-bit word would fall out of
//! rust-hdl's fast 32-bit representation; two FIFOs side by side duplicated the pointer and
//! flag logic (about 50 LUTs). This block reuses rust-hdl's FIFO read and write logic once and
//! drives both RAMs from it, so its timing is exactly `SynchronousFIFO`'s (first-word fall
//! through; a write in cycle w is visible from cycle w + 2).

use rust_hdl::prelude::*;
use rust_hdl::widgets::fifo::fifo_logic::{FIFOReadLogic, FIFOWriteLogic};
use rust_hdl::widgets::ramrom::ram::RAM;

#[derive(LogicBlock, Default)]
pub struct PulseFifo<const N: usize, const NP1: usize> {
    pub clock: Signal<In, Clock>,
    /// Pop the head (first-word fall-through).
    pub read: Signal<In, Bit>,
    pub rise_out: Signal<Out, Bits<32>>,
    pub meta_out: Signal<Out, Bits<24>>,
    pub empty: Signal<Out, Bit>,
    pub write: Signal<In, Bit>,
    pub rise_in: Signal<In, Bits<32>>,
    pub meta_in: Signal<In, Bits<24>>,
    pub full: Signal<Out, Bit>,
    ram_rise: RAM<Bits<32>, N>,
    ram_meta: RAM<Bits<24>, N>,
    read_logic: FIFOReadLogic<Bits<32>, N, NP1, 1>,
    write_logic: FIFOWriteLogic<Bits<32>, N, NP1, 1>,
}

impl<const N: usize, const NP1: usize> Logic for PulseFifo<N, NP1> {
    #[hdl_gen]
    fn update(&mut self) {
        clock!(self, clock, read_logic, write_logic);
        self.read_logic.read.next = self.read.val();
        self.empty.next = self.read_logic.empty.val();
        self.rise_out.next = self.read_logic.data_out.val();
        self.meta_out.next = self.ram_meta.read_data.val();
        self.full.next = self.write_logic.full.val();
        self.write_logic.write.next = self.write.val();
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

//! UART transmitter, 8N1, LSB first, idle high.
//!
//! `ready` is also high in the last tick of a stop bit, so a byte offered then starts right
//! after it: back-to-back bytes are exactly `10 × divisor` ticks apart, which keeps the byte
//! timing of the software model a simple sum.
//!
//! In step with the software model: `model.rs` places each byte of a frame 10 × divisor ticks
//! after the one before and counts a byte as sent when its stop bit ends (rules 9 and 10 of
//! the behaviour contract, README.md); the unit test below checks the line waveform.

use rust_hdl::prelude::*;

#[derive(LogicBlock)]
pub struct UartTx {
    pub clock: Signal<In, Clock>,
    pub rst: Signal<In, Bit>,
    /// Take `data` in this cycle (only honoured while `ready`).
    pub start: Signal<In, Bit>,
    pub data: Signal<In, Bits<8>>,
    pub ready: Signal<Out, Bit>,
    pub tx: Signal<Out, Bit>,
    pub(crate) divisor_last: Constant<Bits<16>>,
    pub(crate) busy: DFF<Bit>,
    /// Low while the line is driven low; registered so `tx` has no glitches.
    pub(crate) line_low: DFF<Bit>,
    /// Remaining data bits, then the stop bit, LSB first.
    pub(crate) shift: DFF<Bits<9>>,
    pub(crate) baud: DFF<Bits<16>>,
    pub(crate) bit_index: DFF<Bits<4>>,
    last_tick: Signal<Local, Bit>,
}

impl UartTx {
    pub fn new(divisor: u32) -> Self {
        assert!((2..=65_535).contains(&divisor));
        Self {
            clock: Default::default(),
            rst: Default::default(),
            start: Default::default(),
            data: Default::default(),
            ready: Default::default(),
            tx: Default::default(),
            divisor_last: Constant::new(((divisor - 1) as u64).into()),
            busy: Default::default(),
            line_low: Default::default(),
            shift: Default::default(),
            baud: Default::default(),
            bit_index: Default::default(),
            last_tick: Default::default(),
        }
    }
}

impl Logic for UartTx {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, busy, line_low, shift, baud, bit_index);
        self.tx.next = !self.line_low.q.val();
        self.last_tick.next = self.baud.q.val() == self.divisor_last.val();
        self.ready.next = !self.busy.q.val() | (self.last_tick.val() & (self.bit_index.q.val() == 9));
        if self.busy.q.val() {
            if self.last_tick.val() {
                self.baud.d.next = 0.into();
                self.bit_index.d.next = self.bit_index.q.val() + 1;
                if self.bit_index.q.val() == 9 {
                    self.busy.d.next = false;
                    self.line_low.d.next = false;
                } else {
                    self.line_low.d.next = !self.shift.q.val().get_bit(0);
                    self.shift.d.next = self.shift.q.val() >> 1;
                }
            } else {
                self.baud.d.next = self.baud.q.val() + 1;
            }
        }
        if self.start.val() & self.ready.val() {
            self.busy.d.next = true;
            self.line_low.d.next = true;
            self.shift.d.next = bit_cast::<9, 8>(self.data.val()) | 256;
            self.baud.d.next = 0.into();
            self.bit_index.d.next = 0.into();
        }
        if self.rst.val() {
            self.busy.d.next = false;
            self.line_low.d.next = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period; returns (tx, ready) as seen in the cycle after the edge.
    fn tick(u: &mut UartTx, start: bool, data: u8) -> (bool, bool) {
        u.start.next = start;
        u.data.next = (data as u64).into();
        u.clock.next = Clock { clk: false };
        assert!(simulate(u, 100));
        u.clock.next = Clock { clk: true };
        assert!(simulate(u, 100));
        (u.tx.val(), u.ready.val())
    }

    #[test]
    fn sends_8n1_lsb_first_back_to_back() {
        let d = 4;
        let mut u = UartTx::new(d);
        u.connect_all();
        tick(&mut u, false, 0);
        assert!(u.ready.val() && u.tx.val());
        // Accept 0xA5 in this cycle (ready, start): the start bit begins in the next cycle.
        let mut line = Vec::new();
        let mut ready = Vec::new();
        let mut first = true;
        for _ in 0..(2 * 10 * d + 4) {
            let want_start = u.ready.val();
            let (tx, r) = tick(&mut u, want_start, if first { 0xA5 } else { 0x3C });
            if want_start {
                first = false;
            }
            line.push(tx);
            ready.push(r);
        }
        let bits = |byte: u8| {
            let mut v = vec![false];
            v.extend((0..8).map(|i| byte >> i & 1 == 1));
            v.push(true);
            v.into_iter()
                .flat_map(|b| std::iter::repeat_n(b, d as usize))
                .collect::<Vec<_>>()
        };
        let mut want = bits(0xA5);
        want.extend(bits(0x3C));
        assert_eq!(&line[..want.len()], &want[..]);
        // Ready only in the last stop-bit cycle while busy.
        assert!(ready[10 * d as usize - 1]);
        assert!(!ready[10 * d as usize - 2]);
    }
}

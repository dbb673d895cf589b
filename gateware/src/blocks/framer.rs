//! Streaming framer: one PULSE or STATUS frame at a time, `COBS(payload ‖ crc8) ‖ 0x00`, one
//! byte per UART slot.
//!
//! Fixed-length phases keep the timing independent of the data: a 16-cycle CRC pass over the
//! payload (which also notes every zero byte), one cycle to add the CRC's own zero flag and
//! the end marker, then the bytes. A COBS code is the distance to the next zero, found by a
//! one-hot priority pick over the zero flags, so no lookahead buffer or scan is needed.

use rust_hdl::prelude::*;

#[derive(Copy, Clone, PartialEq, Eq, Debug, LogicState)]
pub enum FramerState {
    Idle,
    Crc,
    Fin,
    Emit,
}

/// CRC-8/SMBUS (poly 0x07) of one byte from a zero register, bit by bit.
const fn crc8_table(x: u8) -> u8 {
    let mut c = x;
    let mut i = 0;
    while i < 8 {
        c = if c & 0x80 != 0 { (c << 1) ^ 0x07 } else { c << 1 };
        i += 1;
    }
    c
}

/// The table is linear over GF(2): bit `b` of `table(x)` is the parity of `x & mask(b)`.
fn crc_mask(b: u32) -> u64 {
    (0..8)
        .filter(|j| crc8_table(1 << j) >> b & 1 == 1)
        .map(|j| 1u64 << j)
        .sum()
}

/// Positions 0..17 whose index has bit `b` set (one-hot → binary).
fn index_mask(b: u32) -> u64 {
    (0..17u64).filter(|j| j >> b & 1 == 1).map(|j| 1u64 << j).sum()
}

#[derive(LogicBlock)]
pub struct Framer {
    pub clock: Signal<In, Clock>,
    pub rst: Signal<In, Bit>,
    pub status_pending: Signal<In, Bit>,
    pub status_now: Signal<In, Bits<32>>,
    pub status_dropped: Signal<In, Bits<32>>,
    /// Strobe: the pending STATUS was taken.
    pub status_take: Signal<Out, Bit>,
    pub fifo_empty: Signal<In, Bit>,
    pub fifo_rise: Signal<In, Bits<32>>,
    /// `channel << 16 | width`.
    pub fifo_meta: Signal<In, Bits<24>>,
    /// Strobe: pop the FIFO head (first-word fall-through).
    pub fifo_read: Signal<Out, Bit>,
    pub uart_ready: Signal<In, Bit>,
    pub uart_start: Signal<Out, Bit>,
    pub uart_data: Signal<Out, Bits<8>>,
    sensors: Constant<Bits<8>>,
    crc_m0: Constant<Bits<8>>,
    crc_m1: Constant<Bits<8>>,
    crc_m2: Constant<Bits<8>>,
    crc_m3: Constant<Bits<8>>,
    crc_m4: Constant<Bits<8>>,
    crc_m5: Constant<Bits<8>>,
    crc_m6: Constant<Bits<8>>,
    crc_m7: Constant<Bits<8>>,
    ix_m0: Constant<Bits<17>>,
    ix_m1: Constant<Bits<17>>,
    ix_m2: Constant<Bits<17>>,
    ix_m3: Constant<Bits<17>>,
    ix_m4: Constant<Bits<17>>,
    pub(crate) state: DFF<FramerState>,
    /// A delimiter is owed: set by reset, cleared when the UART takes it.
    pub(crate) lead: DFF<Bit>,
    is_status: DFF<Bit>,
    a0: DFF<Bits<8>>,
    a1: DFF<Bits<8>>,
    a2: DFF<Bits<8>>,
    a3: DFF<Bits<8>>,
    b0: DFF<Bits<8>>,
    b1: DFF<Bits<8>>,
    c0: Constant<Bits<8>>,
    c1: Constant<Bits<8>>,
    c2: Constant<Bits<8>>,
    c3: Constant<Bits<8>>,
    zero8: Constant<Bits<8>>,
    zero5: Constant<Bits<5>>,
    ch: DFF<Bits<8>>,
    idx: DFF<Bits<5>>,
    crc: DFF<Bits<8>>,
    /// Zero flags of payload ‖ crc, plus the end marker at index `len`.
    zm: DFF<Bits<17>>,
    /// `zm` without the positions already sent: its lowest set bit ends the current block.
    zrest: DFF<Bits<17>>,
    /// Next output position: 0..=len are COBS bytes, len + 1 the delimiter.
    o: DFF<Bits<5>>,
    sel: Signal<Local, Bits<5>>,
    pb: Signal<Local, Bits<8>>,
    x: Signal<Local, Bits<8>>,
    crc_next: Signal<Local, Bits<8>>,
    onehot: Signal<Local, Bits<17>>,
    fidx: Signal<Local, Bits<5>>,
    code: Signal<Local, Bits<8>>,
    len: Signal<Local, Bits<5>>,
}

impl Framer {
    pub fn new(clock_hz: u32, sensors: u8) -> Self {
        let c8 = |b| Constant::new(crc_mask(b).into());
        let c17 = |v: u64| Constant::new(v.into());
        Self {
            clock: Default::default(),
            rst: Default::default(),
            status_pending: Default::default(),
            status_now: Default::default(),
            status_dropped: Default::default(),
            status_take: Default::default(),
            fifo_empty: Default::default(),
            fifo_rise: Default::default(),
            fifo_meta: Default::default(),
            fifo_read: Default::default(),
            uart_ready: Default::default(),
            uart_start: Default::default(),
            uart_data: Default::default(),
            sensors: Constant::new((sensors as u64).into()),
            crc_m0: c8(0),
            crc_m1: c8(1),
            crc_m2: c8(2),
            crc_m3: c8(3),
            crc_m4: c8(4),
            crc_m5: c8(5),
            crc_m6: c8(6),
            crc_m7: c8(7),
            ix_m0: c17(index_mask(0)),
            ix_m1: c17(index_mask(1)),
            ix_m2: c17(index_mask(2)),
            ix_m3: c17(index_mask(3)),
            ix_m4: c17(index_mask(4)),
            state: Default::default(),
            lead: Default::default(),
            is_status: Default::default(),
            a0: Default::default(),
            a1: Default::default(),
            a2: Default::default(),
            a3: Default::default(),
            b0: Default::default(),
            b1: Default::default(),
            c0: Constant::new((clock_hz as u64 & 0xFF).into()),
            c1: Constant::new((clock_hz as u64 >> 8 & 0xFF).into()),
            c2: Constant::new((clock_hz as u64 >> 16 & 0xFF).into()),
            c3: Constant::new((clock_hz as u64 >> 24).into()),
            zero8: Constant::new(0u64.into()),
            zero5: Constant::new(0u64.into()),
            ch: Default::default(),
            idx: Default::default(),
            crc: Default::default(),
            zm: Default::default(),
            zrest: Default::default(),
            o: Default::default(),
            sel: Default::default(),
            pb: Default::default(),
            x: Default::default(),
            crc_next: Default::default(),
            onehot: Default::default(),
            fidx: Default::default(),
            code: Default::default(),
            len: Default::default(),
        }
    }
}

impl Logic for Framer {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, state, is_status, lead, a0, a1, a2, a3, b0, b1, ch, idx, crc, zm, zrest, o);
        self.status_take.next = false;
        self.fifo_read.next = false;
        self.uart_start.next = false;
        // Bytes of payload ‖ crc.
        self.len.next = 9.into();
        if self.is_status.q.val() {
            self.len.next = 16.into();
        }
        // The payload byte at `sel`, and the CRC once the pass is over.
        self.sel.next = self.idx.q.val();
        if self.state.q.val() == FramerState::Emit {
            self.sel.next = self.o.q.val() - 1;
        }
        self.pb.next = self.crc.q.val();
        if self.is_status.q.val() {
            match self.sel.val().index() {
                0 => self.pb.next = 2.into(),
                1 => self.pb.next = self.status_now.val().get_bits::<8>(0),
                2 => self.pb.next = self.status_now.val().get_bits::<8>(8),
                3 => self.pb.next = self.status_now.val().get_bits::<8>(16),
                4 => self.pb.next = self.status_now.val().get_bits::<8>(24),
                5 => self.pb.next = self.status_dropped.val().get_bits::<8>(0),
                6 => self.pb.next = self.status_dropped.val().get_bits::<8>(8),
                7 => self.pb.next = self.status_dropped.val().get_bits::<8>(16),
                8 => self.pb.next = self.status_dropped.val().get_bits::<8>(24),
                9 => self.pb.next = self.c0.val(),
                10 => self.pb.next = self.c1.val(),
                11 => self.pb.next = self.c2.val(),
                12 => self.pb.next = self.c3.val(),
                13 => self.pb.next = self.sensors.val(),
                14 => self.pb.next = 1.into(),
                _ => self.pb.next = self.crc.q.val(),
            }
        } else {
            match self.sel.val().index() {
                0 => self.pb.next = 1.into(),
                1 => self.pb.next = self.ch.q.val(),
                2 => self.pb.next = self.a0.q.val(),
                3 => self.pb.next = self.a1.q.val(),
                4 => self.pb.next = self.a2.q.val(),
                5 => self.pb.next = self.a3.q.val(),
                6 => self.pb.next = self.b0.q.val(),
                7 => self.pb.next = self.b1.q.val(),
                _ => self.pb.next = self.crc.q.val(),
            }
        }
        // Byte-wise CRC-8 update as eight parities.
        self.x.next = self.crc.q.val() ^ self.pb.val();
        self.crc_next.next = self
            .zero8
            .val()
            .replace_bit(0, (self.x.val() & self.crc_m0.val()).xor())
            .replace_bit(1, (self.x.val() & self.crc_m1.val()).xor())
            .replace_bit(2, (self.x.val() & self.crc_m2.val()).xor())
            .replace_bit(3, (self.x.val() & self.crc_m3.val()).xor())
            .replace_bit(4, (self.x.val() & self.crc_m4.val()).xor())
            .replace_bit(5, (self.x.val() & self.crc_m5.val()).xor())
            .replace_bit(6, (self.x.val() & self.crc_m6.val()).xor())
            .replace_bit(7, (self.x.val() & self.crc_m7.val()).xor());
        // COBS code at output position o: distance from o to the first zero flag at or after o.
        self.onehot.next = self.zrest.q.val() & (!self.zrest.q.val() + 1);
        self.fidx.next = self
            .zero5
            .val()
            .replace_bit(0, (self.onehot.val() & self.ix_m0.val()).any())
            .replace_bit(1, (self.onehot.val() & self.ix_m1.val()).any())
            .replace_bit(2, (self.onehot.val() & self.ix_m2.val()).any())
            .replace_bit(3, (self.onehot.val() & self.ix_m3.val()).any())
            .replace_bit(4, (self.onehot.val() & self.ix_m4.val()).any());
        self.code.next = bit_cast::<8, 5>(self.fidx.val()) - bit_cast::<8, 5>(self.o.q.val()) + 1;
        self.uart_data.next = self.pb.val();
        // Position 0 is the first code; a zero input byte is replaced by the next block's code.
        if (self.o.q.val() == 0) || self.zm.q.val().get_bit(self.sel.val().index()) {
            self.uart_data.next = self.code.val();
        }
        if self.o.q.val() > self.len.val() {
            self.uart_data.next = 0.into();
        }
        match self.state.q.val() {
            FramerState::Idle => {
                self.idx.d.next = 0.into();
                self.crc.d.next = 0.into();
                self.zm.d.next = 0.into();
                self.o.d.next = 0.into();
                if self.lead.q.val() {
                    // First after reset: a lone delimiter ends whatever frame the reset cut.
                    self.uart_start.next = true;
                    self.uart_data.next = 0.into();
                    if self.uart_ready.val() {
                        self.lead.d.next = false;
                    }
                } else if self.status_pending.val() {
                    self.status_take.next = true;
                    // The STATUS fields are read from the top level's request registers
                    // while the frame is built and sent: they hold still until the next request
                    // 2^23 ticks later, and MAX_DIVISOR keeps a STATUS well inside that.
                    self.is_status.d.next = true;
                    self.state.d.next = FramerState::Crc;
                } else if !self.fifo_empty.val() {
                    self.fifo_read.next = true;
                    self.is_status.d.next = false;
                    self.a0.d.next = self.fifo_rise.val().get_bits::<8>(0);
                    self.a1.d.next = self.fifo_rise.val().get_bits::<8>(8);
                    self.a2.d.next = self.fifo_rise.val().get_bits::<8>(16);
                    self.a3.d.next = self.fifo_rise.val().get_bits::<8>(24);
                    self.b0.d.next = self.fifo_meta.val().get_bits::<8>(0);
                    self.b1.d.next = self.fifo_meta.val().get_bits::<8>(8);
                    self.ch.d.next = self.fifo_meta.val().get_bits::<8>(16);
                    self.state.d.next = FramerState::Crc;
                }
            }
            FramerState::Crc => {
                if self.idx.q.val() < self.len.val() - 1 {
                    self.crc.d.next = self.crc_next.val();
                    if self.pb.val() == 0 {
                        self.zm.d.next = self.zm.q.val().replace_bit(self.idx.q.val().index(), true);
                    }
                }
                self.idx.d.next = self.idx.q.val() + 1;
                if self.idx.q.val() == 15 {
                    self.state.d.next = FramerState::Fin;
                }
            }
            FramerState::Fin => {
                // The CRC byte's own zero flag, and the end marker one past it.
                self.zm.d.next = self.zm.q.val().replace_bit(self.len.val().index(), true);
                self.zrest.d.next = self.zm.q.val().replace_bit(self.len.val().index(), true);
                if self.crc.q.val() == 0 {
                    self.zm.d.next = self
                        .zm
                        .q
                        .val()
                        .replace_bit(self.len.val().index(), true)
                        .replace_bit(self.len.val().index() - 1, true);
                    self.zrest.d.next = self
                        .zm
                        .q
                        .val()
                        .replace_bit(self.len.val().index(), true)
                        .replace_bit(self.len.val().index() - 1, true);
                }
                self.state.d.next = FramerState::Emit;
            }
            FramerState::Emit => {
                self.uart_start.next = true;
                if self.uart_ready.val() {
                    self.o.d.next = self.o.q.val() + 1;
                    // Positions already sent no longer count for the next code.
                    if self.o.q.val() <= self.len.val() {
                        self.zrest.d.next = self.zrest.q.val().replace_bit(self.o.q.val().index(), false);
                    }
                    if self.o.q.val() > self.len.val() {
                        self.state.d.next = FramerState::Idle;
                    }
                }
            }
            _ => {
                self.state.d.next = FramerState::Idle;
            }
        }
        if self.rst.val() {
            self.state.d.next = FramerState::Idle;
            self.lead.d.next = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_masks_reproduce_the_table() {
        for x in 0..=255u8 {
            let mut v = 0u8;
            for b in 0..8 {
                if (x as u64 & crc_mask(b)).count_ones() % 2 == 1 {
                    v |= 1 << b;
                }
            }
            assert_eq!(v, crc8_table(x), "x = {x}");
        }
        // CRC-8/SMBUS check value through the byte-wise update.
        let crc = b"123456789".iter().fold(0u8, |c, &b| crc8_table(c ^ b));
        assert_eq!(crc, 0xF4);
    }
}

#[cfg(test)]
mod emit_tests {
    use super::*;
    use lighthouse_wire::{Frame, PulseFrame, StatusFrame};

    fn tick(f: &mut Framer) {
        f.clock.next = Clock { clk: false };
        assert!(simulate(f, 100));
        f.clock.next = Clock { clk: true };
        assert!(simulate(f, 100));
    }

    /// Offers one FIFO word (or a STATUS) in cycle 0 with the UART always ready; returns the
    /// cycle of the first byte and every byte until the framer is idle again.
    fn frame_of(status: bool, rise: u64, meta: u64) -> (usize, Vec<u8>) {
        let mut f = Framer::new(50_000_000, 8);
        f.connect_all();
        f.rst.next = true;
        tick(&mut f);
        f.rst.next = false;
        f.uart_ready.next = true;
        // The delimiter owed after reset goes out in the first cycle.
        assert!(f.uart_start.val() && f.uart_data.val().to_u64() == 0);
        tick(&mut f);
        f.status_pending.next = status;
        f.status_now.next = rise.into();
        f.status_dropped.next = 7u64.into();
        f.fifo_empty.next = status;
        f.fifo_rise.next = rise.into();
        f.fifo_meta.next = meta.into();
        let mut bytes = Vec::new();
        let mut first = None;
        for cycle in 0..100 {
            if f.uart_start.val() {
                first.get_or_insert(cycle);
                bytes.push(f.uart_data.val().to_u64() as u8);
            }
            if cycle > 0 && f.state.q.val() == FramerState::Idle && !bytes.is_empty() {
                break;
            }
            tick(&mut f);
            // The source is taken in cycle 0 only.
            f.status_pending.next = false;
            f.fifo_empty.next = true;
        }
        (first.unwrap(), bytes)
    }

    #[test]
    fn pulse_frames_match_the_wire_encoder() {
        // Zero bytes in every position class: rise with zero bytes, zero width byte, zero CRC.
        for (rise, ch, width) in [
            (0x0102_0304u64, 3u64, 0x0506u64),
            (0, 0, 0),
            (0x00FF_0000, 1, 0x0100),
            (0xDEAD_BEEF, 31, 0xFFFF),
        ] {
            let (first, bytes) = frame_of(false, rise, ch << 16 | width);
            let want = Frame::Pulse(PulseFrame {
                channel: ch as u8,
                rise: rise as u32,
                width: width as u16,
            })
            .to_bytes();
            assert_eq!(bytes, want, "rise {rise:#x}");
            assert_eq!(first, 18, "first byte offered in cycle c + 18");
        }
    }

    #[test]
    fn status_frame_matches_the_wire_encoder() {
        let (_, bytes) = frame_of(true, 1 << 23, 0);
        let want = Frame::Status(StatusFrame {
            now: 1 << 23,
            dropped: 7,
            clock_hz: 50_000_000,
            sensors: 8,
            version: 1,
        });
        assert_eq!(bytes, want.to_bytes());
    }

    #[test]
    fn frames_whose_crc_is_zero_encode_right() {
        // Search a pulse whose CRC byte is zero and check it too.
        let mut found = 0;
        for rise in 0..5_000u64 {
            let frame = Frame::Pulse(PulseFrame {
                channel: 2,
                rise: rise as u32,
                width: 9,
            });
            let payload = frame.payload();
            if lighthouse_wire::crc8::crc8(&payload) == 0 {
                let (_, bytes) = frame_of(false, rise, 2 << 16 | 9);
                assert_eq!(bytes, frame.to_bytes());
                found += 1;
                if found == 3 {
                    break;
                }
            }
        }
        assert_eq!(found, 3);
    }
}

//! Streaming framer: one PULSE or STATUS frame at a time, `COBS(payload ‖ crc8) ‖ 0x00`, one
//! byte per UART slot.
//!
//! Fixed-length phases keep the timing independent of the data: a CRC pass over the payload as
//! long as the longest block (which also notes every zero byte), one cycle to add the CRC's own
//! zero flag and the end marker, then the bytes. A COBS code is the distance to the next zero,
//! found by a one-hot priority pick over the zero flags, so no lookahead buffer or scan is
//! needed.
//!
//! Every fact of the format comes from `lighthouse_wire`: the type bytes, the version, the
//! payload lengths and the CRC (its byte-wise update is derived from `crc8::TABLE` as eight
//! parities). The byte positions of the fields are the `match` arms below (rust-hdl kernels
//! need literal patterns); the tests compare every frame, with a distinct value in every byte,
//! to `lighthouse_wire::Frame::to_bytes`, so a change of the layout there fails them.
//!
//! In step with the software model: `model.rs` encodes the same frame with
//! `Frame::encode_into` and offers its first byte [`PREP_CYCLES`] after the decision (rule 8 of
//! the behaviour contract, README.md).

use lighthouse_wire::{crc8, PULSE_PAYLOAD_LEN, STATUS_PAYLOAD_LEN, TYPE_PULSE, TYPE_STATUS, VERSION};
use rust_hdl::prelude::*;

#[derive(Copy, Clone, PartialEq, Eq, Debug, LogicState)]
pub enum FramerState {
    Idle,
    Crc,
    Fin,
    Emit,
}

/// Bytes of payload ‖ crc of a PULSE and of a STATUS frame.
const PULSE_BLOCK: usize = PULSE_PAYLOAD_LEN + 1;
const STATUS_BLOCK: usize = STATUS_PAYLOAD_LEN + 1;
/// The CRC pass takes as many cycles as the longer block has bytes, for either type.
pub const CRC_PASS_CYCLES: u64 = STATUS_BLOCK as u64;
/// From the decision to take a frame to the first byte offered: the CRC pass, one cycle for
/// the CRC's zero flag, one into the emit state.
pub const PREP_CYCLES: u64 = CRC_PASS_CYCLES + 2;
/// Zero flags: one per byte of payload ‖ crc, plus the end marker.
const FLAGS: usize = STATUS_BLOCK + 1;

// The positions (0..=block + 1) fit the 5-bit position registers and the 5-bit one-hot index.
const _: () = assert!(PULSE_BLOCK < STATUS_BLOCK && FLAGS < 32);

/// The byte-wise CRC update is linear over GF(2): bit `b` of `TABLE[x]` is the parity of
/// `x & crc_mask(b)`.
fn crc_mask(b: u32) -> u64 {
    (0..8)
        .filter(|j| crc8::TABLE[1 << j] >> b & 1 == 1)
        .map(|j| 1u64 << j)
        .sum()
}

/// Positions 0..FLAGS whose index has bit `b` set (one-hot → binary).
fn index_mask(b: u32) -> u64 {
    (0..FLAGS as u64)
        .filter(|j| j >> b & 1 == 1)
        .map(|j| 1u64 << j)
        .sum()
}

fn byte(v: u64) -> Constant<Bits<8>> {
    Constant::new(v.into())
}

fn position(v: usize) -> Constant<Bits<5>> {
    Constant::new((v as u64).into())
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
    type_pulse: Constant<Bits<8>>,
    type_status: Constant<Bits<8>>,
    version: Constant<Bits<8>>,
    sensors: Constant<Bits<8>>,
    /// The STATUS `clock_hz` field, little-endian.
    clock_hz: Constant<Bits<32>>,
    pulse_block: Constant<Bits<5>>,
    status_block: Constant<Bits<5>>,
    crc_last: Constant<Bits<5>>,
    /// `crc_mask(b)` in bits `8b..8b + 8`.
    crc_masks: Constant<Bits<64>>,
    ix_m0: Constant<Bits<FLAGS>>,
    ix_m1: Constant<Bits<FLAGS>>,
    ix_m2: Constant<Bits<FLAGS>>,
    ix_m3: Constant<Bits<FLAGS>>,
    ix_m4: Constant<Bits<FLAGS>>,
    zero8: Constant<Bits<8>>,
    zero5: Constant<Bits<5>>,
    pub(crate) state: DFF<FramerState>,
    /// A delimiter is owed: set by reset, cleared when the UART takes it.
    pub(crate) owe_delimiter: DFF<Bit>,
    is_status: DFF<Bit>,
    /// The popped pulse: rise stamp and width, little-endian, and its channel.
    rise: DFF<Bits<32>>,
    width: DFF<Bits<16>>,
    channel: DFF<Bits<8>>,
    /// Position of the CRC pass.
    crc_pos: DFF<Bits<5>>,
    crc: DFF<Bits<8>>,
    /// Zero flags of payload ‖ crc, plus the end marker at index `block_len`.
    zeros: DFF<Bits<FLAGS>>,
    /// `zeros` without the positions already sent: its lowest set bit ends the current block.
    zeros_left: DFF<Bits<FLAGS>>,
    /// Next output position: 0..=block_len are COBS bytes, block_len + 1 the delimiter.
    out_pos: DFF<Bits<5>>,
    /// Bytes of payload ‖ crc of the frame at hand.
    block_len: Signal<Local, Bits<5>>,
    /// Position of the payload byte read: the CRC pass's, or the one being sent.
    sel: Signal<Local, Bits<5>>,
    payload_byte: Signal<Local, Bits<8>>,
    crc_in: Signal<Local, Bits<8>>,
    crc_next: Signal<Local, Bits<8>>,
    next_zero_onehot: Signal<Local, Bits<FLAGS>>,
    next_zero: Signal<Local, Bits<5>>,
    code: Signal<Local, Bits<8>>,
}

impl Framer {
    pub fn new(clock_hz: u32, sensors: u8) -> Self {
        let ix = |b| Constant::new(index_mask(b).into());
        let hz = clock_hz as u64;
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
            type_pulse: byte(TYPE_PULSE as u64),
            type_status: byte(TYPE_STATUS as u64),
            version: byte(VERSION as u64),
            sensors: byte(sensors as u64),
            clock_hz: Constant::new(hz.into()),
            pulse_block: position(PULSE_BLOCK),
            status_block: position(STATUS_BLOCK),
            crc_last: position(CRC_PASS_CYCLES as usize - 1),
            crc_masks: Constant::new((0..8).map(|b| crc_mask(b) << (8 * b)).sum::<u64>().into()),
            ix_m0: ix(0),
            ix_m1: ix(1),
            ix_m2: ix(2),
            ix_m3: ix(3),
            ix_m4: ix(4),
            zero8: byte(0),
            zero5: position(0),
            state: Default::default(),
            owe_delimiter: Default::default(),
            is_status: Default::default(),
            rise: Default::default(),
            width: Default::default(),
            channel: Default::default(),
            crc_pos: Default::default(),
            crc: Default::default(),
            zeros: Default::default(),
            zeros_left: Default::default(),
            out_pos: Default::default(),
            block_len: Default::default(),
            sel: Default::default(),
            payload_byte: Default::default(),
            crc_in: Default::default(),
            crc_next: Default::default(),
            next_zero_onehot: Default::default(),
            next_zero: Default::default(),
            code: Default::default(),
        }
    }
}

impl Logic for Framer {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(
            self,
            clock,
            state,
            is_status,
            owe_delimiter,
            rise,
            width,
            channel,
            crc_pos,
            crc,
            zeros,
            zeros_left,
            out_pos
        );
        self.status_take.next = false;
        self.fifo_read.next = false;
        self.uart_start.next = false;
        self.block_len.next = self.pulse_block.val();
        if self.is_status.q.val() {
            self.block_len.next = self.status_block.val();
        }
        // The payload byte at `sel`, and the CRC once the pass is over. The positions are
        // those of `lighthouse_wire::Frame::payload` (held to it by the tests).
        self.sel.next = self.crc_pos.q.val();
        if self.state.q.val() == FramerState::Emit {
            self.sel.next = self.out_pos.q.val() - 1;
        }
        self.payload_byte.next = self.crc.q.val();
        if self.is_status.q.val() {
            match self.sel.val().index() {
                0 => self.payload_byte.next = self.type_status.val(),
                1 => self.payload_byte.next = self.status_now.val().get_bits::<8>(0),
                2 => self.payload_byte.next = self.status_now.val().get_bits::<8>(8),
                3 => self.payload_byte.next = self.status_now.val().get_bits::<8>(16),
                4 => self.payload_byte.next = self.status_now.val().get_bits::<8>(24),
                5 => self.payload_byte.next = self.status_dropped.val().get_bits::<8>(0),
                6 => self.payload_byte.next = self.status_dropped.val().get_bits::<8>(8),
                7 => self.payload_byte.next = self.status_dropped.val().get_bits::<8>(16),
                8 => self.payload_byte.next = self.status_dropped.val().get_bits::<8>(24),
                9 => self.payload_byte.next = self.clock_hz.val().get_bits::<8>(0),
                10 => self.payload_byte.next = self.clock_hz.val().get_bits::<8>(8),
                11 => self.payload_byte.next = self.clock_hz.val().get_bits::<8>(16),
                12 => self.payload_byte.next = self.clock_hz.val().get_bits::<8>(24),
                13 => self.payload_byte.next = self.sensors.val(),
                14 => self.payload_byte.next = self.version.val(),
                _ => self.payload_byte.next = self.crc.q.val(),
            }
        } else {
            match self.sel.val().index() {
                0 => self.payload_byte.next = self.type_pulse.val(),
                1 => self.payload_byte.next = self.channel.q.val(),
                2 => self.payload_byte.next = self.rise.q.val().get_bits::<8>(0),
                3 => self.payload_byte.next = self.rise.q.val().get_bits::<8>(8),
                4 => self.payload_byte.next = self.rise.q.val().get_bits::<8>(16),
                5 => self.payload_byte.next = self.rise.q.val().get_bits::<8>(24),
                6 => self.payload_byte.next = self.width.q.val().get_bits::<8>(0),
                7 => self.payload_byte.next = self.width.q.val().get_bits::<8>(8),
                _ => self.payload_byte.next = self.crc.q.val(),
            }
        }
        // Byte-wise CRC-8 update as eight parities.
        self.crc_in.next = self.crc.q.val() ^ self.payload_byte.val();
        self.crc_next.next = self
            .zero8
            .val()
            .replace_bit(
                0,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(0)).xor(),
            )
            .replace_bit(
                1,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(8)).xor(),
            )
            .replace_bit(
                2,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(16)).xor(),
            )
            .replace_bit(
                3,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(24)).xor(),
            )
            .replace_bit(
                4,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(32)).xor(),
            )
            .replace_bit(
                5,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(40)).xor(),
            )
            .replace_bit(
                6,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(48)).xor(),
            )
            .replace_bit(
                7,
                (self.crc_in.val() & self.crc_masks.val().get_bits::<8>(56)).xor(),
            );
        // COBS code at output position p: distance from p to the first zero flag at or after p.
        self.next_zero_onehot.next = self.zeros_left.q.val() & (!self.zeros_left.q.val() + 1);
        self.next_zero.next = self
            .zero5
            .val()
            .replace_bit(0, (self.next_zero_onehot.val() & self.ix_m0.val()).any())
            .replace_bit(1, (self.next_zero_onehot.val() & self.ix_m1.val()).any())
            .replace_bit(2, (self.next_zero_onehot.val() & self.ix_m2.val()).any())
            .replace_bit(3, (self.next_zero_onehot.val() & self.ix_m3.val()).any())
            .replace_bit(4, (self.next_zero_onehot.val() & self.ix_m4.val()).any());
        self.code.next = bit_cast::<8, 5>(self.next_zero.val()) - bit_cast::<8, 5>(self.out_pos.q.val()) + 1;
        self.uart_data.next = self.payload_byte.val();
        // Position 0 is the first code; a zero input byte is replaced by the next block's code.
        if (self.out_pos.q.val() == 0) || self.zeros.q.val().get_bit(self.sel.val().index()) {
            self.uart_data.next = self.code.val();
        }
        if self.out_pos.q.val() > self.block_len.val() {
            self.uart_data.next = 0.into();
        }
        match self.state.q.val() {
            FramerState::Idle => {
                self.crc_pos.d.next = 0.into();
                self.crc.d.next = 0.into();
                self.zeros.d.next = 0.into();
                self.out_pos.d.next = 0.into();
                if self.owe_delimiter.q.val() {
                    // First after reset: a lone delimiter ends whatever frame the reset cut.
                    self.uart_start.next = true;
                    self.uart_data.next = 0.into();
                    if self.uart_ready.val() {
                        self.owe_delimiter.d.next = false;
                    }
                } else if self.status_pending.val() {
                    self.status_take.next = true;
                    // The STATUS fields are read from the scheduler's request registers while
                    // the frame is built and sent: they hold still until the next request
                    // (status.rs).
                    self.is_status.d.next = true;
                    self.state.d.next = FramerState::Crc;
                } else if !self.fifo_empty.val() {
                    self.fifo_read.next = true;
                    self.is_status.d.next = false;
                    self.rise.d.next = self.fifo_rise.val();
                    self.width.d.next = self.fifo_meta.val().get_bits::<16>(0);
                    self.channel.d.next = self.fifo_meta.val().get_bits::<8>(16);
                    self.state.d.next = FramerState::Crc;
                }
            }
            FramerState::Crc => {
                if self.crc_pos.q.val() < self.block_len.val() - 1 {
                    self.crc.d.next = self.crc_next.val();
                    if self.payload_byte.val() == 0 {
                        self.zeros.d.next =
                            self.zeros.q.val().replace_bit(self.crc_pos.q.val().index(), true);
                    }
                }
                self.crc_pos.d.next = self.crc_pos.q.val() + 1;
                if self.crc_pos.q.val() == self.crc_last.val() {
                    self.state.d.next = FramerState::Fin;
                }
            }
            FramerState::Fin => {
                // The CRC byte's own zero flag, and the end marker one past it.
                self.zeros.d.next = self.zeros.q.val().replace_bit(self.block_len.val().index(), true);
                self.zeros_left.d.next = self.zeros.q.val().replace_bit(self.block_len.val().index(), true);
                if self.crc.q.val() == 0 {
                    self.zeros.d.next = self
                        .zeros
                        .q
                        .val()
                        .replace_bit(self.block_len.val().index(), true)
                        .replace_bit(self.block_len.val().index() - 1, true);
                    self.zeros_left.d.next = self
                        .zeros
                        .q
                        .val()
                        .replace_bit(self.block_len.val().index(), true)
                        .replace_bit(self.block_len.val().index() - 1, true);
                }
                self.state.d.next = FramerState::Emit;
            }
            FramerState::Emit => {
                self.uart_start.next = true;
                if self.uart_ready.val() {
                    self.out_pos.d.next = self.out_pos.q.val() + 1;
                    // Positions already sent no longer count for the next code.
                    if self.out_pos.q.val() <= self.block_len.val() {
                        self.zeros_left.d.next = self
                            .zeros_left
                            .q
                            .val()
                            .replace_bit(self.out_pos.q.val().index(), false);
                    }
                    if self.out_pos.q.val() > self.block_len.val() {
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
            self.owe_delimiter.d.next = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_masks_reproduce_the_wire_crc() {
        for x in 0..=255u8 {
            let mut v = 0u8;
            for b in 0..8 {
                if (x as u64 & crc_mask(b)).count_ones() % 2 == 1 {
                    v |= 1 << b;
                }
            }
            // The update from a zero register, and from every register value.
            assert_eq!(v, crc8::update(0, x), "x = {x}");
            for c in [0x01u8, 0x5A, 0xFF] {
                assert_eq!(v, crc8::update(c, x ^ c), "x = {x}, crc = {c}");
            }
        }
    }

    #[test]
    fn phases_fit_the_wire_lengths() {
        // The fixed preparation the software model and the behaviour contract assume.
        assert_eq!(PREP_CYCLES, 18);
        assert_eq!(PULSE_BLOCK + 2, lighthouse_wire::PULSE_WIRE_LEN);
        assert_eq!(STATUS_BLOCK + 2, lighthouse_wire::STATUS_WIRE_LEN);
        // Every position of a block has a zero flag and an index in the one-hot masks.
        assert_eq!(
            index_mask(0) | index_mask(1) | index_mask(2) | index_mask(3) | index_mask(4),
            (1 << FLAGS) - 2
        );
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

    /// Offers one FIFO word (or a STATUS with `now` = `rise`) in cycle 0 with the UART always ready; returns the
    /// cycle of the first byte and every byte until the framer is idle again.
    fn frame_of(status: bool, rise: u64, meta: u64, dropped: u64) -> (usize, Vec<u8>) {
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
        f.status_dropped.next = dropped.into();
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
            let (first, bytes) = frame_of(false, rise, ch << 16 | width, 0);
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
        // A distinct value in every byte, so a field at a wrong position shows.
        for (now, dropped) in [(1u64 << 23, 7u64), (0x1122_3344, 0x5566_7788), (0, 0)] {
            let (first, bytes) = frame_of(true, now, 0, dropped);
            let want = Frame::Status(StatusFrame {
                now: now as u32,
                dropped: dropped as u32,
                clock_hz: 50_000_000,
                sensors: 8,
                version: lighthouse_wire::VERSION,
            });
            assert_eq!(bytes, want.to_bytes(), "now {now:#x}");
            assert_eq!(first, 18, "first byte offered in cycle c + 18");
        }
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
                let (_, bytes) = frame_of(false, rise, 2 << 16 | 9, 0);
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

//! Top level for the DE0-Nano: reset synchroniser, tick counter, channels, arbiter, FIFO,
//! STATUS scheduling, framer, UART and LEDs.
//!
//! Each cycle the arbiter grants the lowest-numbered channel with a finished pulse (decided a
//! cycle ahead and registered); its pulse is written to the FIFO, or counted as dropped when
//! the FIFO is full. A sync flash that ends on every channel in the same tick therefore leaves
//! in channel order, one pulse per tick, and the per-channel slots hold the others meanwhile.

use rust_hdl::prelude::*;

use super::arbiter::Arbiter;
use super::channel::Channel;
use super::fifo::PulseFifo;
use super::framer::Framer;
use super::gather::Gather;
use super::uart::UartTx;
use crate::GatewareParams;

/// Bits [STATUS_BITS-1:0] of the counter rolling over to zero queue a STATUS (the wire
/// format's period).
pub const STATUS_BITS: usize = lighthouse_wire::STATUS_PERIOD_BITS as usize;
/// LED stretch period: bits [LED_BITS-1:0] rolling over end an activity period (42 ms).
pub const LED_BITS: usize = 21;

/// Channels shown on activity LED `k`: those with `c mod 7 == k`.
fn led_group(k: u64) -> Constant<Bits<32>> {
    Constant::new(
        (0..32u64)
            .filter(|c| c % 7 == k)
            .map(|c| 1u64 << c)
            .sum::<u64>()
            .into(),
    )
}

#[derive(LogicBlock)]
pub struct Top<const F: usize, const FP1: usize> {
    pub clock: Signal<In, Clock>,
    /// KEY0, low while pressed.
    pub reset_n: Signal<In, Bit>,
    /// Sensor pins; bits at and above the channel count are ignored.
    pub sensors: Signal<In, Bits<32>>,
    pub uart_tx: Signal<Out, Bit>,
    pub led: Signal<Out, Bits<8>>,
    pub channels: Vec<Channel>,
    arbiter: Arbiter,
    gather_next: Gather,
    gather_lost: Gather,
    gather_light: Gather,
    pub fifo: PulseFifo<F, FP1>,
    pub framer: Framer,
    pub uart: UartTx,
    status_mask: Constant<Bits<32>>,
    led_mask: Constant<Bits<32>>,
    epoch_mask: Constant<Bits<32>>,
    all_ones: Constant<Bits<32>>,
    zero7: Constant<Bits<7>>,
    rise_offset: Constant<Bits<32>>,
    led_m0: Constant<Bits<32>>,
    led_m1: Constant<Bits<32>>,
    led_m2: Constant<Bits<32>>,
    led_m3: Constant<Bits<32>>,
    led_m4: Constant<Bits<32>>,
    led_m5: Constant<Bits<32>>,
    led_m6: Constant<Bits<32>>,
    reset1: DFF<Bit>,
    reset2: DFF<Bit>,
    pub counter: DFF<Bits<32>>,
    pub dropped: DFF<Bits<32>>,
    overflow: DFF<Bit>,
    pub(crate) status_pending: DFF<Bit>,
    /// One-hot grant of this cycle, decided in the previous one.
    pub(crate) grant: DFF<Bits<32>>,
    status_now: DFF<Bits<32>>,
    status_dropped: DFF<Bits<32>>,
    led_recent: DFF<Bits<7>>,
    led_prev: DFF<Bits<7>>,
    rst: Signal<Local, Bit>,
    full_drop: Signal<Local, Bit>,
    epoch: Signal<Local, Bit>,
    led_tick: Signal<Local, Bit>,
    status_tick: Signal<Local, Bit>,
    drops: Signal<Local, Bits<32>>,
    sum: Signal<Local, Bits<32>>,
    act: Signal<Local, Bits<7>>,
}

impl<const F: usize, const FP1: usize> Top<F, FP1> {
    /// The top level for validated parameters.
    pub fn new(params: &GatewareParams) -> Self {
        assert_eq!(params.fifo_depth_log2, F);
        let channels = (0..params.sensors)
            .map(|_| Channel::new(params.active_high, params.glitch_ticks))
            .collect();
        Self {
            clock: Default::default(),
            reset_n: Default::default(),
            sensors: Default::default(),
            uart_tx: Default::default(),
            led: Default::default(),
            channels,
            fifo: Default::default(),
            framer: Framer::new(params.clock_hz, params.sensors as u8),
            uart: UartTx::new(params.divisor()),
            status_mask: Constant::new(((1u64 << STATUS_BITS) - (1 << LED_BITS)).into()),
            led_mask: Constant::new(((1u64 << LED_BITS) - (1 << 16)).into()),
            epoch_mask: Constant::new(0xFFFFu64.into()),
            all_ones: Constant::new(0xFFFF_FFFFu64.into()),
            zero7: Constant::new(0u64.into()),
            rise_offset: Constant::new(((params.glitch_ticks - 1) as u64).into()),
            led_m0: led_group(0),
            led_m1: led_group(1),
            led_m2: led_group(2),
            led_m3: led_group(3),
            led_m4: led_group(4),
            led_m5: led_group(5),
            led_m6: led_group(6),
            reset1: Default::default(),
            reset2: Default::default(),
            counter: Default::default(),
            dropped: Default::default(),
            overflow: Default::default(),
            status_pending: Default::default(),
            status_now: Default::default(),
            status_dropped: Default::default(),
            led_recent: Default::default(),
            led_prev: Default::default(),
            rst: Default::default(),
            arbiter: Arbiter::new(params.sensors),
            gather_next: Gather::new(params.sensors),
            grant: Default::default(),
            gather_lost: Gather::new(params.sensors),
            gather_light: Gather::new(params.sensors),
            full_drop: Default::default(),
            epoch: Default::default(),
            led_tick: Default::default(),
            status_tick: Default::default(),
            drops: Default::default(),
            sum: Default::default(),
            act: Default::default(),
        }
    }
}

impl<const F: usize, const FP1: usize> Logic for Top<F, FP1> {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(
            self,
            clock,
            reset1,
            reset2,
            counter,
            dropped,
            overflow,
            status_pending,
            grant,
            status_now,
            status_dropped,
            led_recent,
            led_prev
        );
        clock!(self, clock, fifo, framer, uart);
        // Reset: KEY0 through two flops; the flops power up at 0, so the FPGA starts in reset.
        self.reset1.d.next = self.reset_n.val();
        self.reset2.d.next = self.reset1.q.val();
        self.rst.next = !self.reset2.q.val();
        self.counter.d.next = self.counter.q.val() + 1;
        if self.rst.val() {
            self.counter.d.next = 0.into();
        }
        // Channels and the arbiter: the lowest-numbered pending channel is granted.
        // Milestones of the counter, nested so they share their zero tests: epoch (bits [15:0]
        // zero) ⊃ LED period (bits [20:0]) ⊃ STATUS period (bits [22:0]).
        self.epoch.next = !(self.counter.q.val() & self.epoch_mask.val()).any();
        self.led_tick.next = self.epoch.val() & !(self.counter.q.val() & self.led_mask.val()).any();
        self.status_tick.next = self.led_tick.val() & !(self.counter.q.val() & self.status_mask.val()).any();
        for i in 0..self.channels.len() {
            self.channels[i].clock.next = self.clock.val();
            self.channels[i].rst.next = self.rst.val();
            self.channels[i].pin.next = self.sensors.val().get_bit(i);
            self.channels[i].now.next = self.counter.q.val();
            self.channels[i].epoch.next = self.epoch.val();
            self.gather_next.bits[i].next = self.channels[i].pend_next.val();
            self.arbiter.rise[i].next = self.channels[i].rise.val();
            self.arbiter.fall[i].next = self.channels[i].fall.val();
            self.arbiter.sat[i].next = self.channels[i].sat.val();
            self.channels[i].grant.next = self.grant.q.val().get_bit(i);
            self.gather_lost.bits[i].next = self.channels[i].lost.val();
            self.gather_light.bits[i].next = self.channels[i].light.val();
        }
        // Next cycle's grant: the lowest set bit of the slots full in the next cycle. Registering
        // it keeps the priority chain off the multiplexer's select lines (arbiter.rs).
        self.grant.d.next = self.gather_next.out.val() & (!self.gather_next.out.val() + 1);
        self.arbiter.grant.next = self.grant.q.val();
        // The filter decides G - 1 ticks after the synchronised input first showed light; one
        // subtractor after the multiplexer, not one per channel.
        self.fifo.rise_in.next = self.arbiter.rise_out.val() - self.rise_offset.val();
        self.fifo.meta_in.next = self.arbiter.meta.val();
        self.fifo.write.next = false;
        self.full_drop.next = false;
        if self.arbiter.any.val() {
            if self.fifo.full.val() {
                self.full_drop.next = true;
            } else {
                self.fifo.write.next = true;
            }
        }
        // Lost strobes plus the FIFO-full drop.
        self.drops.next = bit_cast::<32, 8>(self.gather_lost.count.val()) + self.full_drop.val();
        // Activity per LED: channel c lights LED c mod 7.
        self.act.next = self
            .zero7
            .val()
            .replace_bit(0, (self.gather_light.out.val() & self.led_m0.val()).any())
            .replace_bit(1, (self.gather_light.out.val() & self.led_m1.val()).any())
            .replace_bit(2, (self.gather_light.out.val() & self.led_m2.val()).any())
            .replace_bit(3, (self.gather_light.out.val() & self.led_m3.val()).any())
            .replace_bit(4, (self.gather_light.out.val() & self.led_m4.val()).any())
            .replace_bit(5, (self.gather_light.out.val() & self.led_m5.val()).any())
            .replace_bit(6, (self.gather_light.out.val() & self.led_m6.val()).any());
        // Dropped pulses, saturating; the overflow LED latches on the first.
        self.sum.next = self.dropped.q.val() + self.drops.val();
        self.dropped.d.next = self.sum.val();
        // The addend is at most N + 1, so the sum wrapped iff bit 31 fell (one LUT, not a
        // second 32-bit comparator).
        if self.dropped.q.val().get_bit(31) & !self.sum.val().get_bit(31) {
            self.dropped.d.next = self.all_ones.val();
        }
        if self.drops.val().any() {
            self.overflow.d.next = true;
        }
        // STATUS after reset (counter 0) and at every rollover of the low bits.
        if self.framer.status_take.val() {
            self.status_pending.d.next = false;
        }
        if self.status_tick.val() & !self.rst.val() {
            self.status_pending.d.next = true;
            self.status_now.d.next = self.counter.q.val();
            self.status_dropped.d.next = self.dropped.q.val();
        }
        // FIFO → framer → UART.
        // Reset flushes the queue (rust-hdl's FIFO logic has no reset), one pulse per cycle: a
        // press of KEY0 lasts far longer than the deepest FIFO. Stamps from before a reset
        // belong to the old counter and must not follow the new STATUS.
        self.fifo.read.next = self.framer.fifo_read.val() | (self.rst.val() & !self.fifo.empty.val());
        self.framer.rst.next = self.rst.val();
        self.framer.status_pending.next = self.status_pending.q.val();
        self.framer.status_now.next = self.status_now.q.val();
        self.framer.status_dropped.next = self.status_dropped.q.val();
        self.framer.fifo_empty.next = self.fifo.empty.val();
        self.framer.fifo_rise.next = self.fifo.rise_out.val();
        self.framer.fifo_meta.next = self.fifo.meta_out.val();
        self.framer.uart_ready.next = self.uart.ready.val();
        self.uart.rst.next = self.rst.val();
        self.uart.start.next = self.framer.uart_start.val();
        self.uart.data.next = self.framer.uart_data.val();
        self.uart_tx.next = self.uart.tx.val();
        // LEDs: activity seen in this or the previous 42 ms period; LED 7 = overflow.
        self.led_recent.d.next = self.led_recent.q.val() | self.act.val();
        if self.led_tick.val() {
            self.led_prev.d.next = self.led_recent.q.val() | self.act.val();
            self.led_recent.d.next = 0.into();
        }
        self.led.next = bit_cast::<8, 7>(self.led_recent.q.val() | self.led_prev.q.val())
            .replace_bit(7, self.overflow.q.val());
        if self.rst.val() {
            self.dropped.d.next = 0.into();
            self.overflow.d.next = false;
            self.status_pending.d.next = false;
            self.led_recent.d.next = 0.into();
            self.led_prev.d.next = 0.into();
        }
    }
}

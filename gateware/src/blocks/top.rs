//! Top level for the DE0-Nano: instantiates the blocks and wires them; it holds no logic of
//! its own.
//!
//! ```text
//! reset_n → ResetSync ─ rst → every block
//!           Ticker ─ now, epoch → channels; led_rollover → LedStretcher; status_rollover → StatusScheduler
//! sensors → Channel × N ─ slots → Arbiter → PulseFifo → Framer → UartTx → uart_tx
//!             │  pend_next → Gather → Grant ─ one-hot grant → Arbiter, channels
//!             │  lost → Gather ─ count → DropCounter ← rejected (PulseFifo)
//!             └  light → Gather → LedStretcher → led
//! DropCounter ─ dropped → StatusScheduler ─ request → Framer
//! ```
//!
//! Each cycle the grant names the lowest-numbered channel with a finished pulse (decided a cycle
//! ahead and registered); the arbiter routes that slot to the FIFO, which takes it or, when
//! full, refuses it as dropped. A sync flash that ends on every channel in the same tick
//! therefore leaves in channel order, one pulse per tick, and the per-channel slots hold the
//! others meanwhile.

use rust_hdl::prelude::*;

use super::arbiter::Arbiter;
use super::channel::Channel;
use super::drops::DropCounter;
use super::fifo::PulseFifo;
use super::framer::Framer;
use super::gather::Gather;
use super::grant::Grant;
use super::leds::LedStretcher;
use super::reset_sync::ResetSync;
use super::self_test::SelfTest;
use super::status::StatusScheduler;
use super::ticker::Ticker;
use super::uart::UartTx;
use crate::{GatewareParams, SelfTestMode};
use lighthouse_lh1::selftest::{SelfTestPattern, SELF_TEST};

#[derive(LogicBlock)]
pub struct Top<const F: usize, const FP1: usize> {
    pub clock: Signal<In, Clock>,
    /// KEY0, low while pressed.
    pub reset_n: Signal<In, Bit>,
    /// Sensor pins; bits at and above the channel count are ignored.
    pub sensors: Signal<In, Bits<32>>,
    pub uart_tx: Signal<Out, Bit>,
    pub led: Signal<Out, Bits<8>>,
    reset_sync: ResetSync,
    pub(crate) ticker: Ticker,
    pub channels: Vec<Channel>,
    gather_full_next: Gather,
    gather_lost: Gather,
    gather_light: Gather,
    grant: Grant,
    arbiter: Arbiter,
    pub fifo: PulseFifo<F, FP1>,
    drops: DropCounter,
    pub(crate) status: StatusScheduler,
    pub framer: Framer,
    pub uart: UartTx,
    leds: LedStretcher,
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
            reset_sync: Default::default(),
            ticker: Default::default(),
            channels,
            gather_full_next: Gather::new(params.sensors),
            gather_lost: Gather::new(params.sensors),
            gather_light: Gather::new(params.sensors),
            grant: Default::default(),
            arbiter: Arbiter::new(params.sensors, params.glitch_ticks),
            fifo: Default::default(),
            drops: Default::default(),
            status: Default::default(),
            framer: Framer::new(params.clock_hz, params.sensors as u8),
            uart: UartTx::new(params.divisor()),
            leds: Default::default(),
        }
    }
}

impl<const F: usize, const FP1: usize> Logic for Top<F, FP1> {
    #[hdl_gen]
    fn update(&mut self) {
        clock!(self, clock, reset_sync, ticker, grant, fifo, drops, status, framer, uart, leds);
        self.reset_sync.reset_n.next = self.reset_n.val();
        self.ticker.rst.next = self.reset_sync.rst.val();
        for i in 0..self.channels.len() {
            self.channels[i].clock.next = self.clock.val();
            self.channels[i].rst.next = self.reset_sync.rst.val();
            self.channels[i].pin.next = self.sensors.val().get_bit(i);
            self.channels[i].now.next = self.ticker.now.val();
            self.channels[i].epoch.next = self.ticker.epoch.val();
            self.channels[i].grant.next = self.grant.grant.val().get_bit(i);
            self.gather_full_next.bits[i].next = self.channels[i].pend_next.val();
            self.gather_lost.bits[i].next = self.channels[i].lost.val();
            self.gather_light.bits[i].next = self.channels[i].light.val();
            self.arbiter.rise[i].next = self.channels[i].rise.val();
            self.arbiter.fall[i].next = self.channels[i].fall.val();
            self.arbiter.sat[i].next = self.channels[i].sat.val();
        }
        self.grant.full_next.next = self.gather_full_next.out.val();
        self.arbiter.grant.next = self.grant.grant.val();
        self.fifo.rst.next = self.reset_sync.rst.val();
        self.fifo.push.next = self.arbiter.any.val();
        self.fifo.rise_in.next = self.arbiter.rise_out.val();
        self.fifo.meta_in.next = self.arbiter.meta.val();
        self.fifo.read.next = self.framer.fifo_read.val();
        self.drops.rst.next = self.reset_sync.rst.val();
        self.drops.lost_count.next = self.gather_lost.count.val();
        self.drops.rejected.next = self.fifo.rejected.val();
        self.status.rst.next = self.reset_sync.rst.val();
        self.status.rollover.next = self.ticker.status_rollover.val();
        self.status.now.next = self.ticker.now.val();
        self.status.dropped.next = self.drops.dropped.val();
        self.status.take.next = self.framer.status_take.val();
        self.framer.rst.next = self.reset_sync.rst.val();
        self.framer.status_pending.next = self.status.pending.val();
        self.framer.status_now.next = self.status.request_now.val();
        self.framer.status_dropped.next = self.status.request_dropped.val();
        self.framer.fifo_empty.next = self.fifo.empty.val();
        self.framer.fifo_rise.next = self.fifo.rise_out.val();
        self.framer.fifo_meta.next = self.fifo.meta_out.val();
        self.framer.uart_ready.next = self.uart.ready.val();
        self.uart.rst.next = self.reset_sync.rst.val();
        self.uart.start.next = self.framer.uart_start.val();
        self.uart.data.next = self.framer.uart_data.val();
        self.uart_tx.next = self.uart.tx.val();
        self.leds.rst.next = self.reset_sync.rst.val();
        self.leds.light.next = self.gather_light.out.val();
        self.leds.rollover.next = self.ticker.led_rollover.val();
        self.leds.any_dropped.next = self.drops.any_dropped.val();
        self.led.next = self.leds.led.val();
    }
}

/// The top level of a `--self-test` build: [`Top`] with the self-test generator in front of
/// its sensor pins. While the generator is active the core sees the generated light as pin
/// levels of the build's polarity (so it passes the synchronisers, the polarity and the glitch
/// filters as a sensor's light would); otherwise it sees the pins. A build without self-test
/// uses [`Top`] alone, so its Verilog does not change.
#[derive(LogicBlock)]
pub struct SelfTestTop<const F: usize, const FP1: usize> {
    pub clock: Signal<In, Clock>,
    /// KEY0, low while pressed.
    pub reset_n: Signal<In, Bit>,
    /// KEY1, low while pressed: the generator drives the channels while it is held.
    pub key1_n: Signal<In, Bit>,
    pub sensors: Signal<In, Bits<32>>,
    pub uart_tx: Signal<Out, Bit>,
    pub led: Signal<Out, Bits<8>>,
    /// The pin level of darkness on every input.
    dark: Constant<Bits<32>>,
    pub generator: SelfTest,
    pub core: Top<F, FP1>,
}

impl<const F: usize, const FP1: usize> SelfTestTop<F, FP1> {
    /// The self-test top level for validated parameters with `self_test` on.
    pub fn new(params: &GatewareParams) -> Self {
        Self::with_pattern(params, &SELF_TEST)
    }

    /// The same generating another pattern: tests shrink the real one in time so that a whole
    /// OOTX frame fits a short simulation.
    pub fn with_pattern(params: &GatewareParams, pattern: &SelfTestPattern) -> Self {
        let always = match params.self_test {
            SelfTestMode::Off => panic!("SelfTestTop needs a self-test mode"),
            SelfTestMode::Key1 => false,
            SelfTestMode::Always => true,
        };
        let dark: u64 = if params.active_high { 0 } else { 0xFFFF_FFFF };
        Self {
            clock: Default::default(),
            reset_n: Default::default(),
            key1_n: Default::default(),
            sensors: Default::default(),
            uart_tx: Default::default(),
            led: Default::default(),
            dark: Constant::new(dark.into()),
            generator: SelfTest::new(pattern, always),
            core: Top::new(params),
        }
    }
}

impl<const F: usize, const FP1: usize> Logic for SelfTestTop<F, FP1> {
    #[hdl_gen]
    fn update(&mut self) {
        clock!(self, clock, generator, core);
        self.generator.key_n.next = self.key1_n.val();
        self.core.reset_n.next = self.reset_n.val();
        self.core.sensors.next = self.sensors.val();
        if self.generator.active.val() {
            self.core.sensors.next = self.generator.light.val() ^ self.dark.val();
        }
        self.uart_tx.next = self.core.uart_tx.val();
        self.led.next = self.core.led.val();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::self_test::pin_pulses;

    /// Steps a self-test top level from power-up to tick `until` with KEY1 held until
    /// `release` and the pins dark, and returns the UART bytes finished by then (sampled
    /// mid-bit, as the Icarus testbenches do).
    fn run(p: &GatewareParams, release: i64, until: i64) -> Vec<u8> {
        let mut top = SelfTestTop::<4, 5>::new(p);
        top.connect_all();
        let div = p.divisor() as i64;
        let (mut start, mut val, mut bytes) = (None::<i64>, 0u8, Vec::new());
        for k in -1..=until {
            top.reset_n.next = true;
            top.key1_n.next = k >= release;
            top.sensors.next = 0xFFFF_FFFFu64.into();
            top.clock.next = Clock { clk: false };
            assert!(simulate(&mut top, 1_000));
            top.clock.next = Clock { clk: true };
            assert!(simulate(&mut top, 1_000));
            if k < 0 {
                continue;
            }
            let line = top.uart_tx.val();
            match start {
                None if !line => (start, val) = (Some(k), 0),
                None => {}
                Some(t0) => {
                    let off = k - t0 - div / 2;
                    if off >= 0 && off % div == 0 {
                        let bit = off / div;
                        if (1..=8).contains(&bit) && line {
                            val |= 1 << (bit - 1);
                        }
                        if bit == 9 {
                            if t0 - 1 + 10 * div <= until {
                                bytes.push(val);
                            }
                            start = None;
                        }
                    }
                }
            }
        }
        bytes
    }

    /// The first flash of the pattern, in rust-hdl, through the whole top level: the bytes of
    /// the software model given the pattern's definition as pin pulses, on KEY1 and always.
    #[test]
    fn the_first_flash_leaves_as_the_model_predicts() {
        for mode in [SelfTestMode::Key1, SelfTestMode::Always] {
            let p = GatewareParams {
                fifo_depth_log2: 4,
                self_test: mode,
                ..GatewareParams::with_sensors(4)
            };
            let until = 40_000u64;
            let bytes = run(&p, until as i64, until as i64);
            let plain = GatewareParams {
                self_test: SelfTestMode::Off,
                ..p.clone()
            };
            let want = crate::model_bytes(&plain, &pin_pulses(&SELF_TEST, 4, until), until);
            assert!(bytes == want, "{mode:?}");
            // A STATUS and the four flash pulses went out.
            let (frames, stats) = lighthouse_wire::decode_all(&bytes);
            assert_eq!((frames.len(), stats.bad_frames()), (5, 0), "{mode:?}");
        }
        // KEY1 released before the first flash: no pattern, only the STATUS.
        let p = GatewareParams {
            fifo_depth_log2: 4,
            self_test: SelfTestMode::Key1,
            ..GatewareParams::with_sensors(4)
        };
        let (frames, _) = lighthouse_wire::decode_all(&run(&p, 100, 30_000));
        assert_eq!(frames.len(), 1);
    }
}

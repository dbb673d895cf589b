//! The tick counter and its milestones: the 32-bit time stamp every pulse and STATUS carries,
//! and the three periodic strobes taken from it.
//!
//! * `epoch`: counter bits [15:0] are zero (every 2^16 ticks), for the channels' width
//!   saturation (`channel.rs`);
//! * `led_rollover`: bits [20:0] are zero (every 2^21 ticks, 42 ms at 50 MHz), the end of an
//!   activity period of the LEDs (`leds.rs`);
//! * `status_rollover`: bits [STATUS_PERIOD_BITS-1:0] are zero, a STATUS request (`status.rs`);
//!   the period is the wire format's, `lighthouse_wire::STATUS_PERIOD_BITS`.
//!
//! Why one block: the milestones are nested (each period is a multiple of the one before), so
//! each zero test only looks at the bits the shorter one did not, and they share its result.
//!
//! In step with the software model: the counter reads k in cycle k and restarts at 0 in the
//! cycle after reset (rule 1 of the behaviour contract, README.md); `model.rs` stamps with the
//! tick and raises STATUS requests at the multiples of 2^STATUS_PERIOD_BITS (rule 7). The
//! stepping loop (`harness.rs`) advances `counter` by hand over quiet time and takes its
//! milestones from the counter, as this block does.

use rust_hdl::prelude::*;

/// Counter bits [EPOCH_BITS-1:0] rolling over to zero are an epoch of the channels.
pub const EPOCH_BITS: u32 = 16;
/// Counter bits [LED_PERIOD_BITS-1:0] rolling over to zero end an LED activity period.
pub const LED_PERIOD_BITS: u32 = 21;
/// Counter bits [STATUS_PERIOD_BITS-1:0] rolling over to zero request a STATUS.
pub const STATUS_PERIOD_BITS: u32 = lighthouse_wire::STATUS_PERIOD_BITS;

// The zero tests are nested: epoch ⊃ LED period ⊃ STATUS period.
const _: () = assert!(EPOCH_BITS <= LED_PERIOD_BITS && LED_PERIOD_BITS <= STATUS_PERIOD_BITS);
const _: () = assert!(STATUS_PERIOD_BITS < 32);

/// Bits `lo..hi` set.
fn bit_range(lo: u32, hi: u32) -> Constant<Bits<32>> {
    Constant::new(((1u64 << hi) - (1u64 << lo)).into())
}

#[derive(LogicBlock)]
pub struct Ticker {
    pub clock: Signal<In, Clock>,
    pub rst: Signal<In, Bit>,
    /// The tick counter: k in cycle k, 0 in the first cycle after reset.
    pub now: Signal<Out, Bits<32>>,
    /// Counter bits [EPOCH_BITS-1:0] are zero in this cycle.
    pub epoch: Signal<Out, Bit>,
    /// Counter bits [LED_PERIOD_BITS-1:0] are zero in this cycle.
    pub led_rollover: Signal<Out, Bit>,
    /// Counter bits [STATUS_PERIOD_BITS-1:0] are zero in this cycle.
    pub status_rollover: Signal<Out, Bit>,
    epoch_mask: Constant<Bits<32>>,
    led_mask: Constant<Bits<32>>,
    status_mask: Constant<Bits<32>>,
    pub(crate) counter: DFF<Bits<32>>,
}

impl Default for Ticker {
    fn default() -> Self {
        Self {
            clock: Default::default(),
            rst: Default::default(),
            now: Default::default(),
            epoch: Default::default(),
            led_rollover: Default::default(),
            status_rollover: Default::default(),
            epoch_mask: bit_range(0, EPOCH_BITS),
            led_mask: bit_range(EPOCH_BITS, LED_PERIOD_BITS),
            status_mask: bit_range(LED_PERIOD_BITS, STATUS_PERIOD_BITS),
            counter: Default::default(),
        }
    }
}

impl Logic for Ticker {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, counter);
        self.now.next = self.counter.q.val();
        self.counter.d.next = self.counter.q.val() + 1;
        if self.rst.val() {
            self.counter.d.next = 0.into();
        }
        self.epoch.next = !(self.counter.q.val() & self.epoch_mask.val()).any();
        self.led_rollover.next = self.epoch.val() & !(self.counter.q.val() & self.led_mask.val()).any();
        self.status_rollover.next =
            self.led_rollover.val() & !(self.counter.q.val() & self.status_mask.val()).any();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period; returns (now, epoch, led, status) in the cycle after the edge.
    fn tick(t: &mut Ticker, rst: bool) -> (u64, bool, bool, bool) {
        t.rst.next = rst;
        t.clock.next = Clock { clk: false };
        assert!(simulate(t, 100));
        t.clock.next = Clock { clk: true };
        assert!(simulate(t, 100));
        (
            t.now.val().to_u64(),
            t.epoch.val(),
            t.led_rollover.val(),
            t.status_rollover.val(),
        )
    }

    /// Starts the counter so that it reads `from` in the next cycle, as the stepping loop's
    /// jumps over quiet time do.
    fn preload(t: &mut Ticker, from: u64) {
        t.counter.q.next = (from.wrapping_sub(1) & 0xFFFF_FFFF).into();
        assert!(simulate(t, 100));
    }

    #[test]
    fn counts_from_zero_after_reset_and_wraps() {
        let mut t = Ticker::default();
        t.connect_all();
        // Power-up in reset (the reset synchroniser's first edges): cycle 0 reads 0.
        tick(&mut t, true);
        let seen: Vec<u64> = (0..5).map(|_| tick(&mut t, false).0).collect();
        assert_eq!(seen, vec![1, 2, 3, 4, 5]);
        // Reset at one edge: the next cycle reads 0.
        assert_eq!(tick(&mut t, true).0, 0);
        assert_eq!(tick(&mut t, false).0, 1);
        preload(&mut t, 0xFFFF_FFFE);
        let seen: Vec<u64> = (0..3).map(|_| tick(&mut t, false).0).collect();
        assert_eq!(seen, vec![0xFFFF_FFFE, 0xFFFF_FFFF, 0]);
    }

    #[test]
    fn milestones_fire_exactly_at_their_rollovers() {
        let mut t = Ticker::default();
        t.connect_all();
        tick(&mut t, true);
        let status = 1u64 << STATUS_PERIOD_BITS;
        // (counter value, epoch, LED, STATUS) around each milestone and a few that are none.
        for (at, want) in [
            (0u64, (true, true, true)),
            (1, (false, false, false)),
            (1 << EPOCH_BITS, (true, false, false)),
            (3 << EPOCH_BITS, (true, false, false)),
            ((1 << EPOCH_BITS) + 1, (false, false, false)),
            (1 << LED_PERIOD_BITS, (true, true, false)),
            (5 << LED_PERIOD_BITS, (true, true, false)),
            (status, (true, true, true)),
            (3 * status, (true, true, true)),
            (status - 1, (false, false, false)),
            (0xFFFF_FFFF, (false, false, false)),
        ] {
            preload(&mut t, at.wrapping_sub(1));
            let before = tick(&mut t, false);
            let here = tick(&mut t, false);
            let after = tick(&mut t, false);
            assert_eq!(here.0, at & 0xFFFF_FFFF);
            assert_eq!((here.1, here.2, here.3), want, "counter {at:#x}");
            // Strobes last one cycle (none of these neighbours is a milestone).
            if at % 2 == 0 {
                assert!(!before.1 && !after.1, "counter {at:#x}");
            }
        }
    }
}

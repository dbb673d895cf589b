//! The LED stretcher: LED[k], k = 0..6, shows activity of the channels c with c mod 7 = k,
//! stretched so a human sees a 2 µs sweep hit; LED[7] shows that a pulse was dropped.
//!
//! Activity is remembered per activity period (2^LED_PERIOD_BITS ticks, from
//! `Ticker::led_rollover`): an LED is on while its group showed light in the current or the
//! previous period, i.e. for 42–84 ms at 50 MHz after the light. Two 7-bit registers do that
//! without a counter per LED.
//!
//! In step with the software model: the LEDs do not influence the byte stream, so `model.rs`
//! has nothing to mirror (rule 11 of the behaviour contract, README.md); the unit tests below
//! are the cycle-exact statement of rule 11.

use rust_hdl::prelude::*;

/// LEDs that show channel activity; channel c lights LED c mod ACTIVITY_LEDS.
pub const ACTIVITY_LEDS: u64 = 7;

/// Channels shown on activity LED `k`.
fn group(k: u64) -> Constant<Bits<32>> {
    Constant::new(
        (0..32u64)
            .filter(|c| c % ACTIVITY_LEDS == k)
            .map(|c| 1u64 << c)
            .sum::<u64>()
            .into(),
    )
}

#[derive(LogicBlock)]
pub struct LedStretcher {
    pub clock: Signal<In, Clock>,
    pub rst: Signal<In, Bit>,
    /// Filtered light state, one bit per channel (`Gather::out`).
    pub light: Signal<In, Bits<32>>,
    /// An activity period ends in this cycle.
    pub rollover: Signal<In, Bit>,
    /// Some pulse was dropped since reset (`DropCounter::any_dropped`): LED[7].
    pub any_dropped: Signal<In, Bit>,
    pub led: Signal<Out, Bits<8>>,
    group0: Constant<Bits<32>>,
    group1: Constant<Bits<32>>,
    group2: Constant<Bits<32>>,
    group3: Constant<Bits<32>>,
    group4: Constant<Bits<32>>,
    group5: Constant<Bits<32>>,
    group6: Constant<Bits<32>>,
    zero7: Constant<Bits<7>>,
    /// Groups that showed light in the current period, and in the previous one.
    current: DFF<Bits<7>>,
    previous: DFF<Bits<7>>,
    /// Groups with light in this cycle.
    active: Signal<Local, Bits<7>>,
}

impl Default for LedStretcher {
    fn default() -> Self {
        Self {
            clock: Default::default(),
            rst: Default::default(),
            light: Default::default(),
            rollover: Default::default(),
            any_dropped: Default::default(),
            led: Default::default(),
            group0: group(0),
            group1: group(1),
            group2: group(2),
            group3: group(3),
            group4: group(4),
            group5: group(5),
            group6: group(6),
            zero7: Constant::new(0u64.into()),
            current: Default::default(),
            previous: Default::default(),
            active: Default::default(),
        }
    }
}

impl Logic for LedStretcher {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, current, previous);
        self.active.next = self
            .zero7
            .val()
            .replace_bit(0, (self.light.val() & self.group0.val()).any())
            .replace_bit(1, (self.light.val() & self.group1.val()).any())
            .replace_bit(2, (self.light.val() & self.group2.val()).any())
            .replace_bit(3, (self.light.val() & self.group3.val()).any())
            .replace_bit(4, (self.light.val() & self.group4.val()).any())
            .replace_bit(5, (self.light.val() & self.group5.val()).any())
            .replace_bit(6, (self.light.val() & self.group6.val()).any());
        self.current.d.next = self.current.q.val() | self.active.val();
        if self.rollover.val() {
            self.previous.d.next = self.current.q.val() | self.active.val();
            self.current.d.next = 0.into();
        }
        self.led.next = bit_cast::<8, 7>(self.current.q.val() | self.previous.q.val())
            .replace_bit(7, self.any_dropped.val());
        if self.rst.val() {
            self.current.d.next = 0.into();
            self.previous.d.next = 0.into();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One clock period with these inputs in the cycle before the edge; returns the LEDs in
    /// the cycle after it.
    fn tick(l: &mut LedStretcher, rst: bool, light: u64, rollover: bool) -> u64 {
        l.rst.next = rst;
        l.light.next = light.into();
        l.rollover.next = rollover;
        l.clock.next = Clock { clk: false };
        assert!(simulate(l, 100));
        l.clock.next = Clock { clk: true };
        assert!(simulate(l, 100));
        l.led.val().to_u64()
    }

    #[test]
    fn channels_share_leds_by_their_number_mod_7() {
        let mut l = LedStretcher::default();
        l.connect_all();
        tick(&mut l, true, 0, false);
        for c in 0..32u64 {
            tick(&mut l, true, 0, false);
            assert_eq!(tick(&mut l, false, 1 << c, false), 1 << (c % 7), "channel {c}");
        }
        tick(&mut l, true, 0, false);
        assert_eq!(tick(&mut l, false, 0xFFFF_FFFF, false), 0x7F);
    }

    #[test]
    fn light_shows_for_the_rest_of_its_period_and_the_next() {
        let mut l = LedStretcher::default();
        l.connect_all();
        tick(&mut l, true, 0, false);
        // One cycle of light on channel 3 in period 0: on from the next cycle.
        assert_eq!(tick(&mut l, false, 0, false), 0);
        assert_eq!(tick(&mut l, false, 1 << 3, false), 1 << 3);
        assert_eq!(tick(&mut l, false, 0, false), 1 << 3);
        // End of period 0, then of period 1: still on through period 1, off after.
        assert_eq!(tick(&mut l, false, 0, true), 1 << 3);
        assert_eq!(tick(&mut l, false, 0, false), 1 << 3);
        assert_eq!(tick(&mut l, false, 0, true), 0);
        // Light in the very cycle a period ends counts for the period that ended.
        assert_eq!(tick(&mut l, false, 1 << 1, true), 1 << 1);
        assert_eq!(tick(&mut l, false, 0, true), 0);
        // Reset clears everything.
        tick(&mut l, false, 1, false);
        assert_eq!(tick(&mut l, true, 1, false), 0);
    }

    #[test]
    fn led_7_follows_the_drop_flag() {
        let mut l = LedStretcher::default();
        l.connect_all();
        tick(&mut l, true, 0, false);
        l.any_dropped.next = true;
        assert!(simulate(&mut l, 100));
        assert_eq!(l.led.val().to_u64(), 0x80);
        assert_eq!(tick(&mut l, false, 1, false), 0x81);
    }
}

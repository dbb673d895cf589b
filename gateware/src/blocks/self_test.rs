//! The self-test generator (`lighthouse gateware --self-test`): while KEY1 is held, or always,
//! it drives every capture channel with the LH1-like pattern of `lighthouse_lh1::selftest`,
//! so that board, gateware, link and decoder can be checked with no sensor and no base
//! station.
//!
//! Its constants and its OOTX ROM are computed at elaboration from the pattern's one
//! definition ([`SelfTestPattern`]); nothing of the pattern is written here. Small by design
//! (gateware/README.md, "Resources"): one unit counter and one window counter shared by all
//! channels, the OOTX frame as a constant indexed by the window number, and the sweep as a
//! one-hot token shifted from channel to channel once a unit (flip-flops with an enable, no
//! comparator per channel). Its output is the light of each channel; the top level
//! (`top.rs`, `SelfTestTop`) turns it into pin levels and puts it in front of the sensor pins,
//! so the generated signal goes through the whole input path (synchroniser, polarity, glitch
//! filter) as a sensor's would.
//!
//! The generator has no reset: it runs from power-up (its flip-flops power up at 0, generator
//! cycle 0 of the definition), so KEY0 restarts the capture, not the pattern. KEY1 goes
//! through two flip-flops, inverted before them so that their power-up 0 reads "not held".

use lighthouse_lh1::selftest::SelfTestPattern;
use rust_hdl::prelude::*;

use crate::PinPulse;

/// Units a window can have (the unit and window counters are this wide).
const COUNTER_BITS: u32 = 10;
/// OOTX bits the ROM can hold (the bit index is 9 bits wide).
const ROM_BITS: usize = 512;

#[derive(LogicBlock)]
pub struct SelfTest {
    pub clock: Signal<In, Clock>,
    /// KEY1, low while pressed.
    pub key_n: Signal<In, Bit>,
    /// The generator drives the channels in this cycle (KEY1 held, or always).
    pub active: Signal<Out, Bit>,
    /// Light per channel in this cycle, bit c for channel c (before the pins' polarity).
    pub light: Signal<Out, Bits<32>>,
    always_on: Constant<Bit>,
    unit_last: Constant<Bits<10>>,
    window_last: Constant<Bits<10>>,
    bits_last: Constant<Bits<9>>,
    flash_start: Constant<Bits<10>>,
    /// The unit in which a flash of code index 0, 1, 2, 3 is over.
    flash_end0: Constant<Bits<10>>,
    flash_end1: Constant<Bits<10>>,
    flash_end2: Constant<Bits<10>>,
    flash_end3: Constant<Bits<10>>,
    /// The unit at whose end channel 0's sweep pulse starts, per axis.
    insert_theta: Constant<Bits<10>>,
    insert_phi: Constant<Bits<10>>,
    /// The OOTX frame, bit k for window k.
    rom: Constant<Bits<512>>,
    all_lit: Constant<Bits<32>>,
    first: Constant<Bits<32>>,
    data: Signal<Local, Bit>,
    flash_end: Signal<Local, Bits<10>>,
    insert_at: Signal<Local, Bits<10>>,
    sub: DFF<Bits<10>>,
    unit: DFF<Bits<10>>,
    bit_index: DFF<Bits<9>>,
    axis: DFF<Bit>,
    token: DFF<Bits<32>>,
    key_meta: DFF<Bit>,
    key_held: DFF<Bit>,
}

fn units(v: u32) -> Constant<Bits<10>> {
    assert!(v < 1 << COUNTER_BITS, "{v} units do not fit the counters");
    Constant::new((v as u64).into())
}

impl SelfTest {
    /// The generator of `pattern`; `always`: active without KEY1.
    pub fn new(pattern: &SelfTestPattern, always: bool) -> Self {
        let bits = pattern.ootx_bits();
        assert!(bits.len() <= ROM_BITS, "an OOTX frame of {} bits", bits.len());
        let rom = bits
            .iter()
            .enumerate()
            .fold(Bits::<512>::default(), |r, (k, &b)| r.replace_bit(k, b));
        let flash_end = |k: u32| units(pattern.flash_unit + pattern.sync_units + k);
        let insert = |u: u32| {
            assert!(u > pattern.flash_unit, "a sweep must start after its flash");
            units(u - 1)
        };
        Self {
            clock: Default::default(),
            key_n: Default::default(),
            active: Default::default(),
            light: Default::default(),
            always_on: Constant::new(always),
            unit_last: units(pattern.unit_ticks - 1),
            window_last: units(pattern.window_units - 1),
            bits_last: Constant::new((bits.len() as u64 - 1).into()),
            flash_start: units(pattern.flash_unit),
            flash_end0: flash_end(0),
            flash_end1: flash_end(1),
            flash_end2: flash_end(2),
            flash_end3: flash_end(3),
            insert_theta: insert(pattern.sweep_unit[0]),
            insert_phi: insert(pattern.sweep_unit[1]),
            rom: Constant::new(rom),
            all_lit: Constant::new(0xFFFF_FFFFu64.into()),
            first: Constant::new(1u64.into()),
            data: Default::default(),
            flash_end: Default::default(),
            insert_at: Default::default(),
            sub: Default::default(),
            unit: Default::default(),
            bit_index: Default::default(),
            axis: Default::default(),
            token: Default::default(),
            key_meta: Default::default(),
            key_held: Default::default(),
        }
    }
}

impl Logic for SelfTest {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, sub, unit, bit_index, axis, token, key_meta, key_held);
        self.key_meta.d.next = !self.key_n.val();
        self.key_held.d.next = self.key_meta.q.val();
        self.active.next = self.always_on.val() | self.key_held.q.val();
        // The window's sync code: axis from the window's parity, data from the ROM.
        self.data.next = self.rom.val().get_bit(self.bit_index.q.val().index());
        self.flash_end.next = self.flash_end0.val();
        if self.axis.q.val() {
            self.flash_end.next = self.flash_end1.val();
        }
        if self.data.val() {
            self.flash_end.next = self.flash_end2.val();
            if self.axis.q.val() {
                self.flash_end.next = self.flash_end3.val();
            }
        }
        self.insert_at.next = self.insert_theta.val();
        if self.axis.q.val() {
            self.insert_at.next = self.insert_phi.val();
        }
        self.light.next = self.token.q.val();
        if (self.unit.q.val() >= self.flash_start.val()) & (self.unit.q.val() < self.flash_end.val()) {
            self.light.next = self.all_lit.val();
        }
        // Counters: cycle in unit, unit in window, window in OOTX frame; the token moves on
        // at every unit's end.
        self.sub.d.next = self.sub.q.val() + 1;
        if self.sub.q.val() == self.unit_last.val() {
            self.sub.d.next = 0.into();
            self.unit.d.next = self.unit.q.val() + 1;
            self.token.d.next = self.token.q.val() << 1;
            if self.unit.q.val() == self.insert_at.val() {
                self.token.d.next = (self.token.q.val() << 1) | self.first.val();
            }
            if self.unit.q.val() == self.window_last.val() {
                self.unit.d.next = 0.into();
                self.axis.d.next = !self.axis.q.val();
                self.bit_index.d.next = self.bit_index.q.val() + 1;
                if self.bit_index.q.val() == self.bits_last.val() {
                    self.bit_index.d.next = 0.into();
                }
            }
        }
    }
}

/// The pattern's light on channels `0..channels` as the capture's pin pulses ([`PinPulse`]:
/// the first synchroniser flop samples light at edges `start..end`), for a generator active
/// from power-up, up to generator cycle `until`: what the software model is given to predict a
/// self-test build's bytes. Light in generator cycles `g..h` is sampled at edges `g − 1 ..
/// h − 1` (generator cycle 0 is the period before the first edge, edge −1 of the behaviour
/// contract), so the capture stamps it `rise = g`.
pub fn pin_pulses(pattern: &SelfTestPattern, channels: usize, until: u64) -> Vec<PinPulse> {
    assert!(pattern.flash_unit > 0, "light from power-up has no pin pulse");
    pattern
        .lights(channels as u8, until)
        .into_iter()
        .map(|l| PinPulse {
            channel: l.channel,
            start: l.start - 1,
            end: l.end - 1,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_lh1::selftest::{Light, SELF_TEST};

    /// The generator's outputs in the current cycle: (active, light).
    fn read(g: &SelfTest) -> (bool, u32) {
        (g.active.val(), g.light.val().to_u32())
    }

    fn edge(g: &mut SelfTest, key_n: bool) {
        g.key_n.next = key_n;
        g.clock.next = Clock { clk: false };
        assert!(simulate(g, 100));
        g.clock.next = Clock { clk: true };
        assert!(simulate(g, 100));
    }

    /// Channel light words per generator cycle from the definition.
    fn expected(lights: &[Light], cycles: u64) -> Vec<u32> {
        let mut want = vec![0u32; cycles as usize];
        for l in lights {
            for g in l.start..l.end.min(cycles) {
                want[g as usize] |= 1 << l.channel;
            }
        }
        want
    }

    /// A pattern with the real one's OOTX frame and shape, shrunk in time so that a whole
    /// frame and its repetition pass in a short test.
    const SMALL: SelfTestPattern = SelfTestPattern {
        unit_ticks: 3,
        window_units: 90,
        flash_unit: 1,
        sync_units: 2,
        sweep_unit: [12, 50],
    };

    #[test]
    fn generates_the_definition_cycle_for_cycle_over_a_whole_ootx_frame() {
        let mut g = SelfTest::new(&SMALL, true);
        g.connect_all();
        let frame = SMALL.ootx_bits().len() as u64 * SMALL.window_ticks();
        let cycles = frame + 3 * SMALL.window_ticks();
        let want = expected(&SMALL.lights(32, cycles), cycles);
        // The span holds flashes of all four codes (the frame has data bits 0 and 1).
        let mut runs = std::collections::BTreeSet::new();
        let mut run = 0;
        for &w in &want {
            if w == u32::MAX {
                run += 1;
            } else if run > 0 {
                runs.insert(run);
                run = 0;
            }
        }
        assert_eq!(runs.into_iter().collect::<Vec<_>>(), [6, 9, 12, 15]);
        g.key_n.next = true;
        assert!(simulate(&mut g, 100));
        for (cycle, &w) in want.iter().enumerate() {
            let (active, light) = read(&g);
            assert!(active);
            assert_eq!(light, w, "generator cycle {cycle}: {light:08x} against {w:08x}");
            edge(&mut g, true);
        }
    }

    #[test]
    fn key1_switches_it_on_two_edges_after_the_press_and_off_after_the_release() {
        let mut g = SelfTest::new(&SMALL, false);
        g.connect_all();
        g.key_n.next = true;
        assert!(simulate(&mut g, 100));
        // Not held at power-up, although the synchroniser's flops power up at 0.
        assert!(!read(&g).0);
        edge(&mut g, true);
        assert!(!read(&g).0);
        let seen: Vec<bool> = [false, false, false, true, true, true]
            .iter()
            .map(|&k| {
                edge(&mut g, k);
                read(&g).0
            })
            .collect();
        // Pressed before the first of these edges, released before the fourth: active from the
        // second edge (two flip-flops) to the fourth (the first flop has seen the release).
        assert_eq!(seen, [false, true, true, true, false, false]);
    }

    #[test]
    fn the_real_pattern_fits_the_counters_and_the_rom() {
        let g = SelfTest::new(&SELF_TEST, false);
        let bits = SELF_TEST.ootx_bits();
        for (k, &b) in bits.iter().enumerate() {
            assert_eq!(g.rom.val().get_bit(k), b, "ROM bit {k}");
        }
        assert_eq!(g.bits_last.val().to_u64() + 1, bits.len() as u64);
        assert_eq!(g.window_last.val().to_u64() + 1, SELF_TEST.window_units as u64);
    }
}

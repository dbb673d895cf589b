//! The arbiter's multiplexer: routes the granted channel's slot to the FIFO and computes the
//! reported rise and the width there, once for all channels.
//!
//! The grant itself (the lowest-numbered channel whose slot will be full in the next cycle) is
//! computed a cycle ahead and registered (`grant.rs`), so the multiplexer is a plain AND-OR of
//! a one-hot register with each slot (50 bits per channel), which Yosys maps to fewer LUTs than
//! a priority chain feeding the select lines. Doing the 17-bit width subtraction, the
//! saturation and the rise correction after the multiplexer, not per channel, is the other
//! half of what keeps a 32-channel build small (gateware/README.md, "Resources").
//!
//! The channel stamps its filter's decision, G − 1 ticks after the synchronised input first
//! showed light; the arbiter subtracts that constant, so the reported rise does not depend on G.
//!
//! It is written by hand (Rust `update` plus `Verilog::Custom`) because rust-hdl 0.46 kernels
//! cannot accumulate across a loop over channels (see `gather.rs`); the Icarus co-simulation
//! (`tests/cosim.rs`) holds the two descriptions together. In step with the software model:
//! `model.rs` reports `rise = s + 1` and `width = min(e − s, 65535)` for a kept run s..e and
//! takes the lowest-numbered full slot in each cycle (rules 3 and 5 of the behaviour contract,
//! README.md).

use rust_hdl::prelude::*;

#[derive(LogicBlock)]
pub struct Arbiter {
    /// One-hot: the granted channel (registered; zero when no slot is full).
    pub grant: Signal<In, Bits<32>>,
    /// Per channel: counter at the rise, low 17 counter bits at the fall, width saturated.
    pub rise: Vec<Signal<In, Bits<32>>>,
    pub fall: Vec<Signal<In, Bits<17>>>,
    pub sat: Vec<Signal<In, Bit>>,
    /// Some slot is granted.
    pub any: Signal<Out, Bit>,
    /// Reported rise of the granted slot: its stamp minus G − 1 (0 − (G − 1) when none).
    pub rise_out: Signal<Out, Bits<32>>,
    /// `channel << 16 | width` of the granted slot (0 when none): the FIFO's second word.
    pub meta: Signal<Out, Bits<24>>,
    /// G − 1: how much later than the rise the channel stamps it.
    rise_offset: Constant<Bits<32>>,
}

impl Arbiter {
    /// `glitch_ticks` is G, the channels' filter length.
    pub fn new(channels: usize, glitch_ticks: u32) -> Self {
        assert!((1..=32).contains(&channels));
        assert!(glitch_ticks >= 1);
        fn v<D: Direction, T: Synth>(n: usize) -> Vec<Signal<D, T>> {
            (0..n).map(|_| Signal::default()).collect()
        }
        Self {
            grant: Default::default(),
            rise: v(channels),
            fall: v(channels),
            sat: v(channels),
            any: Default::default(),
            rise_out: Default::default(),
            meta: Default::default(),
            rise_offset: Constant::new(((glitch_ticks - 1) as u64).into()),
        }
    }

    fn offset(&self) -> u64 {
        self.rise_offset.val().to_u64()
    }
}

/// The 16-bit saturating width from the 17-bit stamps (see `channel.rs` for why 17 suffice).
pub fn width(rise: u64, fall17: u64, sat: bool) -> u64 {
    let diff = fall17.wrapping_sub(rise) & 0x1_FFFF;
    if sat || diff > 0xFFFF {
        0xFFFF
    } else {
        diff
    }
}

impl Logic for Arbiter {
    fn update(&mut self) {
        let g = self.grant.val().to_u64();
        let i = g.trailing_zeros() as usize;
        self.any.next = g != 0;
        let mut rise = 0;
        self.meta.next = 0.into();
        if g != 0 && i < self.rise.len() {
            rise = self.rise[i].val().to_u64();
            let w = width(rise, self.fall[i].val().to_u64(), self.sat[i].val());
            self.meta.next = ((i as u64) << 16 | w).into();
        }
        self.rise_out.next = (rise.wrapping_sub(self.offset()) & 0xFFFF_FFFF).into();
    }

    fn connect(&mut self) {
        self.any.connect();
        self.rise_out.connect();
        self.meta.connect();
    }

    fn hdl(&self) -> Verilog {
        let mut code = String::from(
            "reg [7:0] index;\nreg [31:0] rise_sel;\nreg [16:0] fall_sel;\nreg sat_sel;\n\
             reg [16:0] diff;\nalways @(*) begin\n    index = 8'h0;\n    rise_sel = 32'h0;\n    \
             fall_sel = 17'h0;\n    sat_sel = 1'b0;\n",
        );
        for i in 0..self.rise.len() {
            code.push_str(&format!(
                "    index = index | ({{8{{grant[{i}]}}}} & 8'd{i});\n    \
                 rise_sel = rise_sel | ({{32{{grant[{i}]}}}} & rise${i});\n    \
                 fall_sel = fall_sel | ({{17{{grant[{i}]}}}} & fall${i});\n    \
                 sat_sel = sat_sel | (grant[{i}] & sat${i});\n"
            ));
        }
        code.push_str(
            "    any = |grant;\n    rise_out = rise_sel - rise_offset;\n    \
             diff = fall_sel - rise_sel[16:0];\n    \
             meta = any ? {index, (sat_sel | diff[16]) ? 16'hffff : diff[15:0]} : 24'h0;\nend\n",
        );
        Verilog::Custom(code)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_granted_slot_leaves_with_its_rise_corrected() {
        let mut a = Arbiter::new(3, 3);
        a.connect_all();
        for (i, (rise, fall, sat)) in [(100u64, 350u64, false), (0xFFFF_FFF0, 0x10, false), (7, 8, true)]
            .into_iter()
            .enumerate()
        {
            a.rise[i].next = rise.into();
            a.fall[i].next = fall.into();
            a.sat[i].next = sat;
        }
        let out = |a: &mut Arbiter, grant: u64| {
            a.grant.next = grant.into();
            assert!(simulate(a, 100));
            (a.any.val(), a.rise_out.val().to_u64(), a.meta.val().to_u64())
        };
        // G = 3: the stamps are taken G - 1 = 2 ticks after the reported rise.
        assert_eq!(out(&mut a, 0), (false, 0xFFFF_FFFE, 0));
        assert_eq!(out(&mut a, 1 << 0), (true, 98, 250));
        assert_eq!(out(&mut a, 1 << 1), (true, 0xFFFF_FFEE, 1 << 16 | 0x20));
        assert_eq!(out(&mut a, 1 << 2), (true, 5, 2 << 16 | 0xFFFF));
    }

    #[test]
    fn width_from_stamps_saturates_and_wraps() {
        assert_eq!(width(100, 350, false), 250);
        // The fall stamp keeps 17 bits: a rise near 2^32 and a fall after the wrap.
        assert_eq!(width(0xFFFF_FFF0, 0x10, false), 0x20);
        assert_eq!(width(5, 5 + 0xFFFF, false), 0xFFFF);
        assert_eq!(width(5, 5 + 0x1_0000, false), 0xFFFF);
        assert_eq!(width(5, 6, true), 0xFFFF);
    }
}

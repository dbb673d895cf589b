//! The arbiter's multiplexer: routes the granted channel's slot to the FIFO and computes its
//! width there, once for all channels.
//!
//! The grant itself (the lowest-numbered channel whose slot will be full in the next cycle) is
//! computed a cycle ahead and registered in the top level, so the multiplexer is a plain AND-OR
//! of a one-hot register with each slot (50 bits per channel): Yosys maps that to about 0.66
//! LUT per input bit, against about 0.85 when the priority chain feeds the select lines
//! combinationally. Doing the 17-bit width subtraction and the saturation after the
//! multiplexer, not per channel, is the other half of what keeps a 32-channel build small
//! (gateware/README.md, "Resources").
//!
//! It is written by hand (Rust `update` plus `Verilog::Custom`) because rust-hdl 0.46 kernels
//! cannot accumulate across a loop over channels (see `gather.rs`); the Icarus co-simulation
//! (`tests/cosim.rs`) holds the two descriptions together.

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
    /// Rise stamp of the granted slot (0 when none).
    pub rise_out: Signal<Out, Bits<32>>,
    /// `channel << 16 | width` of the granted slot (0 when none): the FIFO's second word.
    pub meta: Signal<Out, Bits<24>>,
}

impl Arbiter {
    pub fn new(channels: usize) -> Self {
        assert!((1..=32).contains(&channels));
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
        }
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
        if g != 0 && i < self.rise.len() {
            let rise = self.rise[i].val();
            let w = width(rise.to_u64(), self.fall[i].val().to_u64(), self.sat[i].val());
            self.rise_out.next = rise;
            self.meta.next = ((i as u64) << 16 | w).into();
        } else {
            self.rise_out.next = 0.into();
            self.meta.next = 0.into();
        }
    }

    fn connect(&mut self) {
        self.any.connect();
        self.rise_out.connect();
        self.meta.connect();
    }

    fn hdl(&self) -> Verilog {
        let mut code = String::from(
            "reg [7:0] index;\nreg [16:0] fall_sel;\nreg sat_sel;\nreg [16:0] diff;\n\
             always @(*) begin\n    index = 8'h0;\n    rise_out = 32'h0;\n    \
             fall_sel = 17'h0;\n    sat_sel = 1'b0;\n",
        );
        for i in 0..self.rise.len() {
            code.push_str(&format!(
                "    index = index | ({{8{{grant[{i}]}}}} & 8'd{i});\n    \
                 rise_out = rise_out | ({{32{{grant[{i}]}}}} & rise${i});\n    \
                 fall_sel = fall_sel | ({{17{{grant[{i}]}}}} & fall${i});\n    \
                 sat_sel = sat_sel | (grant[{i}] & sat${i});\n"
            ));
        }
        code.push_str(
            "    any = |grant;\n    diff = fall_sel - rise_out[16:0];\n    \
             meta = any ? {index, (sat_sel | diff[16]) ? 16'hffff : diff[15:0]} : 24'h0;\nend\n",
        );
        Verilog::Custom(code)
    }
}

#[cfg(test)]
mod tests {
    use super::width;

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

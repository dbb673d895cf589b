//! The synchroniser and the glitch filter's memory of one input: a shift register of the raw
//! pin, two flops of synchroniser followed by the last `G` synchronised samples.
//!
//! The filter flips when all `G` samples disagree with its state. That is the same rule as a
//! run counter that flips after `G` consecutive disagreeing samples (after a flip the older
//! samples agree with the new state, as the counter's restart from zero), but an AND of `G`
//! flip-flops costs far fewer LUTs than a counter and its compare (gateware/README.md,
//! "Resources"). Flip-flops are what the DE0-Nano's FPGA has plenty of.
//!
//! Written by hand (Rust `update` plus `Verilog::Custom`) because a variable-length shift in a
//! rust-hdl kernel goes through `BigUint` on every cycle. The Rust side behaves as rust-hdl's
//! `DFF` (powers up at 0, loads at the rising edge); `tests/cosim.rs` holds the Verilog to it.

use rust_hdl::prelude::*;

#[derive(LogicBlock)]
pub struct History {
    pub clock: Signal<In, Clock>,
    /// Raw pin.
    pub pin: Signal<In, Bit>,
    /// Bit 0: first synchroniser flop; bit 1: second; bits 1..=G: the last G samples, newest
    /// first (raw, before polarity).
    pub chain: Signal<Out, Bits<32>>,
    /// The newest synchronised sample after polarity: light.
    pub seen: Signal<Out, Bit>,
    /// All of the last G samples show light / all show dark.
    pub all_light: Signal<Out, Bit>,
    pub all_dark: Signal<Out, Bit>,
    /// G, and whether the pin is inverted (constants of the build).
    glitch: Constant<Bits<8>>,
    invert: Constant<Bit>,
}

impl History {
    pub fn new(glitch_ticks: usize, active_high: bool) -> Self {
        assert!((1..=16).contains(&glitch_ticks));
        Self {
            clock: Default::default(),
            pin: Default::default(),
            chain: Default::default(),
            seen: Default::default(),
            all_light: Default::default(),
            all_dark: Default::default(),
            glitch: Constant::new((glitch_ticks as u64).into()),
            invert: Constant::new(!active_high),
        }
    }

    fn g(&self) -> usize {
        self.glitch.val().to_u64() as usize
    }
}

impl Logic for History {
    fn update(&mut self) {
        let keep = (1u64 << (self.g() + 1)) - 1;
        if self.clock.pos_edge() {
            let c = self.chain.val().to_u64();
            self.chain.next = (((c << 1) | self.pin.val() as u64) & keep).into();
        }
        let g = (1u64 << self.g()) - 1;
        let s = ((self.chain.val().to_u64() >> 1) & g) ^ if self.invert.val() { g } else { 0 };
        self.seen.next = s & 1 == 1;
        self.all_light.next = s == g;
        self.all_dark.next = s == 0;
    }

    fn connect(&mut self) {
        self.chain.connect();
        self.seen.connect();
        self.all_light.connect();
        self.all_dark.connect();
    }

    fn hdl(&self) -> Verilog {
        let g = self.g();
        let inv = if self.invert.val() { 1 } else { 0 };
        let keep = (1u64 << (g + 1)) - 1;
        Verilog::Custom(format!(
            "wire [{gm}:0] s = chain[{g}:1] ^ {{{g}{{1'b{inv}}}}};\n\
             initial chain = 32'h0;\n\
             always @(posedge clock) chain <= {{chain[30:0], pin}} & 32'h{keep:x};\n\
             always @(*) begin\n    seen = s[0];\n    all_light = &s;\n    all_dark = ~|s;\nend\n",
            gm = g - 1,
        ))
    }
}

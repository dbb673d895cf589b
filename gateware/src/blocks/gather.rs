//! Packs one bit per channel into a vector and counts the set bits.
//!
//! rust-hdl 0.46 kernels cannot accumulate across loop iterations (reading `.next` is refused
//! and `set_bit` does not compile), so the grant (`grant.rs`), the drop count (`drops.rs`)
//! and the LEDs (`leds.rs`) read packed vectors built here. The Verilog is generated from the
//! same channel count and is one assignment per bit, so the two views cannot disagree.

use rust_hdl::prelude::*;

#[derive(LogicBlock)]
pub struct Gather {
    pub bits: Vec<Signal<In, Bit>>,
    pub out: Signal<Out, Bits<32>>,
    /// Number of set bits.
    pub count: Signal<Out, Bits<8>>,
}

impl Gather {
    pub fn new(count: usize) -> Self {
        assert!((1..=32).contains(&count));
        Self {
            bits: (0..count).map(|_| Signal::default()).collect(),
            out: Default::default(),
            count: Default::default(),
        }
    }
}

impl Logic for Gather {
    fn update(&mut self) {
        let mut v = 0u64;
        for (i, b) in self.bits.iter().enumerate() {
            if b.val() {
                v |= 1 << i;
            }
        }
        self.out.next = v.into();
        self.count.next = (v.count_ones() as u64).into();
    }

    fn connect(&mut self) {
        self.out.connect();
        self.count.connect();
    }

    fn hdl(&self) -> Verilog {
        let mut code = String::from("always @(*) begin\n    out = 32'h0;\n    count = 8'h0;\n");
        for i in 0..self.bits.len() {
            code.push_str(&format!(
                "    out[{i}] = bits${i};\n    count = count + {{7'h0, bits${i}}};\n"
            ));
        }
        code.push_str("end\n");
        Verilog::Custom(code)
    }
}

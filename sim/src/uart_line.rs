//! The UART line between the board and a receiver that may be set to another baud rate.
//!
//! A pseudo-terminal carries bytes, not a line at a baud rate, so a test of the host's baud
//! search cannot simply "send at 1 Mbaud": something has to decide what a receiver set to
//! 115,200 baud makes of a 1 Mbaud line. This module does it the way the hardware does: the
//! bytes become the line waveform at the sender's true rate (8N1, LSB first, idle high, the
//! gateware's rate being `clock_hz / divisor`, not the nominal one), and a receiver at its own
//! rate resamples it: it waits for a falling edge (a start bit), samples the start bit, eight
//! data bits and the stop bit at the middle of each of *its* bit times, and when the stop bit
//! reads low (a framing error) it delivers the byte as 0x00, which is what Linux hands to a
//! program for a framing error in raw mode (no `IGNPAR`, no `PARMRK`: termios(3)). Then it
//! looks for the next falling edge after its stop-bit sample, so a receiver that lost the
//! framing regains it on the next idle gap, as a real one does.
//!
//! The line is idle between frames for as long as the board has nothing to send; how long
//! matters (idle gaps are where a wrong-rate receiver resynchronises), so the line takes the
//! mean idle time per frame ([`idle_bits_per_frame`], from a recording's length and duration)
//! and spreads it after each frame delimiter.

/// A sender's line and a receiver on it; bytes in, what the receiver reads out.
#[derive(Clone, Debug)]
pub struct UartLine {
    /// The sender's bit rate, bits per second.
    tx_baud: f64,
    idle_bits_per_frame: f64,
    /// Fraction of an idle bit carried to the next gap, so the mean gap is kept exactly.
    idle_carry: f64,
    /// Line levels (true = high) of sender bits `base ..`.
    line: Vec<bool>,
    base: u64,
    /// The receiver's time, in sender bit times from the first bit: where its search for the
    /// next start bit begins.
    pos: f64,
}

impl UartLine {
    /// A line driven at `tx_baud` bits per second, idle for `idle_bits_per_frame` bit times
    /// (on average) after every frame delimiter.
    pub fn new(tx_baud: f64, idle_bits_per_frame: f64) -> Self {
        UartLine {
            tx_baud,
            idle_bits_per_frame: idle_bits_per_frame.max(0.0),
            idle_carry: 0.0,
            line: Vec::new(),
            base: 0,
            pos: 0.0,
        }
    }

    /// The line of a gateware build: its real rate, `clock_hz / divisor`.
    pub fn for_gateware(params: &crate::bytes::Params, idle_bits_per_frame: f64) -> Self {
        Self::new(
            params.clock_hz as f64 / params.divisor() as f64,
            idle_bits_per_frame,
        )
    }

    /// The mean idle time after each frame, sender bit times.
    pub fn idle_bits_per_frame(&self) -> f64 {
        self.idle_bits_per_frame
    }

    /// The sender's true bit rate.
    pub fn tx_baud(&self) -> f64 {
        self.tx_baud
    }

    /// Sends `bytes` and returns what a receiver at `rx_baud` has read by the time they are
    /// on the line. A byte whose last samples fall after the line's end so far is read on a
    /// later call (the receiver rate may change between calls: a host switching rates).
    pub fn send(&mut self, bytes: &[u8], rx_baud: f64) -> Vec<u8> {
        for &b in bytes {
            self.line.push(false);
            self.line.extend((0..8).map(|i| (b >> i) & 1 == 1));
            self.line.push(true);
            if b == 0 {
                let idle = self.idle_bits_per_frame + self.idle_carry;
                let whole = idle.floor();
                self.idle_carry = idle - whole;
                self.line.extend(std::iter::repeat_n(true, whole as usize));
            }
        }
        self.receive(rx_baud)
    }

    /// Line level at sender bit `i` (high before the first bit: the idle line).
    fn level(&self, i: i64) -> bool {
        if i < self.base as i64 {
            return true;
        }
        self.line[(i - self.base as i64) as usize]
    }

    /// Whether the line goes from high to low at the start of sender bit `i`.
    fn falls_at(&self, i: i64) -> bool {
        self.level(i - 1) && !self.level(i)
    }

    fn receive(&mut self, rx_baud: f64) -> Vec<u8> {
        let r = self.tx_baud / rx_baud;
        let end = (self.base + self.line.len() as u64) as i64;
        let mut out = Vec::new();
        loop {
            // The next falling edge at or after the receiver's time.
            let mut i = (self.pos.ceil() as i64).max(self.base as i64);
            while i < end && !self.falls_at(i) {
                i += 1;
            }
            if i >= end {
                self.pos = self.pos.max(end as f64);
                break;
            }
            let t0 = i as f64;
            let sample = |k: usize| (t0 + (k as f64 + 0.5) * r).floor() as i64;
            if sample(9) >= end {
                self.pos = t0;
                break;
            }
            if self.level(sample(0)) {
                // A glitch, not a start bit: look again after the sample.
                self.pos = t0 + 0.5 * r;
                continue;
            }
            let mut byte = 0u8;
            for k in 0..8 {
                if self.level(sample(k + 1)) {
                    byte |= 1 << k;
                }
            }
            out.push(if self.level(sample(9)) { byte } else { 0 });
            self.pos = t0 + 9.5 * r;
        }
        // Keep one bit before the receiver's time: the edge search looks one bit back.
        let keep_from = (self.pos.floor() as u64).saturating_sub(1).max(self.base);
        let drop = (keep_from - self.base) as usize;
        if drop > 4096 {
            self.line.drain(..drop);
            self.base = keep_from;
        }
        out
    }
}

/// The mean idle time per frame, in bit times, of a stream of `bytes` sent over `seconds` at
/// `tx_baud`: the line time not spent on bytes (10 bits each), shared by the frames.
pub fn idle_bits_per_frame(bytes: &[u8], seconds: f64, tx_baud: f64) -> f64 {
    let frames = bytes.iter().filter(|&&b| b == 0).count().max(1);
    ((seconds * tx_baud - 10.0 * bytes.len() as f64) / frames as f64).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stream() -> Vec<u8> {
        let mut v = Vec::new();
        for i in 0..200u32 {
            v.extend_from_slice(&[0x05, 0x01, (i % 7) as u8 + 1, 0x55, 0xAA, 0xFF, 0x80]);
            v.push(0);
        }
        v
    }

    #[test]
    fn a_receiver_at_the_senders_rate_reads_every_byte_whatever_the_chunks() {
        let s = stream();
        for idle in [0.0, 3.7, 40.0] {
            let mut line = UartLine::new(1e6, idle);
            let mut got = Vec::new();
            for c in s.chunks(13) {
                got.extend(line.send(c, 1e6));
            }
            assert_eq!(got, s, "idle {idle}");
        }
    }

    #[test]
    fn a_small_rate_error_is_tolerated_and_a_large_one_is_not() {
        let s = stream();
        // 460,800 nominal against the gateware's 50 MHz / 109 = 458,716 baud: 0.45 % off.
        let mut line = UartLine::new(50e6 / 109.0, 20.0);
        assert_eq!(line.send(&s, 460_800.0), s);
        for (tx, rx) in [(1e6, 115_200.0), (1e6, 2e6), (115_200.0, 1e6), (1e6, 460_800.0)] {
            let mut line = UartLine::new(tx, 20.0);
            let got = line.send(&s, rx);
            let same = got.iter().zip(&s).filter(|(a, b)| a == b).count();
            assert!(
                got.len() != s.len() || same < s.len() / 2,
                "{tx} read at {rx}: {} of {} bytes right",
                same,
                s.len()
            );
        }
    }

    #[test]
    fn a_slow_receiver_sees_framing_errors_as_null_bytes_and_a_fast_one_reads_more_bytes() {
        let s = stream();
        let slow = UartLine::new(1e6, 0.0).send(&s, 115_200.0);
        assert!(slow.len() < s.len() / 4, "{} bytes", slow.len());
        assert!(slow.iter().filter(|&&b| b == 0).count() > slow.len() / 3);
        let fast = UartLine::new(115_200.0, 0.0).send(&s, 1e6);
        assert!(fast.len() > s.len(), "{} bytes from {}", fast.len(), s.len());
    }

    #[test]
    fn the_idle_time_fills_the_line() {
        let s = stream();
        let idle = idle_bits_per_frame(&s, 0.1, 1e6);
        assert!((idle * 200.0 + 10.0 * s.len() as f64 - 1e5).abs() < 1e-6);
        assert_eq!(idle_bits_per_frame(&s, 1e-6, 1e6), 0.0);
    }
}

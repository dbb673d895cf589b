//! Single-threaded stepping loop around the real top level (rust-hdl's threaded testbench
//! pays a thread rendezvous per event, far too slow for runs of millions of ticks), with a
//! UART receiver on `uart_tx`.
//!
//! Inputs change together with the falling clock edge and settle before the rising edge, so
//! the value a flop samples at edge `k` is exactly the stimulus of tick `k`.

use rust_hdl::prelude::*;

use crate::blocks::ticker;
use crate::blocks::top::Top;
use crate::dispatch::with_top;
use crate::waves::{Trace, TraceError};
use crate::{GatewareParams, ParamError, PinPulse};

/// Upper bound of settle iterations per clock phase; the design is acyclic and settles in a
/// handful, so hitting it means a combinational loop.
const MAX_SETTLE: usize = 1000;

/// Per-channel light state built from the pulse list, advanced tick by tick.
pub(crate) struct PinDriver {
    /// Per channel: pulses sorted by start, and the index of the next one.
    lists: Vec<Vec<(u64, u64)>>,
    next: Vec<usize>,
    /// Ticks at which some pin changes, ascending, with a cursor.
    changes: Vec<u64>,
    cursor: usize,
    raw: u64,
    idle_raw: u64,
}

impl PinDriver {
    pub(crate) fn new(params: &GatewareParams, pulses: &[PinPulse]) -> Self {
        let mut lists = vec![Vec::new(); params.sensors];
        let mut changes = Vec::with_capacity(pulses.len() * 2);
        for p in pulses {
            if (p.channel as usize) < params.sensors && p.end > p.start {
                lists[p.channel as usize].push((p.start, p.end));
                changes.push(p.start);
                changes.push(p.end);
            }
        }
        for l in &mut lists {
            l.sort_unstable();
        }
        changes.sort_unstable();
        changes.dedup();
        let mask = if params.sensors == 32 {
            u32::MAX as u64
        } else {
            (1u64 << params.sensors) - 1
        };
        let idle_raw = if params.active_high { 0 } else { mask };
        Self {
            next: vec![0; lists.len()],
            lists,
            changes,
            cursor: 0,
            raw: idle_raw,
            idle_raw,
        }
    }

    /// The first pin change after the last tick visited.
    pub(crate) fn next_change(&self) -> Option<u64> {
        self.changes.get(self.cursor).copied()
    }

    /// Raw pin word (before polarity) at tick `k`; ticks must be visited in order.
    pub(crate) fn at(&mut self, k: u64) -> u64 {
        if self.cursor < self.changes.len() && self.changes[self.cursor] <= k {
            while self.cursor < self.changes.len() && self.changes[self.cursor] <= k {
                self.cursor += 1;
            }
            let mut light = 0u64;
            for (c, l) in self.lists.iter().enumerate() {
                let n = &mut self.next[c];
                while *n < l.len() && l[*n].1 <= k {
                    *n += 1;
                }
                if *n < l.len() && l[*n].0 <= k {
                    light |= 1 << c;
                }
            }
            self.raw = light ^ self.idle_raw;
        }
        self.raw
    }
}

/// UART receiver with the transmitter's own bit timing: a byte starts at the first low cycle
/// after idle and each bit is sampled in its middle.
pub(crate) struct UartRx {
    div: u64,
    /// Start cycle of the byte being received.
    start: Option<u64>,
    /// Cycle of the next bit sample and the index of that bit (0 start, 1..=8 data, 9 stop).
    next_sample: u64,
    bit: u32,
    value: u8,
    /// (start cycle, byte, stop bit ok)
    pub(crate) bytes: Vec<(u64, u8, bool)>,
}

impl UartRx {
    pub(crate) fn new(divisor: u32) -> Self {
        Self {
            div: divisor as u64,
            start: None,
            next_sample: 0,
            bit: 0,
            value: 0,
            bytes: Vec::new(),
        }
    }

    pub(crate) fn sample(&mut self, cycle: u64, line: bool) {
        match self.start {
            None => {
                if !line {
                    self.start = Some(cycle);
                    self.value = 0;
                    self.bit = 1;
                    self.next_sample = cycle + self.div / 2 + self.div;
                }
            }
            Some(t) => {
                if cycle == self.next_sample {
                    if self.bit <= 8 && line {
                        self.value |= 1 << (self.bit - 1);
                    }
                    if self.bit == 9 {
                        self.bytes.push((t, self.value, line));
                        self.start = None;
                    }
                    self.bit += 1;
                    self.next_sample += self.div;
                }
            }
        }
    }
}

/// Drives the rust-hdl simulation of the real top level (stepping loop) with these pulses,
/// until tick `until`, and returns the UART byte stream it sends (decoded from uart_tx).
///
/// Ticks `-1..=until` are simulated (tick -1 is the power-up edge that clocks the reset
/// synchroniser); the result holds the bytes whose stop bit ended by `until`. Pulses on
/// channels at or above `params.sensors`, and empty pulses, are ignored.
///
/// # Panics
/// On invalid parameters; [`try_simulate_top`] returns the error instead.
pub fn simulate_top(params: &GatewareParams, pulses: &[PinPulse], until: u64) -> Vec<u8> {
    try_simulate_top(params, pulses, until).unwrap_or_else(|e| panic!("simulate_top: {e}"))
}

/// [`simulate_top`] with the parameter check as an error value.
pub fn try_simulate_top(
    params: &GatewareParams,
    pulses: &[PinPulse],
    until: u64,
) -> Result<Vec<u8>, ParamError> {
    params.validate()?;
    Ok(with_top!(params, run_untraced, pulses, None, true, until))
}

/// [`simulate_top`] stepping every tick (no jumps over quiet time): the per-cycle cost for the
/// speed benchmark, and a check that the jumps change nothing.
#[doc(hidden)]
pub fn simulate_top_stepped(params: &GatewareParams, pulses: &[PinPulse], until: u64) -> Vec<u8> {
    params
        .validate()
        .unwrap_or_else(|e| panic!("simulate_top_stepped: {e}"));
    with_top!(params, run_untraced, pulses, None, false, until)
}

/// [`simulate_top`] with `reset_n` (KEY0) held low at the edges `reset` (ticks of the run, as
/// the pulses): the stream a user sees when pressing the reset key mid-run. After the reset the
/// gateware's counter restarts: it reads 0 in cycle `reset.end + 1`. The line idles high while
/// reset is held; hold it at least one byte time (10 bit times) so a receiver finishes the byte
/// it was in (a key press lasts milliseconds).
pub fn try_simulate_top_with_reset(
    params: &GatewareParams,
    pulses: &[PinPulse],
    reset: std::ops::Range<u64>,
    until: u64,
) -> Result<Vec<u8>, ParamError> {
    params.validate()?;
    Ok(with_top!(params, run_untraced, pulses, Some(reset), true, until))
}

/// [`simulate_top`] that also writes a VCD of the run to `vcd` (see `waves.rs` for the signals
/// and the time axis), for a developer to open in GTKWave. The run jumps over quiet time as the
/// untraced one does, but only once every register but the free-running counters holds, so
/// nothing the file shows changes during a jump and every change carries its true time. The
/// bytes are those of [`simulate_top`].
pub fn try_simulate_top_traced<W: std::io::Write>(
    params: &GatewareParams,
    pulses: &[PinPulse],
    until: u64,
    vcd: &mut W,
) -> Result<Vec<u8>, TraceError> {
    traced(params, pulses, until, true, vcd)
}

/// [`try_simulate_top_traced`] stepping every tick: the reference its jumps are checked
/// against.
#[doc(hidden)]
pub fn try_simulate_top_traced_stepped<W: std::io::Write>(
    params: &GatewareParams,
    pulses: &[PinPulse],
    until: u64,
    vcd: &mut W,
) -> Result<Vec<u8>, TraceError> {
    traced(params, pulses, until, false, vcd)
}

fn traced<W: std::io::Write>(
    params: &GatewareParams,
    pulses: &[PinPulse],
    until: u64,
    jumps: bool,
    vcd: &mut W,
) -> Result<Vec<u8>, TraceError> {
    params.validate()?;
    let (bytes, written) = with_top!(params, run_traced, pulses, jumps, until, vcd);
    written?;
    vcd.flush()?;
    Ok(bytes)
}

fn run_untraced<const F: usize, const FP1: usize>(
    params: &GatewareParams,
    pulses: &[PinPulse],
    reset: Option<std::ops::Range<u64>>,
    jumps: bool,
    until: u64,
) -> Vec<u8> {
    run_top::<F, FP1, Unwatched>(params, pulses, reset, jumps, until, |_| Unwatched).0
}

fn run_traced<const F: usize, const FP1: usize>(
    params: &GatewareParams,
    pulses: &[PinPulse],
    jumps: bool,
    until: u64,
    vcd: &mut dyn std::io::Write,
) -> (Vec<u8>, std::io::Result<()>) {
    let (bytes, trace) =
        run_top::<F, FP1, Trace<&mut dyn std::io::Write>>(params, pulses, None, jumps, until, |top| {
            Trace::new(vcd, top, params.sensors, params.clock_hz)
        });
    // The end of cycle `until`: the next rising edge.
    (bytes, trace.finish(2 * (until + 2)))
}

/// What a run shows an observer: the design after each settle, at its time in half clock
/// periods from the power-up edge (the rising edge of tick k at 2(k + 1), its inputs one
/// half period earlier).
trait Watch {
    fn settled(&mut self, top: &dyn Block, half: u64);
    /// A further condition on a jump over quiet time.
    fn may_jump(&self, top: &dyn Block) -> bool;
    /// Whether a jump may run across the UART's bit boundaries within a byte (the harness then
    /// shifts the transmitter's registers itself, so they change during the jump).
    fn crosses_bits(&self) -> bool;
}

/// The untraced run: nothing to watch, so the loop compiles to what it was without a tracer.
struct Unwatched;

impl Watch for Unwatched {
    #[inline(always)]
    fn settled(&mut self, _top: &dyn Block, _half: u64) {}
    #[inline(always)]
    fn may_jump(&self, _top: &dyn Block) -> bool {
        true
    }
    #[inline(always)]
    fn crosses_bits(&self) -> bool {
        true
    }
}

impl<W: std::io::Write> Watch for Trace<W> {
    fn settled(&mut self, top: &dyn Block, half: u64) {
        self.sample(top, half);
    }
    /// Every change in the file at its true time: no register but the free-running counters
    /// may be about to change.
    fn may_jump(&self, top: &dyn Block) -> bool {
        crate::waves::registers_hold(top)
    }
    /// A bit boundary changes the shift register: the file would show it at the jump's end.
    fn crosses_bits(&self) -> bool {
        false
    }
}

fn run_top<const F: usize, const FP1: usize, O: Watch>(
    params: &GatewareParams,
    pulses: &[PinPulse],
    reset: Option<std::ops::Range<u64>>,
    jumps: bool,
    until: u64,
    watch: impl FnOnce(&Top<F, FP1>) -> O,
) -> (Vec<u8>, O) {
    let mut top = Top::<F, FP1>::new(params);
    top.connect_all();
    let mut watch = watch(&top);
    let mut pins = PinDriver::new(params, pulses);
    let mut rx = UartRx::new(params.divisor());
    top.reset_n.next = true;
    // Tick -1: pins idle.
    step(&mut top, pins.idle_raw, &mut watch, 0);
    let mut k = 0;
    let mut quiet = 0;
    while k <= until {
        let raw = pins.at(k);
        let sample = rx.start.map(|_| rx.next_sample);
        let mut next_change = pins.next_change();
        let mut in_reset = false;
        if let Some(r) = &reset {
            top.reset_n.next = !r.contains(&k);
            // Step in full from just before the reset until the design has left it.
            in_reset = k + SKIP_MARGIN + 1 >= r.start && k <= r.end + QUIET_TICKS as u64;
            if r.start > k {
                next_change = Some(next_change.map_or(r.start, |c| c.min(r.start)));
            }
        }
        let target = if in_reset || !jumps {
            Err(NotQuiet)
        } else {
            skip_target(
                &top,
                params.glitch_ticks as usize,
                raw,
                next_change,
                sample,
                watch.crosses_bits(),
                k..=until,
            )
        };
        match target {
            // A FIFO write takes two cycles to show as not-empty: trust the idle state only
            // after it held for QUIET_TICKS ticks in a row.
            Ok(Some(to)) if quiet >= QUIET_TICKS && watch.may_jump(&top) => {
                // Only the tick counter and the UART's transmitter move until `to` (within a
                // bit, its baud counter alone); the receiver samples the line as it goes.
                let moved = to - k;
                let counter = &mut top.ticker.counter.q;
                counter.next = ((counter.val().to_u64() + moved) & 0xFFFF_FFFF).into();
                if top.uart.busy.q.val() {
                    let mut tx = TxRegisters::of(&top.uart);
                    for cycle in k..to {
                        tx.edge();
                        rx.sample(cycle, !tx.line_low);
                    }
                    tx.store(&mut top.uart);
                }
                assert!(simulate(&mut top, MAX_SETTLE), "design did not settle");
                // The state of cycle `to - 1`, as if its edge had been stepped.
                watch.settled(&top, 2 * to);
                k = to;
                continue;
            }
            Ok(_) => quiet += 1,
            Err(NotQuiet) => quiet = 0,
        }
        step(&mut top, raw, &mut watch, k + 1);
        rx.sample(k, top.uart_tx.val());
        k += 1;
    }
    let byte_ticks = params.byte_ticks();
    let bytes = rx
        .bytes
        .iter()
        .filter(|(t, _, _)| t - 1 + byte_ticks <= until)
        .map(|&(_, b, _)| b)
        .collect();
    (bytes, watch)
}

/// Ticks that are stepped in full before an edge at which something happens.
const SKIP_MARGIN: u64 = 2;
/// Consecutive quiet ticks before the first jump (covers the FIFO's two-cycle write latency
/// and the STATUS request raised in cycle 0).
const QUIET_TICKS: u32 = 4;

/// Where the stepping loop may jump to from tick `k` (the next edge to simulate, `ticks` running
/// from it to the run's last) without
/// changing what the design does, if anywhere. The design is quiet when every channel's
/// input, synchroniser and filter agree and its slot is empty, and the framer either waits in
/// Idle with nothing to send or waits in Emit for the busy UART. Then only the tick counter and
/// the UART's transmitter move, until the next pin change, the next 2^21-tick milestone (LED
/// period; STATUS rollovers are multiples of it), the end of the byte being sent (with
/// `cross_bits`; else the UART's next bit boundary and the receiver's next bit sample), or
/// (for a lit channel not yet saturated) the next 2^16-tick epoch.
fn skip_target<const F: usize, const FP1: usize>(
    top: &Top<F, FP1>,
    glitch_ticks: usize,
    raw: u64,
    next_change: Option<u64>,
    next_sample: Option<u64>,
    cross_bits: bool,
    ticks: std::ops::RangeInclusive<u64>,
) -> Result<Option<u64>, NotQuiet> {
    use crate::blocks::framer::FramerState;
    let (k, until) = (*ticks.start(), *ticks.end());
    let led_period = 1u64 << ticker::LED_PERIOD_BITS;
    // A milestone in the cycle whose counter reads m latches at the edge after it, which must
    // be stepped; the state at hand is that of cycle k - 1, whose counter reads `now` (k - 1
    // unless a reset restarted it).
    let now = top.ticker.counter.q.val().to_u64();
    let edge_after = |period: u64| k + (now.div_ceil(period) * period - now);
    let milestone = edge_after(led_period);
    let mut horizon = next_change.unwrap_or(u64::MAX).min(milestone).min(until + 1);
    let busy = top.uart.busy.q.val();
    // While the transmitter sends, the jump replays the receiver's samples (see run_top).
    if let Some(s) = next_sample.filter(|_| !(busy && cross_bits)) {
        horizon = horizon.min(s);
    }
    if busy {
        // Cycle k - 1 shows baud count b; the bit ends in cycle k - 1 + (D - 1 - b). Across
        // bit boundaries, the byte's stop bit ends (9 - i) bits later, bit i being sent: there
        // the transmitter is ready and the framer moves.
        let divisor_last = top.uart.divisor_last.val().to_u64();
        let left = divisor_last.checked_sub(top.uart.baud.q.val().to_u64());
        let mut left = left.ok_or(NotQuiet)?;
        if cross_bits {
            let bits_after = 9u64.checked_sub(top.uart.bit_index.q.val().to_u64());
            left += bits_after.ok_or(NotQuiet)? * (divisor_last + 1);
        }
        horizon = horizon.min(k + left);
    }
    let framer_waits = match top.framer.state.q.val() {
        FramerState::Idle => {
            top.fifo.empty.val() && !top.status.waiting.q.val() && !top.framer.owe_delimiter.q.val()
        }
        FramerState::Emit => busy,
        _ => false,
    };
    if !framer_waits {
        return Err(NotQuiet);
    }
    for (i, c) in top.channels.iter().enumerate() {
        let pin = (raw >> i) & 1 == 1;
        let light = pin ^ c.invert.val();
        let s = c.state.q.val();
        // Synchroniser and every remembered sample equal to the pin, filter settled on it.
        let filled = (1u64 << (glitch_ticks + 1)) - 1;
        let chain = c.hist.chain.val().to_u64();
        if chain != if pin { filled } else { 0 } || s != light || c.slot_valid.q.val() {
            return Err(NotQuiet);
        }
        if s && !c.epochs.q.val().get_bit(1) {
            // A lit channel counts the cycles whose counter has bits [15:0] = 0 until it has
            // seen two (its width saturates): step the edge after the next one in full.
            horizon = horizon.min(edge_after(1 << ticker::EPOCH_BITS));
        }
    }
    match horizon.checked_sub(SKIP_MARGIN) {
        Some(to) if to > k + SKIP_MARGIN => Ok(Some(to)),
        _ => Ok(None),
    }
}

/// The UART transmitter's registers during a jump, advanced edge by edge as
/// [`UartTx`](crate::blocks::uart::UartTx) advances them while it sends a byte with `start`
/// and `rst` low (the jump ends before the stop bit's last cycle, where it becomes ready):
/// plain integers, so a jump across a byte's bits costs nanoseconds a cycle, not a settle pass.
/// The equality tests (jumps against every tick stepped) hold it to the block.
struct TxRegisters {
    divisor_last: u64,
    line_low: bool,
    shift: u64,
    baud: u64,
    bit_index: u64,
}

impl TxRegisters {
    fn of(u: &crate::blocks::uart::UartTx) -> Self {
        Self {
            divisor_last: u.divisor_last.val().to_u64(),
            line_low: u.line_low.q.val(),
            shift: u.shift.q.val().to_u64(),
            baud: u.baud.q.val().to_u64(),
            bit_index: u.bit_index.q.val().to_u64(),
        }
    }

    /// One rising edge while busy.
    fn edge(&mut self) {
        if self.baud == self.divisor_last {
            debug_assert!(self.bit_index < 9, "a jump ran into the byte's end");
            self.baud = 0;
            self.bit_index += 1;
            self.line_low = self.shift & 1 == 0;
            self.shift >>= 1;
        } else {
            self.baud += 1;
        }
    }

    fn store(&self, u: &mut crate::blocks::uart::UartTx) {
        u.line_low.q.next = self.line_low;
        u.shift.q.next = self.shift.into();
        u.baud.q.next = self.baud.into();
        u.bit_index.q.next = self.bit_index.into();
    }
}

/// Some state other than the free-running counters is about to change.
struct NotQuiet;

/// One clock period: inputs change with the falling edge, then the rising edge, the one
/// `edge` periods after the power-up edge (tick `edge - 1`).
fn step<const F: usize, const FP1: usize, O: Watch>(
    top: &mut Top<F, FP1>,
    raw: u64,
    watch: &mut O,
    edge: u64,
) {
    top.sensors.next = raw.into();
    top.clock.next = Clock { clk: false };
    assert!(
        simulate(top, MAX_SETTLE),
        "design did not settle (combinational loop?)"
    );
    if edge > 0 {
        watch.settled(top, 2 * edge - 1);
    }
    top.clock.next = Clock { clk: true };
    assert!(
        simulate(top, MAX_SETTLE),
        "design did not settle (combinational loop?)"
    );
    watch.settled(top, 2 * edge);
}

//! Event-driven software model of the capture gateware: the same bytes as [`crate::simulate_top`]
//! for the same input, without stepping through idle ticks.
//!
//! Every rule below is one of the cycle-level rules of README.md ("Behaviour contract"); the
//! equality tests against the rust-hdl simulation keep the two in step.

use std::collections::VecDeque;

use lighthouse_wire::{Frame, PulseFrame, StatusFrame, STATUS_PERIOD_BITS, VERSION};

use crate::{GatewareParams, ParamError, PinPulse};

/// Cycles from the framer's decision to the first cycle it offers a byte (the CRC pass over
/// the longest block, one cycle to add the CRC's zero flag, one into the emit state).
pub const FRAME_PREP_CYCLES: u64 = crate::blocks::framer::PREP_CYCLES;
/// A FIFO write in cycle `w` is visible to the framer from cycle `w + FIFO_LATENCY`.
pub const FIFO_LATENCY: u64 = 2;

/// A filtered pulse of one channel: reported rise, width, and the cycle of its falling flip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Done {
    fall: u64,
    channel: u8,
    rise: u32,
    width: u16,
}

/// The glitch filter of one channel applied to its light runs.
fn filter_channel(channel: u8, runs: &mut [(u64, u64)], g: u64, out: &mut Vec<Done>) {
    runs.sort_unstable();
    let mut i = 0;
    while i < runs.len() {
        let (start, mut end) = runs[i];
        // Adjacent pulses are one light run.
        let mut j = i + 1;
        while j < runs.len() && runs[j].0 <= end {
            end = end.max(runs[j].1);
            j += 1;
        }
        if end - start < g {
            i = j;
            continue;
        }
        // Light state: only a dark gap of at least g ticks ends it.
        while j < runs.len() && runs[j].0 < end + g {
            end = end.max(runs[j].1);
            j += 1;
        }
        out.push(Done {
            fall: end + g,
            channel,
            rise: (start + 1) as u32,
            width: (end - start).min(0xFFFF) as u16,
        });
        i = j;
    }
}

struct Model<'a> {
    params: &'a GatewareParams,
    until: u64,
    byte_ticks: u64,
    cap: usize,
    /// FIFO: (write cycle, frame).
    fifo: VecDeque<(u64, PulseFrame)>,
    /// Cycles of every dropped pulse, in order.
    drops: Vec<u64>,
    next_status: u64,
    status_queue: VecDeque<u64>,
    /// First cycle the framer is idle again.
    idle_from: u64,
    /// First cycle the UART accepts the next byte.
    uart_free: u64,
    out: Vec<u8>,
    scratch: Vec<u8>,
}

impl Model<'_> {
    fn dropped_before(&self, cycle: u64) -> u32 {
        self.drops.partition_point(|&c| c < cycle).min(u32::MAX as usize) as u32
    }

    /// Runs the framer through every decision made in a cycle before `limit`.
    fn advance_framer(&mut self, limit: u64) {
        let period = 1u64 << STATUS_PERIOD_BITS;
        loop {
            // Status requests are raised at every multiple of the period, visible one cycle later.
            while self.next_status + 1 < limit.min(self.until + 1) && self.next_status <= self.until {
                self.status_queue.push_back(self.next_status);
                self.next_status += period;
            }
            let status_at = self.status_queue.front().map(|r| r + 1);
            let fifo_at = self.fifo.front().map(|(w, _)| w + FIFO_LATENCY);
            let avail = match (status_at, fifo_at) {
                (Some(a), Some(b)) => a.min(b),
                (Some(a), None) => a,
                (None, Some(b)) => b,
                (None, None) => return,
            };
            let c = avail.max(self.idle_from);
            if c >= limit || c > self.until {
                return;
            }
            let frame = if status_at.is_some_and(|a| a <= c) {
                let r = self.status_queue.pop_front().unwrap_or_default();
                Frame::Status(StatusFrame {
                    now: r as u32,
                    dropped: self.dropped_before(r),
                    clock_hz: self.params.clock_hz,
                    sensors: self.params.sensors as u8,
                    version: VERSION,
                })
            } else {
                let (_, p) = self.fifo.pop_front().unwrap_or((
                    0,
                    PulseFrame {
                        channel: 0,
                        rise: 0,
                        width: 0,
                    },
                ));
                Frame::Pulse(p)
            };
            self.scratch.clear();
            frame.encode_into(&mut self.scratch);
            let mut issue = (c + FRAME_PREP_CYCLES).max(self.uart_free);
            for &b in &self.scratch {
                if issue + self.byte_ticks <= self.until {
                    self.out.push(b);
                }
                self.uart_free = issue + self.byte_ticks;
                issue += self.byte_ticks;
            }
            self.idle_from = self.uart_free - self.byte_ticks + 1;
        }
    }

    /// FIFO occupancy as the write side sees it in cycle `k` (reads before `k` applied).
    fn fifo_full(&self) -> bool {
        self.fifo.len() >= self.cap
    }
}

/// A fast, event-driven, pure-Rust model of the gateware that gives the identical byte stream
/// as [`crate::simulate_top`] for the same input (see README.md, "Behaviour contract"). Its cost
/// grows with the number of pulses and frames, not with `until`.
///
/// # Panics
/// On invalid parameters; [`try_model_bytes`] returns the error instead.
pub fn model_bytes(params: &GatewareParams, pulses: &[PinPulse], until: u64) -> Vec<u8> {
    try_model_bytes(params, pulses, until).unwrap_or_else(|e| panic!("model_bytes: {e}"))
}

/// [`model_bytes`] with the parameter check as an error value.
pub fn try_model_bytes(
    params: &GatewareParams,
    pulses: &[PinPulse],
    until: u64,
) -> Result<Vec<u8>, ParamError> {
    params.validate()?;
    Ok(run_model(params, pulses, until))
}

fn run_model(params: &GatewareParams, pulses: &[PinPulse], until: u64) -> Vec<u8> {
    let g = params.glitch_ticks as u64;
    let mut runs = vec![Vec::new(); params.sensors];
    for p in pulses {
        if (p.channel as usize) < params.sensors && p.end > p.start {
            runs[p.channel as usize].push((p.start, p.end));
        }
    }
    let mut done = Vec::with_capacity(pulses.len());
    for (c, r) in runs.iter_mut().enumerate() {
        filter_channel(c as u8, r, g, &mut done);
    }
    done.sort_unstable_by_key(|d| (d.fall, d.channel));

    let mut m = Model {
        params,
        until,
        byte_ticks: params.byte_ticks(),
        cap: params.fifo_depth(),
        fifo: VecDeque::new(),
        drops: Vec::new(),
        next_status: 0,
        status_queue: VecDeque::new(),
        idle_from: 0,
        uart_free: 0,
        out: Vec::new(),
        scratch: Vec::with_capacity(32),
    };
    // The framer's first act after reset: one delimiter, accepted in cycle 0.
    if m.byte_ticks <= until {
        m.out.push(0);
    }
    m.uart_free = m.byte_ticks;
    // Per-channel holding slots, valid from the cycle after the falling flip.
    let mut slots: Vec<Option<PulseFrame>> = vec![None; params.sensors];
    let mut occupied = 0u64;
    let mut next = 0;
    let mut k = 0u64;
    loop {
        if occupied == 0 {
            match done.get(next) {
                Some(d) => k = k.max(d.fall),
                None => break,
            }
        }
        if k > until {
            break;
        }
        // Framer reads in cycles before k count for the FIFO-full test of cycle k.
        m.advance_framer(k);
        if occupied != 0 {
            let c = occupied.trailing_zeros() as usize;
            occupied &= !(1 << c);
            let p = slots[c].take().unwrap_or(PulseFrame {
                channel: 0,
                rise: 0,
                width: 0,
            });
            if m.fifo_full() {
                m.drops.push(k);
            } else {
                m.fifo.push_back((k, p));
            }
        }
        while let Some(d) = done.get(next).filter(|d| d.fall == k) {
            let c = d.channel as usize;
            if occupied & (1 << c) != 0 {
                m.drops.push(k);
            } else {
                slots[c] = Some(PulseFrame {
                    channel: d.channel,
                    rise: d.rise,
                    width: d.width,
                });
                occupied |= 1 << c;
            }
            next += 1;
        }
        k += 1;
    }
    m.advance_framer(until + 1);
    m.out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filt(runs: &[(u64, u64)], g: u64) -> Vec<(u32, u16, u64)> {
        let mut r = runs.to_vec();
        let mut out = Vec::new();
        filter_channel(0, &mut r, g, &mut out);
        out.iter().map(|d| (d.rise, d.width, d.fall)).collect()
    }

    #[test]
    fn filter_drops_short_runs_and_bridges_short_gaps() {
        assert_eq!(filt(&[(10, 12)], 3), vec![]);
        assert_eq!(filt(&[(10, 13)], 3), vec![(11, 3, 16)]);
        // A 2-tick dropout inside a pulse is bridged; a 3-tick one splits it.
        assert_eq!(filt(&[(10, 20), (22, 30)], 3), vec![(11, 20, 33)]);
        assert_eq!(filt(&[(10, 20), (23, 30)], 3), vec![(11, 10, 23), (24, 7, 33)]);
        // Adjacent pulses are one run; width saturates.
        assert_eq!(filt(&[(0, 1), (1, 5)], 3), vec![(1, 5, 8)]);
        assert_eq!(filt(&[(0, 100_000)], 1), vec![(1, 0xFFFF, 100_001)]);
    }
}

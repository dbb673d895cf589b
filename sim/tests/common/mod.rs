//! A small reference decoder for the tests: bytes → flashes and sweep angles, straight from
//! the spec (`lighthouse-v1.md`), using `lighthouse_wire` and `lighthouse_lh1` only. It is not
//! the host's decoder; it exists to check the simulator against a plain reading of the spec.
#![allow(dead_code)]

use lighthouse_lh1::{sweep_angle, SyncCode, SYNC_MAX_S, SYNC_MIN_S};
use lighthouse_wire::{DecodeStats, Event, EventDecoder};

/// One sync flash, as seen by every sensor that saw it.
#[derive(Debug, Clone)]
pub struct Flash {
    /// (channel, rise tick, width ticks)
    pub seen: Vec<(u8, u64, u16)>,
    pub code: SyncCode,
}

impl Flash {
    pub fn rise_of(&self, channel: u8) -> Option<u64> {
        self.seen.iter().find(|s| s.0 == channel).map(|s| s.1)
    }
    pub fn median_rise(&self) -> f64 {
        let mut r: Vec<u64> = self.seen.iter().map(|s| s.1).collect();
        r.sort();
        r[r.len() / 2] as f64
    }
}

/// One decoded sweep hit.
#[derive(Debug, Clone, Copy)]
pub struct DecodedHit {
    /// Index into `Decoded::flashes` of the flash that opened its window.
    pub flash: usize,
    pub channel: u8,
    pub axis: lighthouse_lh1::Axis,
    pub angle: f64,
    pub width: u16,
}

pub struct Decoded {
    pub stats: DecodeStats,
    pub clock_hz: f64,
    pub flashes: Vec<Flash>,
    /// Sweep pulses: (channel, rise, width).
    pub sweeps: Vec<(u8, u64, u16)>,
    /// Pulses neither sync nor sweep.
    pub other: usize,
}

pub fn decode(bytes: &[u8]) -> Decoded {
    let mut dec = EventDecoder::new();
    let mut pulses = Vec::new();
    let mut clock_hz = None;
    dec.push(bytes, |e| match e {
        Event::Pulse(p) => pulses.push((p.channel, p.rise, p.width)),
        Event::Status(s) => clock_hz = Some(s.clock_hz as f64),
    });
    dec.finish();
    let clock_hz = clock_hz.expect("a STATUS frame");
    pulses.sort_by_key(|p| (p.1, p.0));
    let mut flashes: Vec<Flash> = Vec::new();
    let mut sweeps = Vec::new();
    let mut other = 0;
    let cluster = (10e-6 * clock_hz) as u64;
    for &(ch, rise, width) in &pulses {
        let len = width as f64 / clock_hz;
        if (SYNC_MIN_S..=SYNC_MAX_S).contains(&len) {
            match flashes.last_mut() {
                Some(f) if rise - f.seen[0].1 <= cluster => f.seen.push((ch, rise, width)),
                _ => flashes.push(Flash {
                    seen: vec![(ch, rise, width)],
                    code: SyncCode::default(),
                }),
            }
        } else if len < 50e-6 {
            sweeps.push((ch, rise, width));
        } else {
            other += 1;
        }
    }
    for f in &mut flashes {
        // Majority of the rounded codes of the sensors that saw it.
        let mut votes = [0usize; 8];
        for s in &f.seen {
            votes[SyncCode::nearest(s.2 as f64 / clock_hz).0.index() as usize] += 1;
        }
        let best = (0..8).max_by_key(|&i| votes[i]).unwrap();
        f.code = SyncCode::from_index(best as u8);
    }
    Decoded {
        stats: *dec.stats(),
        clock_hz,
        flashes,
        sweeps,
        other,
    }
}

impl Decoded {
    /// Window period in ticks: least-squares slope of the rises of the flashes of the stations
    /// that sweep (skip clear) against their window count, `flashes_per_window` flashes a window.
    pub fn window_ticks(&self, flashes_per_window: usize) -> f64 {
        let pts: Vec<(f64, f64)> = self
            .flashes
            .iter()
            .enumerate()
            .filter(|(i, _)| i % flashes_per_window == 0)
            .map(|(i, f)| ((i / flashes_per_window) as f64, f.median_rise()))
            .collect();
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
        sxy / sxx
    }

    /// Every sweep pulse as an angle: `rise + width/2` minus the rise of the same sensor's
    /// pulse of the latest flash whose skip bit is clear.
    pub fn hits(&self, window_ticks: f64) -> Vec<DecodedHit> {
        let mut out = Vec::new();
        let mut fi = 0usize;
        for &(ch, rise, width) in &self.sweeps {
            while fi + 1 < self.flashes.len() && self.flashes[fi + 1].seen[0].1 < rise {
                fi += 1;
            }
            // The latest flash before the hit whose station sweeps.
            let mut k = fi;
            while self.flashes[k].code.skip {
                if k == 0 {
                    break;
                }
                k -= 1;
            }
            let f = &self.flashes[k];
            if f.seen[0].1 > rise || f.code.skip {
                continue;
            }
            let sync = f.rise_of(ch).map(|r| r as f64).unwrap_or_else(|| f.median_rise());
            let dt = (rise as f64 + width as f64 / 2.0 - sync) / self.clock_hz;
            let angle = sweep_angle(dt, window_ticks / self.clock_hz);
            out.push(DecodedHit {
                flash: k,
                channel: ch,
                axis: f.code.axis,
                angle,
                width,
            });
        }
        out
    }

    /// The payloads of every complete OOTX frame in the data bits of the flashes
    /// `start, start + step, …`.
    pub fn ootx(&self, start: usize, step: usize) -> Vec<Vec<u8>> {
        let mut d = lighthouse_lh1::OotxDecoder::new();
        let mut out = Vec::new();
        for f in self.flashes.iter().skip(start).step_by(step) {
            if let Some(Ok(p)) = d.push(f.code.data) {
                out.push(p);
            }
        }
        out
    }
}

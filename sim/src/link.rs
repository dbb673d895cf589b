//! A lossy serial link between the board and the host: bytes changed in flight and runs of
//! bytes lost, deterministic from a seed.
//!
//! Real links lose data in two ways the wire format must survive (`shared/spec/wire-format.md`,
//! "Framing"): single bytes that arrive changed (noise on a long cable, a marginal baud
//! divisor) and runs of bytes that never arrive (a USB adapter dropping a buffer, an overrun
//! of the host's receive queue). Lost pulses inside the gateware (its FIFO full) are not this
//! module's business: the gateware model counts those in STATUS `dropped`.
//!
//! [`damage`] applies both to a clean byte stream and keeps the account a test needs to know
//! exactly which frames a correct decoder must still recover ([`Damaged::intact_frames`]).
//! Runs are drawn first over the clean stream (what the link lost), then corruption over the
//! bytes that arrived, each from its own ChaCha stream of the seed, so that changing one rate
//! does not move the other kind of fault.

use std::ops::{Range, RangeInclusive};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Geometric};

use crate::error::SimError;

/// ChaCha stream numbers of the two kinds of fault (distinct from `rng::Stream`'s, which
/// belong to the world model).
const RUN_STREAM: u64 = 0x1_0000;
const CORRUPT_STREAM: u64 = 0x1_0001;

/// What the link does to the bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkFaults {
    /// Probability that a delivered byte arrives changed (to any of the 255 other values).
    pub corrupt: f64,
    /// Expected fraction of the bytes lost in runs.
    pub drop_fraction: f64,
    /// Lengths of the lost runs in bytes, uniform over this range.
    pub run_len: RangeInclusive<usize>,
    pub seed: u64,
}

impl Default for LinkFaults {
    /// A perfect link; runs, when asked for, of 1..=200 bytes (up to 18 PULSE frames).
    fn default() -> Self {
        LinkFaults {
            corrupt: 0.0,
            drop_fraction: 0.0,
            run_len: 1..=200,
            seed: 0,
        }
    }
}

impl LinkFaults {
    /// Mean length of a lost run, bytes.
    pub fn mean_run(&self) -> f64 {
        (*self.run_len.start() + *self.run_len.end()) as f64 / 2.0
    }

    /// Probability that a run starts after any delivered byte: with gaps between runs
    /// geometric with mean `1/q` and runs of mean length `L`, the lost fraction is
    /// `qL / (1 + qL)`, so `q = r / (L (1 − r))`.
    fn run_start_probability(&self) -> f64 {
        let r = self.drop_fraction;
        r / (self.mean_run() * (1.0 - r))
    }

    /// Refuses rates that are not probabilities or cannot be made with these run lengths.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Options(m));
        if !(self.corrupt.is_finite() && (0.0..=1.0).contains(&self.corrupt)) {
            return bad(format!("corruption rate {} must be in [0, 1]", self.corrupt));
        }
        if !(self.drop_fraction.is_finite() && (0.0..1.0).contains(&self.drop_fraction)) {
            return bad(format!(
                "dropped fraction {} must be in [0, 1)",
                self.drop_fraction
            ));
        }
        let (lo, hi) = (*self.run_len.start(), *self.run_len.end());
        if lo == 0 || lo > hi {
            return bad(format!(
                "run lengths {lo}..={hi} must be a non-empty range of positive lengths"
            ));
        }
        if self.run_start_probability() > 1.0 {
            return bad(format!(
                "a dropped fraction of {} cannot be made of runs {lo}..={hi} bytes long with a byte between them",
                self.drop_fraction
            ));
        }
        Ok(())
    }
}

/// A byte stream after the link, with the account of what happened to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Damaged {
    /// What the host receives.
    pub bytes: Vec<u8>,
    /// For each received byte, its index in the clean stream (strictly increasing).
    pub source: Vec<usize>,
    /// Indices into `bytes` of the bytes that arrived changed, ascending.
    pub corrupted: Vec<usize>,
    /// The lost runs, as ranges of the clean stream, in order.
    pub lost: Vec<Range<usize>>,
}

impl Damaged {
    /// Bytes lost in runs.
    pub fn lost_bytes(&self) -> usize {
        self.lost.iter().map(|r| r.len()).sum()
    }

    /// The clean-stream spans (delimiter included) of the frames of `clean` that a decoder
    /// must recover: every byte delivered unchanged and the byte received just before it a
    /// delimiter (or none: the start of the recording). Any other frame is damaged, or merged
    /// with a damaged neighbour whose delimiter was lost or changed.
    ///
    /// `clean` must be the stream this was made from, starting at a frame boundary.
    pub fn intact_frames(&self, clean: &[u8]) -> Vec<Range<usize>> {
        let mut out = Vec::new();
        let mut start = 0;
        for (end, &b) in clean.iter().enumerate() {
            if b != lighthouse_wire::DELIMITER {
                continue;
            }
            let span = start..end + 1;
            start = end + 1;
            if span.len() < 2 {
                continue; // an empty block carries no frame
            }
            if self.delivered_intact(&span) {
                out.push(span);
            }
        }
        out
    }

    fn delivered_intact(&self, span: &Range<usize>) -> bool {
        let Ok(j) = self.source.binary_search(&span.start) else {
            return false;
        };
        let last = j + span.len() - 1;
        // `source` strictly increases, so equal ends mean every byte between arrived.
        if self.source.get(last) != Some(&(span.end - 1)) {
            return false;
        }
        let first_bad = self.corrupted.partition_point(|&c| c < j);
        if self.corrupted.get(first_bad).is_some_and(|&c| c <= last) {
            return false;
        }
        j == 0 || self.bytes[j - 1] == lighthouse_wire::DELIMITER
    }
}

fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// Positions `0..n` picked independently with probability `p`, ascending (geometric skips, so
/// the cost grows with the number picked, not with `n`).
fn bernoulli_positions(n: usize, p: f64, r: &mut ChaCha8Rng) -> Vec<usize> {
    if p <= 0.0 || n == 0 {
        return Vec::new();
    }
    let Ok(gap) = Geometric::new(p.min(1.0)) else {
        return Vec::new();
    };
    let mut out = Vec::with_capacity((n as f64 * p * 1.2) as usize + 4);
    let mut pos = gap.sample(r) as usize;
    while pos < n {
        out.push(pos);
        pos = pos.saturating_add(gap.sample(r) as usize + 1);
    }
    out
}

/// The clean stream after the link.
pub fn damage(clean: &[u8], faults: &LinkFaults) -> Result<Damaged, SimError> {
    faults.validate()?;
    // Runs: after every delivered byte a run starts with probability q.
    let mut lost = Vec::new();
    let q = faults.run_start_probability();
    if q > 0.0 {
        let mut r = rng(faults.seed, RUN_STREAM);
        let gap = Geometric::new(q).map_err(|e| SimError::Options(format!("dropped runs: {e}")))?;
        let mut pos = gap.sample(&mut r) as usize;
        while pos < clean.len() {
            let len = r.gen_range(faults.run_len.clone());
            let end = pos.saturating_add(len).min(clean.len());
            lost.push(pos..end);
            pos = end.saturating_add(gap.sample(&mut r) as usize + 1);
        }
    }
    let mut bytes = Vec::with_capacity(clean.len());
    let mut source = Vec::with_capacity(clean.len());
    let mut next = 0;
    for run in &lost {
        bytes.extend_from_slice(&clean[next..run.start]);
        source.extend(next..run.start);
        next = run.end;
    }
    bytes.extend_from_slice(&clean[next..]);
    source.extend(next..clean.len());

    let mut r = rng(faults.seed, CORRUPT_STREAM);
    let corrupted = bernoulli_positions(bytes.len(), faults.corrupt, &mut r);
    for &i in &corrupted {
        bytes[i] ^= r.gen_range(1..=255u8);
    }
    Ok(Damaged {
        bytes,
        source,
        corrupted,
        lost,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_wire::{decode_all, Frame, PulseFrame};

    fn stream(n: usize) -> Vec<u8> {
        let mut out = Vec::new();
        for i in 0..n {
            Frame::Pulse(PulseFrame {
                channel: (i % 4) as u8,
                rise: 1000 * i as u32,
                width: 100 + (i % 7) as u16,
            })
            .encode_into(&mut out);
        }
        out
    }

    #[test]
    fn a_perfect_link_changes_nothing() {
        let clean = stream(100);
        let d = damage(&clean, &LinkFaults::default()).unwrap();
        assert_eq!(d.bytes, clean);
        assert_eq!(d.source, (0..clean.len()).collect::<Vec<_>>());
        assert_eq!(d.intact_frames(&clean).len(), 100);
    }

    #[test]
    fn rates_come_out_as_asked_and_the_seed_decides() {
        let clean = stream(100_000); // 1.1 MB
        let f = LinkFaults {
            corrupt: 1e-3,
            drop_fraction: 0.01,
            seed: 5,
            ..Default::default()
        };
        let d = damage(&clean, &f).unwrap();
        assert_eq!(d, damage(&clean, &f).unwrap(), "same seed, same damage");
        let other = damage(&clean, &LinkFaults { seed: 6, ..f.clone() }).unwrap();
        assert_ne!(d.corrupted, other.corrupted);
        let n = clean.len() as f64;
        let corrupt = d.corrupted.len() as f64 / d.bytes.len() as f64;
        // ~1,100 corruptions: 3 σ ≈ 10 %.
        assert!((corrupt / 1e-3 - 1.0).abs() < 0.1, "corruption rate {corrupt:e}");
        // ~110 runs of mean 100 bytes: the fraction is known to ~±30 % at 3 σ.
        let lost = d.lost_bytes() as f64 / n;
        assert!((lost / 0.01 - 1.0).abs() < 0.3, "lost fraction {lost}");
        assert!(d.lost.iter().all(|r| (1..=200).contains(&r.len())));
        assert_eq!(d.bytes.len() + d.lost_bytes(), clean.len());
        for &i in &d.corrupted {
            assert_ne!(d.bytes[i], clean[d.source[i]], "a corrupted byte differs");
        }
    }

    #[test]
    fn the_decoder_recovers_exactly_the_intact_frames() {
        let clean = stream(20_000);
        let (sent, _) = decode_all(&clean);
        let f = LinkFaults {
            corrupt: 2e-3,
            drop_fraction: 0.02,
            seed: 11,
            ..Default::default()
        };
        let d = damage(&clean, &f).unwrap();
        let intact = d.intact_frames(&clean);
        let (got, stats) = decode_all(&d.bytes);
        // Frames of `stream` are in clean order, 11 bytes each.
        let want: Vec<Frame> = intact.iter().map(|s| sent[s.start / 11]).collect();
        assert!(intact.len() < sent.len() && intact.len() > sent.len() * 9 / 10);
        // Every intact frame, in order; anything else is a damaged frame whose CRC matched by
        // chance (1 in 256 of the damage a CRC-8 can miss), which this seed happens not to have.
        assert_eq!(got, want);
        assert!(stats.bad_frames() > 0);
    }

    #[test]
    fn impossible_faults_are_refused() {
        for f in [
            LinkFaults {
                corrupt: 1.5,
                ..Default::default()
            },
            LinkFaults {
                drop_fraction: 1.0,
                ..Default::default()
            },
            LinkFaults {
                drop_fraction: f64::NAN,
                ..Default::default()
            },
            LinkFaults {
                drop_fraction: 0.1,
                run_len: 0..=3,
                ..Default::default()
            },
            LinkFaults {
                drop_fraction: 0.9,
                run_len: 1..=1,
                ..Default::default()
            },
        ] {
            let e = damage(&[0, 1, 2], &f).unwrap_err().to_string();
            assert!(e.starts_with("bad options: "), "{e}");
        }
    }
}

//! The base stations' rotor timing as a real recording shows it: a flash train that wanders
//! slowly, and a sweep in each window that jitters a little against its own flash.
//!
//! Why: on the real A/B recording (`data/real/libsurvive-lh1`, `shared/spec/lighthouse-v1.md`,
//! "Two base stations") a window's sweep moves with its own flash — the per-window common-mode
//! angle noise is 25–45 µrad when each window is timed from its own flash, but 400–570 µrad
//! (1.1–1.5 µs) when the flash times are replaced by a straight-line clock fit — while a lost
//! flash inferred from the same station's previous one is ≤ 0.5 µrad off. So the flash times
//! of one station wander smoothly (over seconds, not from window to window), and the two
//! stations wander independently: slot 1's flash comes 19,600–20,430 ticks at 48 MHz after
//! slot 0's (p1–p99). [`Wander`] is that smooth wander; the per-window jitter of the sweep is
//! drawn by the renderer.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Sinusoids in a wander: enough for an irregular look, few enough to stay smooth.
const TERMS: usize = 4;

/// A smooth random offset of a station's flash times: `Σ a·sin(ω·t + φ)`, seconds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Wander {
    /// (amplitude s, angular frequency rad/s, phase rad)
    terms: Vec<(f64, f64, f64)>,
}

impl Wander {
    /// No wander at all (and no random draws).
    pub fn none() -> Wander {
        Wander::default()
    }

    /// A wander of RMS `rms` seconds made of [`TERMS`] sinusoids with periods drawn between half
    /// and twice `period`; `rms = 0` draws nothing.
    pub fn draw(rms: f64, period: f64, rng: &mut ChaCha8Rng) -> Wander {
        if rms <= 0.0 {
            return Wander::none();
        }
        let mut terms: Vec<(f64, f64, f64)> = (0..TERMS)
            .map(|_| {
                let weight = rng.gen_range(0.5..1.0);
                let p = period * 2f64.powf(rng.gen_range(-1.0..1.0));
                (weight, TAU / p, rng.gen_range(0.0..TAU))
            })
            .collect();
        // The RMS of a sum of sinusoids of distinct frequencies is sqrt(Σ a²/2).
        let norm = (terms.iter().map(|t| t.0 * t.0).sum::<f64>() / 2.0).sqrt();
        terms.iter_mut().for_each(|t| t.0 *= rms / norm);
        Wander { terms }
    }

    /// The offset at world time `t`, seconds.
    pub fn at(&self, t: f64) -> f64 {
        self.terms.iter().map(|&(a, w, p)| a * (w * t + p).sin()).sum()
    }

    /// Its rate of change at `t` (s/s): the station's rotors run this much slow, relatively.
    pub fn rate(&self, t: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(a, w, p)| a * w * (w * t + p).cos())
            .sum()
    }

    /// Whether it is zero everywhere.
    pub fn is_none(&self) -> bool {
        self.terms.is_empty()
    }

    /// The largest offset it can reach, seconds.
    pub fn bound(&self) -> f64 {
        self.terms.iter().map(|t| t.0.abs()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Stream};

    #[test]
    fn wander_has_the_asked_rms_and_its_rate_is_its_derivative() {
        let w = Wander::draw(2e-6, 5.0, &mut stream(3, Stream::Rotor, 0));
        let n = 200_000;
        let dt = 2000.0 / n as f64;
        let ms = (0..n).map(|k| w.at(k as f64 * dt).powi(2)).sum::<f64>() / n as f64;
        assert!((ms.sqrt() / 2e-6 - 1.0).abs() < 0.1, "rms {}", ms.sqrt());
        for t in [0.3, 7.0, 55.5] {
            let h = 1e-4;
            let fd = (w.at(t + h) - w.at(t - h)) / (2.0 * h);
            assert!((fd - w.rate(t)).abs() < 1e-12, "{fd} vs {}", w.rate(t));
        }
        assert!(w.bound() >= 2e-6);
        let none = Wander::draw(0.0, 5.0, &mut stream(3, Stream::Rotor, 0));
        assert!(none.is_none() && none.at(1.0) == 0.0 && none.rate(1.0) == 0.0);
    }
}

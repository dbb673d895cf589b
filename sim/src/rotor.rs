//! The base stations' rotor timing as a real recording shows it: a flash train that wanders
//! slowly, and a sweep in each window that jitters a little against its own flash.
//!
//! Why: on the real A/B recording (`data/real/libsurvive-lh1`, `shared/spec/lighthouse-v1.md`,
//! "Two base stations") a window's sweep moves with its own flash — the per-window common-mode
//! angle noise is 25–45 µrad when each window is timed from its own flash, but hundreds of µrad
//! when the flash times are replaced by a straight-line clock fit — and slot 1's flash comes
//! 19,600–20,430 ticks at 48 MHz after slot 0's (p1–p99): the stations wander independently.
//! Measured here on that recording's flash times (48 MHz ticks, slot 0 / slot 1, 16 s): off a
//! straight line by 91 / 71 ticks RMS, but consecutive flashes jump by 272 / 199 ticks (second
//! difference) while flashes two windows apart differ by only 10 / 8, twenty apart by 76 / 57
//! and sixty apart by 132 / 99. So each of a station's two rotors — a window's flash is timed
//! by the rotor that sweeps next, the axis it announces — wanders on its own, smoothly, over
//! about a second, by ~2 µs; a phase that moves is a speed that changes (~10 ppm), so each
//! sweep runs at its rotor's own momentary rate. [`Wander`] is one such smooth wander,
//! [`Timing`] a station's (a common part and one per rotor); the per-window jitter of the
//! sweep against its flash is drawn by the renderer.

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

/// A station's flash timing: a wander common to both rotors (`phase_wander`) and one of each
/// rotor on its own (`rotor_wander`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timing {
    pub common: Wander,
    pub rotor: [Wander; 2],
}

impl Timing {
    /// Draws a station's timing (nothing for zero RMS): the common wander, then rotor 0's,
    /// then rotor 1's.
    pub fn draw(spec: &crate::scene::StationSpec, rng: &mut ChaCha8Rng) -> Timing {
        let common = Wander::draw(spec.phase_wander, spec.phase_wander_period, rng);
        let r0 = Wander::draw(spec.rotor_wander, spec.rotor_wander_period, rng);
        let r1 = Wander::draw(spec.rotor_wander, spec.rotor_wander_period, rng);
        Timing {
            common,
            rotor: [r0, r1],
        }
    }

    /// The offset of a flash timed by rotor `axis` at world time `t`, seconds.
    pub fn offset(&self, axis: usize, t: f64) -> f64 {
        self.common.at(t) + self.rotor[axis].at(t)
    }

    /// How much slow rotor `axis` runs at `t` (s/s).
    pub fn rate(&self, axis: usize, t: f64) -> f64 {
        self.common.rate(t) + self.rotor[axis].rate(t)
    }

    /// Whether rotor `axis` keeps perfect time.
    pub fn is_none(&self, axis: usize) -> bool {
        self.common.is_none() && self.rotor[axis].is_none()
    }

    /// The largest offset, seconds.
    pub fn bound(&self) -> f64 {
        self.common.bound() + self.rotor[0].bound().max(self.rotor[1].bound())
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

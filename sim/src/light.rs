//! What each sensor makes of a sync flash: whether it catches it, and how late it rises.
//!
//! Why: on real sensors (the libsurvive recording in `data/real/libsurvive-lh1`) the rises of
//! one flash spread by up to ~3,000 ticks at 48 MHz (62 µs) because weakly lit sensors trigger
//! late, while the falls agree within ~80 ticks; late pulses are therefore short and 7–23 % of
//! single pulses round to a wrong code, and late in a session only 1–3 sensors still catch a
//! flash. A decoder that takes a majority code, a median rise or a fixed grouping window fails
//! on that light; this module makes it.
//!
//! The model (`scene::SensorOptics`): a sensor at distance `d` whose normal is `incidence` off
//! the direction to the station receives `L = cos(incidence)·(1 m / d)²` (1 when facing a
//! station at 1 m), times `10^(light_noise·N(0,1))` of flicker per flash. The flash's light
//! rises as `1 − exp(−t/τ)` (τ = `sync_rise_time`) and a sensor triggers when what it receives
//! reaches its threshold `sync_threshold`, at `t(L) = −τ·ln(1 − threshold/L)`: strongly lit
//! sensors trigger almost at once, those near the threshold ever later, and those below it
//! never (they miss the flash — more often far from the station, where all light is weak). The
//! flash start, for the truth as for a decoder, is the earliest rise: the best-lit sensor's.
//! Every other sensor rises `t(L) − t(L_best)` after it; one that would rise more than
//! `sync_rise_max` after it, or keep less than [`MIN_PULSE_S`] of pulse, misses the flash too.
//! Falls are unchanged (the light goes off at once).

use rand_chacha::ChaCha8Rng;

use crate::rng::normal;
use crate::scene::SensorOptics;

/// A late sync pulse shorter than this is not a pulse at all.
pub const MIN_PULSE_S: f64 = 1e-6;

/// Light received from a station, relative to facing it at 1 m.
pub fn level(cos_incidence: f64, distance: f64) -> f64 {
    cos_incidence.max(0.0) / (distance * distance)
}

/// One flash's light at each sensor, by the scene's optics.
pub struct Flash<'a> {
    pub optics: &'a SensorOptics,
}

impl Flash<'_> {
    /// The light a sensor receives in this flash: `level` with its flicker (no draw when
    /// `light_noise` is 0).
    pub fn received(&self, level: f64, rng: &mut ChaCha8Rng) -> f64 {
        if self.optics.light_noise > 0.0 {
            level * 10f64.powf(self.optics.light_noise * normal(rng))
        } else {
            level
        }
    }

    /// Whether a sensor receiving `light` triggers at all.
    pub fn triggers(&self, light: f64) -> bool {
        light > self.optics.sync_threshold
    }

    /// When a sensor receiving `light` (above the threshold) triggers after the flash's light
    /// starts, seconds (0 when the model is off).
    pub fn trigger_time(&self, light: f64) -> f64 {
        let (tau, th) = (self.optics.sync_rise_time, self.optics.sync_threshold);
        if tau <= 0.0 || th <= 0.0 {
            return 0.0;
        }
        -tau * (-th / light).ln_1p()
    }

    /// How late a sensor receiving `light` rises after the flash's best-lit one (receiving
    /// `best`), or `None` if that is too late for its pulse, `length` seconds long at full
    /// light.
    pub fn rise_delay(&self, light: f64, best: f64, length: f64) -> Option<f64> {
        if self.optics.sync_rise_time <= 0.0 || self.optics.sync_threshold <= 0.0 {
            return Some(0.0);
        }
        let delay = (self.trigger_time(light) - self.trigger_time(best)).max(0.0);
        (delay <= self.optics.sync_rise_max && length - delay >= MIN_PULSE_S).then_some(delay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Stream};

    #[test]
    fn the_best_lit_rises_first_weaker_ones_later_the_weakest_not_at_all() {
        let optics = SensorOptics {
            sync_rise_time: 10e-6,
            sync_threshold: 0.03,
            ..SensorOptics::default()
        };
        let f = Flash { optics: &optics };
        assert_eq!(f.rise_delay(0.15, 0.15, 70e-6), Some(0.0));
        // Twice the threshold: τ·ln 2 after the light starts.
        assert!((f.trigger_time(0.06) - 10e-6 * 2f64.ln()).abs() < 1e-15);
        let d = f.rise_delay(0.06, 0.15, 70e-6).unwrap();
        assert!((d - 10e-6 * (2f64.ln() - (1.25f64).ln())).abs() < 1e-15, "{d}");
        // 0.1 % above the threshold: 69 µs, later than 62.5 µs.
        assert_eq!(f.rise_delay(0.03003, 0.15, 135e-6), None);
        // 30 µs late leaves 32.5 µs of a 62.5 µs pulse, but not of a 30.5 µs one.
        let l = 0.03 / (1.0 - (-3.0f64 - (1.25f64).ln()).exp());
        assert!(f.rise_delay(l, 0.15, 62.5e-6).is_some());
        assert_eq!(f.rise_delay(l, 0.15, 30.5e-6), None);
        assert!(!f.triggers(0.03) && f.triggers(0.0301));
        assert_eq!(level(0.5, 2.0), 0.125);
    }

    #[test]
    fn defaults_never_delay_never_miss_never_draw() {
        let quiet = SensorOptics::default();
        let q = Flash { optics: &quiet };
        let mut a = stream(1, Stream::Light, 0);
        let b = a.clone();
        assert!(q.triggers(1e-9));
        assert_eq!(q.received(0.3, &mut a), 0.3);
        assert_eq!(q.rise_delay(1e-6, 1.0, 62.5e-6), Some(0.0));
        assert_eq!(a, b, "no draw with the defaults");
    }
}

//! Deterministic random streams.
//!
//! Each purpose draws from its own ChaCha stream of the one seed, so that changing, say, the
//! number of turns (which changes how many numbers the motion draws) leaves the manufacturing
//! errors, the leg measurements and the base-station id as they were.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// What a stream is for; the value is the ChaCha stream number (runs add their index).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Stream {
    Manufacturing = 1,
    Measurement = 2,
    Stations = 3,
    Motion = 0x100,
    Timing = 0x200,
    Jitter = 0x300,
    /// What each sensor catches of each flash: light flicker, catches, lost flashes.
    Light = 0x400,
    /// The stations' rotors: phase wander and per-window sweep jitter.
    Rotor = 0x500,
}

pub(crate) fn stream(seed: u64, which: Stream, run: usize) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(which as u64 + run as u64);
    r
}

/// A standard normal draw.
pub(crate) fn normal(r: &mut ChaCha8Rng) -> f64 {
    r.sample(StandardNormal)
}

//! The decoder as it was before the corrected LH1 contract (the host's `lh1` module at commit
//! 7c91694: majority code, median rise, one global period), frozen here only as the named
//! baseline of `benches/decode.rs`. Its tests were dropped; its imports follow today's wire API.
#![allow(dead_code)]

pub mod flashes;
pub mod hits;
pub mod period;
pub mod pulses;
pub mod samples;
pub mod stations;

pub use flashes::Flash;
pub use hits::Hit;

/// What the old pipeline produced, enough for the bench to keep it honest.
pub struct Decoded {
    pub flashes: Vec<Flash>,
    pub hits: Vec<Hit>,
    pub samples: usize,
    pub stations: Vec<stations::Station>,
}

/// The old `decode_recording` followed by its pairing into samples.
pub fn decode_recording(bytes: &[u8]) -> Decoded {
    let p = pulses::collect(bytes);
    let flashes = flashes::group(&p);
    let windows = period::measure(&flashes);
    let (hits, _) = hits::classify(&p, &flashes, &windows);
    let stations = stations::decode(&flashes);
    let samples = samples::samples(&hits, samples::Pairing::InterpolateTheta).len();
    Decoded {
        flashes,
        hits,
        samples,
        stations,
    }
}

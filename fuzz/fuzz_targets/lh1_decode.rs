//! The LH1 decoder on arbitrary recording bytes, down to station samples: never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let d = lighthouse_decode::decode_recording(data);
    let _ = d.pulses_per_channel();
    let _ = d.info();
    for pairing in [lighthouse_decode::Pairing::InterpolateTheta, lighthouse_decode::Pairing::AsMeasured] {
        let opts = lighthouse_decode::SampleOptions {
            pairing,
            ..Default::default()
        };
        let _ = d.station_samples(&opts, &[("self", &d)]);
    }
});

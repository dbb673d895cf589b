//! The host LH1 decoder on arbitrary recording bytes: never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let d = lighthouse_decode::decode_recording(data);
    let _ = d.pulses_per_channel();
    let _ = d.info();
});

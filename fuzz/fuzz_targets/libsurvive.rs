//! The libsurvive recording reader on any UTF-8 text, then every device's conversion to a
//! recording and its decoding: Ok or counted, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let rec = lighthouse::io::libsurvive::Recording::parse(text);
    for d in rec.devices.values() {
        let _ = d.channel_map();
        let bytes = d.lhs_bytes();
        let decoded = lighthouse_decode::decode_recording(&bytes);
        let _ = decoded.station_samples(&Default::default(), &[]);
    }
});

//! The stations-file parser on any UTF-8 text: Ok or a clean error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = lighthouse::io::stations_file::parse(text, "fuzz.toml") {
        let _ = e.to_string();
    }
});

//! The hits-CSV reader (`track --hits`) on any UTF-8 text: rows or a clean error naming the line,
//! never a panic; what it reads writes back to the same rows.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lighthouse::io::hits_csv;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match hits_csv::parse(text, "fuzz.csv") {
        Ok(rows) => {
            let again = hits_csv::parse(&hits_csv::to_csv(rows.iter().copied()), "again.csv").expect("written rows read back");
            assert_eq!(again, rows, "rows change in a write and read");
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});

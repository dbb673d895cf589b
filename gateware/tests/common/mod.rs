//! What the EDA tests share: finding a tool, or saying why a test skips.

use std::process::Command;

pub mod vcd_read;

/// Whether `name` is installed. A missing tool makes the calling test skip with a printed
/// reason, or fail when `LIGHTHOUSE_REQUIRE_EDA=1` (as CI sets it).
pub fn tool(name: &str) -> bool {
    let found = Command::new("which")
        .arg(name)
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !found {
        if std::env::var("LIGHTHOUSE_REQUIRE_EDA").as_deref() == Ok("1") {
            panic!("{name} is required (LIGHTHOUSE_REQUIRE_EDA=1) but not installed");
        }
        eprintln!("skipping: {name} not installed");
    }
    found
}

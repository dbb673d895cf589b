//! What the EDA and simulation tests share: finding a tool (or saying why a test skips), and
//! the waveform of a run whose bytes came out wrong.
#![allow(dead_code)] // each test binary uses its own part

use std::path::PathBuf;
use std::process::Command;

use lighthouse_gateware::{try_simulate_top_traced, GatewareParams, PinPulse};

pub mod icarus;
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

/// Writes the waveform of the rust-hdl run of `pulses` to `<target>/tmp/<name>.vcd` (for
/// GTKWave) and gives its path.
pub fn waves_of_run(name: &str, p: &GatewareParams, pulses: &[PinPulse], until: u64) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.vcd"));
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    try_simulate_top_traced(p, pulses, until, &mut out).unwrap();
    path
}

/// Fails when two byte streams of one run differ, after writing the run's waveform (named
/// after the test) and printing where it is, so the failure can be opened in GTKWave.
pub fn assert_bytes_eq(
    what: &str,
    got: &[u8],
    want: &[u8],
    p: &GatewareParams,
    pulses: &[PinPulse],
    until: u64,
) {
    if got == want {
        return;
    }
    let first = got
        .iter()
        .zip(want)
        .position(|(a, b)| a != b)
        .unwrap_or(got.len().min(want.len()));
    let test = std::thread::current().name().unwrap_or("run").replace("::", "-");
    let path = waves_of_run(&test, p, pulses, until);
    let path = path.display();
    panic!(
        "{what}: byte streams differ ({} and {} bytes, first difference at byte {first}); \
         waveform of the rust-hdl run: {path} (gtkwave {path})",
        got.len(),
        want.len(),
    );
}

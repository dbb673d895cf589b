//! Checks of the emitted Verilog with the open EDA tools. Each test prints a reason and
//! returns when its tool is missing, unless LIGHTHOUSE_REQUIRE_EDA=1 makes that a failure.

use std::path::Path;
use std::process::Command;

use lighthouse_gateware::{verilog, GatewareParams, SelfTestMode};

mod common;
use common::tool;

fn write_verilog(dir: &Path, p: &GatewareParams) -> std::path::PathBuf {
    let path = dir.join(format!("capture{}_{:?}.v", p.sensors, p.self_test));
    std::fs::write(&path, verilog(p).unwrap()).unwrap();
    path
}

#[test]
fn verilator_lint_has_no_errors() {
    if !tool("verilator") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let builds = [4, 8, 16, 32]
        .map(GatewareParams::with_sensors)
        .into_iter()
        .chain([
            self_test(8, SelfTestMode::Key1),
            self_test(32, SelfTestMode::Always),
        ]);
    for p in builds {
        let n = p.sensors;
        let v = write_verilog(dir.path(), &p);
        let out = Command::new("verilator")
            .args([
                "--lint-only",
                "-Wno-fatal",
                "-Wno-WIDTH",
                "-Wno-UNUSED",
                "--top-module",
                "lighthouse_capture",
            ])
            .arg(&v)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success() && !err.contains("%Error"),
            "N={n} {:?}: {err}",
            p.self_test
        );
    }
}

/// Yosys `synth_intel` for Cyclone IV E: (LUT cells, flip-flops, latches).
fn synth(dir: &Path, p: &GatewareParams) -> (usize, usize, usize, String) {
    let v = write_verilog(dir, p);
    let script = format!(
        "read_verilog {}; synth_intel -family cycloneive -top lighthouse_capture; stat",
        v.display()
    );
    let out = Command::new("yosys").args(["-p", &script]).output().unwrap();
    let log = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "yosys failed: {log}");
    let count = |cell: &str| -> usize {
        log.lines()
            .filter(|l| l.trim_start().starts_with(cell))
            .filter_map(|l| l.split_whitespace().nth(1).and_then(|n| n.parse().ok()))
            .next_back()
            .unwrap_or(0)
    };
    let luts = count("cycloneive_lcell_comb");
    let ffs = count("dffeas");
    let latches = log
        .lines()
        .filter(|l| l.contains("$_DLATCH") || l.contains("Latch inferred"))
        .count();
    (luts, ffs, latches, log)
}

/// The default suite synthesises the smallest tested build: no latches, real cells.
#[test]
fn yosys_synthesises_the_four_sensor_build_without_latches() {
    if !tool("yosys") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (luts, ffs, latches, log) = synth(dir.path(), &GatewareParams::with_sensors(4));
    eprintln!("N=4: {luts} LUT cells, {ffs} flip-flops, {latches} latches");
    assert_eq!(latches, 0, "{log}");
    assert!(luts > 100 && ffs > 100, "{log}");
}

/// Issue 3's acceptance: the 32-channel build fits in 2,500 LUT cells.
#[test]
fn yosys_fits_32_channels_in_2500_luts() {
    if !tool("yosys") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let (luts, ffs, latches, log) = synth(dir.path(), &GatewareParams::with_sensors(32));
    eprintln!(
        "N=32: {luts} LUT cells, {ffs} flip-flops, {latches} latches ({:?})",
        t.elapsed()
    );
    assert_eq!(latches, 0, "{log}");
    assert!(luts > 1_000, "implausibly few cells: {log}");
    assert!(luts <= 2_500, "32-channel build uses {luts} LUT cells");
}

fn self_test(n: usize, mode: SelfTestMode) -> GatewareParams {
    GatewareParams {
        self_test: mode,
        ..GatewareParams::with_sensors(n)
    }
}

/// Issue 14's budget: the self-test generator (KEY1 build, the larger: it keeps the pins'
/// path) does not push the 32-channel build past 2,500 LUT cells.
#[test]
fn yosys_fits_32_channels_with_the_self_test_in_2500_luts() {
    if !tool("yosys") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let (luts, ffs, latches, log) = synth(dir.path(), &self_test(32, SelfTestMode::Key1));
    eprintln!(
        "N=32 with self-test: {luts} LUT cells, {ffs} flip-flops, {latches} latches ({:?})",
        t.elapsed()
    );
    assert_eq!(latches, 0, "{log}");
    assert!(luts > 1_000, "implausibly few cells: {log}");
    assert!(luts <= 2_500, "32-channel self-test build uses {luts} LUT cells");
}

/// The table of gateware/README.md ("Resources"), each N without the self-test generator,
/// with it on KEY1 and with it always on:
/// `cargo test -p lighthouse-gateware --test eda -- --ignored --nocapture`.
#[test]
#[ignore = "the full Yosys sweep (N = 4, 8, 16, 32, without and with self-test); run with --ignored"]
fn yosys_cell_counts() {
    if !tool("yosys") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let builds = [4, 8, 16, 32]
        .into_iter()
        .flat_map(|n| [SelfTestMode::Off, SelfTestMode::Key1, SelfTestMode::Always].map(|m| self_test(n, m)));
    for p in builds {
        let n = p.sensors;
        let (luts, ffs, latches, log) = synth(dir.path(), &p);
        let rams = log
            .lines()
            .filter(|l| l.trim_start().starts_with("altsyncram"))
            .filter_map(|l| l.split_whitespace().nth(1).and_then(|n| n.parse::<usize>().ok()))
            .next_back()
            .unwrap_or(0);
        eprintln!("| {n} | {:?} | {luts} | {ffs} | {rams} |", p.self_test);
        assert_eq!(latches, 0, "{log}");
        assert_eq!(rams, 2, "the FIFO is not on block RAM: {log}");
        assert!(luts > 0, "{log}");
    }
}

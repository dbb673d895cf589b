//! Simulation speed of the full top level (N = 4): the rust-hdl stepping loop in cycles/s,
//! effective (with its exact jumps over quiet time) and stepped (every tick), and the same
//! stimulus under Verilator (when installed) for the ratios, all in one run.
//!
//! The stimulus keeps the design busy (a pulse on some channel every 2,000 ticks, so the
//! UART never idles); the jumps then run within each byte, between the edges that the pulses
//! and the framer's next byte force to be stepped.

use std::process::Command;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use lighthouse_gateware::{simulate_top, simulate_top_stepped, verilog, GatewareParams, PinPulse, PROJECT};

const TICKS: u64 = 200_000;

fn stimulus() -> Vec<PinPulse> {
    (0..TICKS / 2_000)
        .map(|n| PinPulse {
            channel: (n % 4) as u8,
            start: 500 + 2_000 * n,
            end: 500 + 2_000 * n + 300,
        })
        .collect()
}

const MAIN_CPP: &str = r#"
#include "Vlighthouse_capture.h"
#include <chrono>
#include <cstdio>
int main() {
    Vlighthouse_capture top;
    top.reset_n = 1; top.sensors = 0xF; top.clock = 0; top.eval();
    auto t0 = std::chrono::steady_clock::now();
    unsigned long bytes = 0; int last = 1;
    for (long k = -1; k <= @TICKS@; ++k) {
        long n = (k - 500) / 2000, off = (k - 500) % 2000;
        unsigned light = (k >= 500 && off < 300) ? (1u << (n % 4)) : 0u;
        top.sensors = light ^ 0xFu;
        top.clock = 0; top.eval();
        top.clock = 1; top.eval();
        if (last && !top.uart_tx) bytes++;
        last = top.uart_tx;
    }
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    printf("%f %lu\n", (@TICKS@ + 2) / s, bytes);
    return 0;
}
"#;

/// Cycles/s of the same stimulus under Verilator, or None when it is not installed.
fn verilator_rate(p: &GatewareParams) -> Option<f64> {
    let ok = Command::new("which")
        .arg("verilator")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        eprintln!("verilator not installed: no ratio");
        return None;
    }
    let dir = tempfile::tempdir().ok()?;
    std::fs::write(dir.path().join(format!("{PROJECT}.v")), verilog(p).ok()?).ok()?;
    std::fs::write(
        dir.path().join("main.cpp"),
        MAIN_CPP.replace("@TICKS@", &TICKS.to_string()),
    )
    .ok()?;
    let st = Command::new("verilator")
        .current_dir(dir.path())
        .args([
            "--cc",
            "--exe",
            "--build",
            "-O3",
            "-Wno-fatal",
            "-Wno-WIDTH",
            "-Wno-UNUSED",
            "--top-module",
            PROJECT,
        ])
        .arg(format!("{PROJECT}.v"))
        .arg("main.cpp")
        .output()
        .ok()?;
    if !st.status.success() {
        eprintln!("verilator build failed: {}", String::from_utf8_lossy(&st.stderr));
        return None;
    }
    let out = Command::new(dir.path().join("obj_dir").join(format!("V{PROJECT}")))
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace().next()?.parse().ok()
}

fn bench(c: &mut Criterion) {
    let p = GatewareParams::with_sensors(4);
    let s = stimulus();
    let mut g = c.benchmark_group("simulate_top_n4");
    g.sample_size(10);
    g.bench_function("200k_busy_ticks", |b| b.iter(|| simulate_top(&p, &s, TICKS)));
    g.finish();
    // Effective rate (jumps over quiet time) and the per-cycle rate (every tick stepped).
    let t = Instant::now();
    let bytes = simulate_top(&p, &s, TICKS);
    let effective = TICKS as f64 / t.elapsed().as_secs_f64();
    let t = Instant::now();
    let stepped_bytes = simulate_top_stepped(&p, &s, TICKS);
    let stepped = TICKS as f64 / t.elapsed().as_secs_f64();
    assert!(bytes == stepped_bytes, "the jumps changed the bytes");
    println!(
        "rust-hdl, N=4: {effective:.0} cycles/s effective, {stepped:.0} cycles/s stepped ({} bytes)",
        bytes.len()
    );
    if let Some(v) = verilator_rate(&p) {
        println!(
            "Verilator, same stimulus: {v:.0} cycles/s; Verilator/rust-hdl = {:.1}x effective, {:.1}x stepped",
            v / effective,
            v / stepped
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

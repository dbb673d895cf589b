//! Co-simulation: the emitted Verilog under Icarus Verilog against the rust-hdl simulation.
//! Skips (with a message) when `iverilog` is missing, unless LIGHTHOUSE_REQUIRE_EDA=1.

use std::path::Path;
use std::process::Command;

use lighthouse_gateware::{model_bytes, simulate_top, write_project, GatewareParams, PinPulse, PROJECT};
use lighthouse_wire::{decode_all, Frame};

mod common;
use common::{assert_bytes_eq, tool};

fn pulse(channel: u8, start: u64, end: u64) -> PinPulse {
    PinPulse { channel, start, end }
}

/// Runs `verilog` under Icarus with the stimulus and returns the UART bytes finished by `until`.
fn icarus(dir: &Path, verilog: &Path, p: &GatewareParams, pulses: &[PinPulse], until: u64) -> Vec<u8> {
    common::icarus::run(dir, verilog, p, pulses, None, until)
}

/// Reruns the simulation `icarus` built in `dir` with its ports dumped, and copies the dump to
/// `<target>/tmp/<name>.vcd` (the temporary directory goes when the test fails).
fn icarus_waves(dir: &Path, name: &str) -> std::path::PathBuf {
    let out = Command::new("vvp")
        .current_dir(dir)
        .args(["-n", "sim.vvp", "+vcd"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "vvp +vcd: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.vcd"));
    std::fs::copy(dir.join("icarus.vcd"), &path).unwrap();
    path
}

fn pulses_of(bytes: &[u8]) -> (Vec<(u8, u32, u16)>, Vec<u32>) {
    let (frames, stats) = decode_all(bytes);
    assert_eq!(stats.bad_frames(), 0, "{stats:?}");
    let mut pulses = Vec::new();
    let mut dropped = Vec::new();
    for f in frames {
        match f {
            Frame::Pulse(p) => pulses.push((p.channel, p.rise, p.width)),
            Frame::Status(s) => dropped.push(s.dropped),
        }
    }
    (pulses, dropped)
}

#[test]
fn icarus_matches_rust_hdl_bit_for_bit() {
    if !tool("iverilog") {
        return;
    }
    // 2.5 Mbaud (divisor 20) keeps the run short.
    let mut p = GatewareParams {
        baud: 2_500_000,
        ..GatewareParams::with_sensors(4)
    };
    p.fifo_depth_log2 = 4;
    let mut s: Vec<PinPulse> = (0..4).map(|c| pulse(c, 200, 2_200)).collect(); // sync flash
    s.extend([
        pulse(0, 3_000, 3_002), // glitch
        pulse(1, 3_100, 3_400), // staggered
        pulse(2, 3_150, 3_500),
        pulse(3, 3_120, 3_350),
        pulse(3, 3_352, 3_360),  // bridged dropout
        pulse(0, 4_000, 70_000), // stuck: saturates
    ]);
    // Overflow burst: 3 × 10 pulses within 200 ticks into a 16-deep FIFO.
    for n in 0..10u64 {
        for c in 1..4u8 {
            s.push(pulse(c, 72_000 + 20 * n, 72_010 + 20 * n));
        }
    }
    let until = 160_000;
    let dir = tempfile::tempdir().unwrap();
    let v = dir.path().join("dut.v");
    std::fs::write(&v, lighthouse_gateware::verilog(&p).unwrap()).unwrap();
    let ica = icarus(dir.path(), &v, &p, &s, until);
    let sim = simulate_top(&p, &s, until);
    if ica != sim {
        eprintln!(
            "Icarus's waveform: {}",
            icarus_waves(dir.path(), "cosim-icarus").display()
        );
    }
    assert_bytes_eq("Icarus vs rust-hdl", &ica, &sim, &p, &s, until);
    let model = model_bytes(&p, &s, until);
    assert_bytes_eq("model vs rust-hdl", &model, &sim, &p, &s, until);
    let (got, _) = pulses_of(&ica);
    assert_eq!(
        &got[..4],
        &[(0, 201, 2000), (1, 201, 2000), (2, 201, 2000), (3, 201, 2000)]
    );
    assert!(
        got.contains(&(1, 3_101, 300)) && got.contains(&(2, 3_151, 350)) && got.contains(&(3, 3_121, 240))
    );
    assert!(got.contains(&(0, 4_001, 0xFFFF)));
    assert!(!got.iter().any(|&(c, r, _)| c == 0 && r == 3_001));
    let burst = got.iter().filter(|&&(_, r, _)| r >= 72_000).count();
    assert!(
        burst > 16 && burst < 30,
        "{burst} of the 30 burst pulses went out"
    );
}

#[test]
fn eight_sensor_project_runs_under_icarus() {
    if !tool("iverilog") {
        return;
    }
    let p = GatewareParams::with_sensors(8);
    let dir = tempfile::tempdir().unwrap();
    write_project(&p, dir.path()).unwrap();
    let v = dir.path().join(format!("{PROJECT}.v"));
    // One LH1-like sync flash on all sensors, then a sweep hitting them one after another.
    let mut s: Vec<PinPulse> = (0..8).map(|c| pulse(c, 1_000, 1_000 + 5_000)).collect();
    s.extend((0..8).map(|c| pulse(c, 20_000 + 1_500 * c as u64, 20_000 + 1_500 * c as u64 + 250)));
    let until = 120_000;
    let bytes = icarus(dir.path(), &v, &p, &s, until);
    let (got, dropped) = pulses_of(&bytes);
    let mut want: Vec<(u8, u32, u16)> = (0..8).map(|c| (c, 1_001, 5_000)).collect();
    want.extend((0..8).map(|c| (c, 20_001 + 1_500 * c as u32, 250)));
    if got != want {
        eprintln!(
            "Icarus's waveform: {}",
            icarus_waves(dir.path(), "cosim8-icarus").display()
        );
        let path = common::waves_of_run("cosim8-rust-hdl", &p, &s, until);
        eprintln!("rust-hdl's waveform: {}", path.display());
    }
    assert_eq!(got, want);
    assert_eq!(dropped, vec![0]);
}

/// The dump a failing comparison leaves (`icarus_waves`) holds the board's UART line: read
/// back, it gives the bytes Icarus sent.
#[test]
fn icarus_dumps_its_ports_for_a_failing_comparison() {
    if !tool("iverilog") {
        return;
    }
    let p = GatewareParams {
        baud: 2_500_000,
        ..GatewareParams::with_sensors(2)
    };
    let s = [pulse(0, 100, 400), pulse(1, 150, 420)];
    let until = 6_000;
    let dir = tempfile::tempdir().unwrap();
    let v = dir.path().join("dut.v");
    std::fs::write(&v, lighthouse_gateware::verilog(&p).unwrap()).unwrap();
    let bytes = icarus(dir.path(), &v, &p, &s, until);
    let w = common::vcd_read::Waves::read(&icarus_waves(dir.path(), "icarus-dump-check"));
    let period = w.units_per_second / p.clock_hz as u64;
    let line = w.bit("tb.dut.uart_tx");
    // Icarus's edge of tick k is at 20(k + 1) + 10 ns; the stream's last cycle ends at the
    // edge after `until`.
    let end = (until + 2) * period + period / 2;
    let from_line = common::vcd_read::uart_bytes(&line, p.divisor() as u64 * period, end);
    assert!(bytes.len() > 10);
    assert_eq!(from_line, bytes);
}

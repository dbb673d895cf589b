//! A `--self-test` build's Verilog under Icarus Verilog (and, for a whole OOTX frame, under
//! Verilator): the generated pattern, through the whole capture path, gives exactly the bytes
//! the software model predicts for the pattern's definition (`lighthouse_lh1::selftest`) as
//! pin pulses, and the pattern decodes as one base station with the pattern's id and angles.
//! Skips (with a message) when a tool is missing, unless LIGHTHOUSE_REQUIRE_EDA=1.

use std::path::Path;
use std::process::Command;

use lighthouse_gateware::blocks::self_test::pin_pulses;
use lighthouse_gateware::{model_bytes, verilog, GatewareParams, PinPulse, SelfTestMode, PROJECT};
use lighthouse_lh1::selftest::{self_test_info, SELF_TEST, SELF_TEST_ID};
use lighthouse_lh1::{Axis, OotxDecoder, SyncCode};
use lighthouse_wire::{decode_all, Frame};

mod common;
use common::tool;

/// Runs the build's Verilog under Icarus; `sensors` are pulses on the real pins (pin polarity
/// applied here), KEY1 is held until `release`. Returns the bytes finished by `until`.
fn icarus(p: &GatewareParams, sensors: &[PinPulse], release: u64, until: u64) -> Vec<u8> {
    icarus_on(p, &verilog(p).unwrap(), sensors, release, until)
}

/// [`icarus`] on the given Verilog of the build `p`.
fn icarus_on(p: &GatewareParams, verilog: &str, sensors: &[PinPulse], release: u64, until: u64) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let v = dir.path().join("dut.v");
    std::fs::write(&v, verilog).unwrap();
    common::icarus::run(dir.path(), &v, p, sensors, Some(release), until)
}

/// The build's parameters without the generator: what the model is run with.
fn without(p: &GatewareParams) -> GatewareParams {
    GatewareParams {
        self_test: SelfTestMode::Off,
        ..p.clone()
    }
}

/// A real sensor's 8 µs pulse on `channel` from tick `start`.
fn sensor_pulse(channel: u8, start: u64) -> PinPulse {
    PinPulse {
        channel,
        start,
        end: start + 400,
    }
}

/// A KEY1 build under Icarus: KEY1 held from power-up until `release`, a sensor pulse while
/// it is held (not seen) and one after (seen). The bytes are the model's for the pattern's
/// definition up to `release` plus the later pulse, and the pattern's pulses are where the
/// definition puts them: each flash with its window's code, and each sweep pulse.
fn key1_build(release: u64, until: u64, held: PinPulse, after: PinPulse) {
    let p = GatewareParams {
        self_test: SelfTestMode::Key1,
        ..GatewareParams::with_sensors(4)
    };
    let t = std::time::Instant::now();
    let bytes = icarus(&p, &[held, after], release, until);
    eprintln!("Icarus: {until} ticks in {:?}", t.elapsed());
    let mut want = pin_pulses(&SELF_TEST, p.sensors, release);
    assert!(want.iter().all(|q| q.end < release), "KEY1 released in the dark");
    let generated = want.len();
    want.push(after);
    assert!(
        bytes == model_bytes(&without(&p), &want, until),
        "Icarus differs from the model"
    );
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(stats.bad_frames(), 0);
    let pulses: Vec<(u8, u32, u16)> = frames
        .iter()
        .filter_map(|f| match f {
            Frame::Pulse(q) => Some((q.channel, q.rise, q.width)),
            Frame::Status(_) => None,
        })
        .collect();
    assert_eq!(pulses.len(), generated + 1);
    let (bits, unit, w) = (
        SELF_TEST.ootx_bits(),
        SELF_TEST.unit_ticks,
        SELF_TEST.window_ticks(),
    );
    for window in 0..release.div_ceil(w) {
        let code = SELF_TEST.code(window, &bits);
        let flash = (window * w) as u32 + unit;
        let len = (SELF_TEST.flash_units(code) * unit) as u16;
        assert_eq!(SyncCode::nearest(len as f64 / 50e6).0, code);
        for c in 0..4u8 {
            assert!(pulses.contains(&(c, flash, len)), "window {window} flash on {c}");
            let rise = (window * w) as u32 + SELF_TEST.channel_unit(code.axis, c) * unit;
            if (rise as u64) < release {
                assert!(
                    pulses.contains(&(c, rise, unit as u16)),
                    "window {window} sweep on {c}"
                );
            }
        }
    }
    assert_eq!(
        pulses.last(),
        Some(&(after.channel, (after.start + 1) as u32, 400))
    );
    assert!(!pulses.iter().any(|q| q.1 as u64 == held.start + 1));
}

/// Default suite (about 45,000 ticks): window 0's flash, then KEY1 released.
#[test]
fn icarus_key1_build_sends_the_first_flash_then_reads_the_pins() {
    if !tool("iverilog") {
        return;
    }
    key1_build(8_000, 45_000, sensor_pulse(2, 5_000), sensor_pulse(1, 10_000));
}

/// The same through window 0's θ sweep (240,000 ticks, about a minute under Icarus).
#[test]
#[ignore = "240,000 ticks under Icarus (about a minute); run with --ignored"]
fn icarus_key1_build_sends_the_first_window_then_reads_the_pins() {
    if !tool("iverilog") {
        return;
    }
    key1_build(
        205_000,
        240_000,
        sensor_pulse(2, 100_000),
        sensor_pulse(1, 210_000),
    );
}

/// A whole OOTX frame under Icarus, on the real pattern's OOTX frame and shape shrunk in time
/// (units of 40 ticks, 100 units a window: 4,000 ticks; one channel at 3.125 Mbaud, so the
/// link keeps up): 359 windows, 1.44 M ticks. The bytes are the model's for the shrunk
/// definition, and the flashes' data bits (read from their lengths in units) are a whole OOTX
/// frame with a good CRC and the pattern's info block. The decoder knows only the real timing:
/// the real pattern's whole frame runs under Verilator (below).
#[test]
#[ignore = "1.44 M ticks under Icarus (136 s here); run with --ignored"]
fn icarus_always_build_sends_a_whole_ootx_frame_of_the_pattern_shrunk_in_time() {
    if !tool("iverilog") {
        return;
    }
    let shrunk = lighthouse_lh1::selftest::SelfTestPattern {
        unit_ticks: 40,
        window_units: 100,
        sweep_unit: [20, 60],
        ..SELF_TEST
    };
    let p = GatewareParams {
        self_test: SelfTestMode::Always,
        baud: 3_125_000,
        ..GatewareParams::with_sensors(1)
    };
    let bits = shrunk.ootx_bits();
    let w = shrunk.window_ticks();
    let until = (bits.len() as u64 + 1) * w;
    let v = lighthouse_gateware::verilog_with_pattern(&p, &shrunk).unwrap();
    let t = std::time::Instant::now();
    let bytes = icarus_on(&p, &v, &[], until, until);
    eprintln!("Icarus: {until} ticks in {:?}", t.elapsed());
    let want = pin_pulses(&shrunk, p.sensors, until);
    assert!(
        bytes == model_bytes(&without(&p), &want, until),
        "Icarus differs from the model"
    );
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(stats.bad_frames(), 0);
    let flashes: Vec<(u32, u16)> = frames
        .iter()
        .filter_map(|f| match f {
            Frame::Pulse(q) if q.width as u32 > shrunk.unit_ticks => Some((q.rise, q.width)),
            _ => None,
        })
        .collect();
    assert_eq!(flashes.len(), bits.len() + 1);
    assert_one_ootx_frame(&flashes, w, shrunk.unit_ticks, |width| {
        SyncCode::from_index((width as u32 / shrunk.unit_ticks - shrunk.sync_units) as u8)
    });
}

/// The flashes `(rise, width)`, one a window of `w` ticks from unit 1 (of `unit` ticks), carry
/// their windows' axes, and their data bits (each flash's code by `code_of` its width) are one
/// whole OOTX frame with a good CRC: the pattern's info block.
fn assert_one_ootx_frame(flashes: &[(u32, u16)], w: u64, unit: u32, code_of: impl Fn(u16) -> SyncCode) {
    let mut ootx = OotxDecoder::new();
    let mut got = Vec::new();
    for (n, &(rise, width)) in flashes.iter().enumerate() {
        assert_eq!(rise as u64, n as u64 * w + unit as u64);
        let code = code_of(width);
        assert_eq!(code.axis, Axis::from_bit(n % 2 == 1));
        if let Some(frame) = ootx.push(code.data) {
            got.push(frame.expect("the pattern's OOTX frame is whole and its CRC holds"));
        }
    }
    assert_eq!(got.len(), 1);
    let info = lighthouse_lh1::BaseStationInfo::from_payload(&got[0]).unwrap();
    assert_eq!(info, self_test_info());
    assert_eq!(info.id, SELF_TEST_ID);
}

/// Verilator's harness for the long run: KEY1 released, sensors dark, the UART line sampled
/// mid-bit; prints every byte as `tick value`.
const MAIN_CPP: &str = r#"
#include "Vlighthouse_capture.h"
#include <cstdio>
int main() {
    Vlighthouse_capture top;
    top.reset_n = 1; top.key1_n = 1; top.sensors = @IDLE@; top.clock = 0; top.eval();
    long t0 = 0; int busy = 0, val = 0;
    for (long k = -1; k <= @UNTIL@; ++k) {
        top.clock = 1; top.eval();
        if (k >= 0) {
            if (!busy) {
                if (!top.uart_tx) { busy = 1; t0 = k; val = 0; }
            } else {
                long off = k - t0;
                if (off >= @HALF@ && (off - @HALF@) % @DIV@ == 0) {
                    long bitn = (off - @HALF@) / @DIV@;
                    if (bitn >= 1 && bitn <= 8 && top.uart_tx) val |= 1 << (bitn - 1);
                    if (bitn == 9) { printf("%ld %d\n", t0, val); busy = 0; }
                }
            }
        }
        top.clock = 0; top.eval();
    }
    return 0;
}
"#;

/// Runs the build's Verilog under Verilator with KEY1 released and the sensors dark; returns
/// the bytes finished by `until`.
fn verilator(p: &GatewareParams, until: u64) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let dir: &Path = dir.path();
    std::fs::write(dir.join(format!("{PROJECT}.v")), verilog(p).unwrap()).unwrap();
    let idle = if p.active_high { 0 } else { (1u64 << p.sensors) - 1 };
    let main = MAIN_CPP
        .replace("@IDLE@", &format!("{idle:#x}"))
        .replace("@UNTIL@", &until.to_string())
        .replace("@HALF@", &(p.divisor() / 2).to_string())
        .replace("@DIV@", &p.divisor().to_string());
    std::fs::write(dir.join("main.cpp"), main).unwrap();
    let out = Command::new("verilator")
        .current_dir(dir)
        .args([
            "--cc",
            "--exe",
            "--build",
            "-O3",
            "-Wno-fatal",
            "-Wno-WIDTH",
            "-Wno-UNUSED",
        ])
        .args(["--top-module", PROJECT])
        .arg(format!("{PROJECT}.v"))
        .arg("main.cpp")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = Command::new(dir.join("obj_dir").join(format!("V{PROJECT}")))
        .output()
        .unwrap();
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            let f: Vec<u64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (f[0], f[1] as u8)
        })
        .filter(|(t, _)| t - 1 + p.byte_ticks() <= until)
        .map(|(_, b)| b)
        .collect()
}

/// The acceptance run: a whole OOTX frame of the always-on pattern, 359 windows (150 M ticks).
/// Icarus runs this design at 4,000–7,000 ticks/s (six to ten hours for the frame), so the run
/// is Verilator's; the default suite has Icarus on the first flash (above) and the whole frame
/// through the software model (host test `self_test`). The bytes are the model's, they decode
/// to one base station with the pattern's id, its OOTX frame's CRC holds, and every angle is
/// within one tick of the generated one.
#[test]
// 150 M ticks under Verilator: ~19 s with its build on an idle 2-core machine, in the default
// suite because it is the acceptance run (Icarus would take hours: see gateware/README.md).
fn verilator_always_build_sends_a_whole_ootx_frame_that_decodes_as_the_pattern() {
    if !tool("verilator") {
        return;
    }
    let p = GatewareParams {
        self_test: SelfTestMode::Always,
        ..GatewareParams::with_sensors(4)
    };
    let bits = SELF_TEST.ootx_bits();
    let w = SELF_TEST.window_ticks();
    let until = (bits.len() as u64 + 1) * w;
    let t = std::time::Instant::now();
    let bytes = verilator(&p, until);
    eprintln!("Verilator: {until} ticks in {:?} (build included)", t.elapsed());
    let want = pin_pulses(&SELF_TEST, p.sensors, until);
    assert!(
        bytes == model_bytes(&without(&p), &want, until),
        "Verilator differs from the model"
    );
    // The flashes' data bits, in order, are a whole OOTX frame with a good CRC.
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(stats.bad_frames(), 0);
    let mut flashes: Vec<(u32, u16)> = frames
        .iter()
        .filter_map(|f| match f {
            Frame::Pulse(q) if q.channel == 0 && q.width > 2_000 => Some((q.rise, q.width)),
            _ => None,
        })
        .collect();
    flashes.sort_unstable();
    assert_eq!(flashes.len(), bits.len() + 1);
    assert_one_ootx_frame(&flashes, w, SELF_TEST.unit_ticks, |width| {
        SyncCode::nearest(width as f64 / 50e6).0
    });
    // The decoder recognises it: one station with the pattern's id, every angle within a tick.
    let decoded = lighthouse_decode::decode_recording(&bytes);
    let verdict = lighthouse_decode::self_test::check(&decoded).expect("recognised as the pattern");
    eprintln!(
        "{} (largest angle error {:.2} µrad, {} hits)",
        verdict.line(),
        verdict.max_angle_error * 1e6,
        verdict.hits_checked
    );
    assert!(verdict.ok(), "{}", verdict.line());
    assert_eq!(verdict.channels, 4);
    // One axis a window, the first and the last window not judged.
    assert_eq!(verdict.hits_checked, 4 * (bits.len() + 1 - 2));
    assert!(verdict.max_angle_error <= std::f64::consts::PI / w as f64);
}

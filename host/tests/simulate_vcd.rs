//! `lighthouse simulate --gateware --vcd`: one waveform per recording that GTKWave loads, with
//! the named signals, whose UART line alone decodes to exactly the bytes of its recording.

use std::path::Path;
use std::process::Command;

use lighthouse_gateware::traced_names;
use lighthouse_sim::Scene;

// The gateware tests' tool check, VCD reader and GTKWave driver, shared rather than copied.
#[path = "../../gateware/tests/common/mod.rs"]
mod gateware_common;
use gateware_common::vcd_read::{gtkwave_facts, uart_bytes, Waves};

fn lighthouse(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .output()
        .unwrap()
}

fn paper() -> Scene {
    let (_, text) = Scene::shipped().into_iter().find(|(n, _)| *n == "paper").unwrap();
    Scene::from_toml_str(text).unwrap()
}

#[test]
fn gateware_waveforms_decode_to_their_recordings_and_load_in_gtkwave() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec");
    let vcd = dir.path().join("waves.vcd");
    // 50 ms: ten milliseconds hold no LH1 window yet (the first flash comes 1 ms after reset
    // and a window needs 8.3 ms plus the link's tail), so the line would carry STATUS alone.
    let t = std::time::Instant::now();
    let o = lighthouse(&[
        "simulate",
        "--scene",
        "paper",
        "--gateware",
        "--duration",
        "0.05",
        "--vcd",
        vcd.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("simulate --gateware --vcd, 4 × 50 ms: {:.2?}", t.elapsed());
    let p = paper().gateware_params();
    let mut pulses = 0;
    for leg in ["l1", "l2", "l3", "l4"] {
        let waves = dir.path().join(format!("waves-swivel-{leg}.vcd"));
        assert!(stdout.contains(&waves.display().to_string()), "{stdout}");
        let w = Waves::read(&waves);
        for n in traced_names(p.sensors) {
            assert!(w.changes.contains_key(&n), "{n} missing from {}", waves.display());
        }
        // Whole nanoseconds: 50 MHz, 20 units per clock period.
        assert_eq!(w.units_per_second, 1_000_000_000);
        let period = w.units_per_second / p.clock_hz as u64;
        let bytes = std::fs::read(out.join(format!("swivel-{leg}.lhs"))).unwrap();
        let from_line = uart_bytes(&w.bit("top.uart_tx"), p.divisor() as u64 * period, w.end);
        assert_eq!(from_line.len(), bytes.len(), "swivel-{leg}");
        assert!(
            from_line == bytes,
            "swivel-{leg}: the waveform's UART line is not the recording"
        );
        // What the recording's pulses come from shows in the waveform too.
        let (frames, stats) = lighthouse_wire::decode_all(&bytes);
        assert_eq!(stats.bad_frames(), 0);
        let n = frames
            .iter()
            .filter(|f| matches!(f, lighthouse_wire::Frame::Pulse(_)))
            .count();
        let captured: usize = (0..p.sensors)
            .map(|c| {
                w.bit(&format!("top.channel_{c}.grant"))
                    .iter()
                    .filter(|&&(_, v)| v)
                    .count()
            })
            .sum();
        // Every granted pulse is sent: the FIFO refused none (nothing was dropped).
        assert_eq!(
            w.changes["top.drops.dropped"].len(),
            1,
            "swivel-{leg} dropped pulses"
        );
        assert_eq!(captured, n, "swivel-{leg}: grants against pulses sent");
        pulses += n;
    }
    assert!(pulses > 100, "only {pulses} pulses in 200 ms of recordings");
    if gateware_common::tool("gtkwave") && gateware_common::tool("xvfb-run") {
        let path = dir.path().join("waves-swivel-l1.vcd");
        let facts = gtkwave_facts(&path);
        for n in traced_names(p.sensors) {
            assert!(facts.names.contains(&n), "GTKWave does not list {n}");
        }
        assert_eq!(facts.uart_tx, Waves::read(&path).bit("top.uart_tx"));
    }
}

#[test]
fn vcd_needs_the_gateware_and_a_writable_path() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec");
    let refuse = |args: &[&str], why: &str| {
        let o = lighthouse(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("error: ") && err.contains(why), "{err}");
    };
    let o = out.to_str().unwrap();
    refuse(
        &[
            "simulate",
            "--scene",
            "paper",
            "--duration",
            "0.01",
            "--vcd",
            "w.vcd",
            "--out",
            o,
        ],
        "--gateware",
    );
    let missing = Path::new("/nonexistent-dir/w.vcd");
    refuse(
        &[
            "simulate",
            "--scene",
            "paper",
            "--gateware",
            "--duration",
            "0.01",
            "--vcd",
            missing.to_str().unwrap(),
            "--out",
            o,
        ],
        "/nonexistent-dir/w-swivel-l1.vcd",
    );
}

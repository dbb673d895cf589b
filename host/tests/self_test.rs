//! `lighthouse decode` on recordings of the gateware's self-test pattern: the bytes a
//! `--self-test` build sends, as the gateware's software model gives them for the pattern's
//! definition (the Verilog gives the same bytes: `gateware/tests/self_test.rs`), over a whole
//! OOTX frame. The pattern as generated is reported OK; a channel whose sweep is a few ticks
//! late, or a lossy link, is reported as a FAIL that names what differs.

use std::path::Path;
use std::process::Command;

use lighthouse_gateware::blocks::self_test::pin_pulses;
use lighthouse_gateware::{model_bytes, GatewareParams, PinPulse, SelfTestMode};
use lighthouse_lh1::selftest::{SELF_TEST, SELF_TEST_ID};
use lighthouse_wire::{decode_all, Frame};

/// A build of `sensors` channels (the generator itself is not modelled: its light is given as
/// pin pulses) and a span that holds a whole OOTX frame whatever the phase: 380 windows.
fn pattern(sensors: usize) -> (GatewareParams, Vec<PinPulse>, u64) {
    let p = GatewareParams {
        self_test: SelfTestMode::Off,
        ..GatewareParams::with_sensors(sensors)
    };
    let until = 380 * SELF_TEST.window_ticks();
    (p.clone(), pin_pulses(&SELF_TEST, sensors, until), until)
}

/// `lighthouse <args> selftest.lhs` on `bytes`: its exit code and standard output.
fn run(dir: &Path, args: &[&str], bytes: &[u8]) -> (Option<i32>, String) {
    let f = dir.join("selftest.lhs");
    std::fs::write(&f, bytes).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .arg(&f)
        .output()
        .unwrap();
    (o.status.code(), String::from_utf8(o.stdout).unwrap())
}

fn decode(dir: &Path, bytes: &[u8]) -> String {
    let (code, out) = run(dir, &["decode"], bytes);
    assert_eq!(code, Some(0), "{out}");
    out
}

fn self_test_line(out: &str) -> Vec<&str> {
    out.lines()
        .filter(|l| l.starts_with("self-test pattern:"))
        .collect()
}

#[test]
fn the_pattern_as_generated_is_ok() {
    let (p, pulses, until) = pattern(8);
    let bytes = model_bytes(&p, &pulses, until);
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(stats.bad_frames(), 0);
    let sent = frames.iter().filter(|f| matches!(f, Frame::Pulse(_))).count();
    assert_eq!(sent, pulses.len(), "the model lost pulses");
    let dir = tempfile::tempdir().unwrap();
    let out = decode(dir.path(), &bytes);
    assert_eq!(
        self_test_line(&out),
        [format!("self-test pattern: OK, {sent} pulses, 0 bad frames, angles as generated").as_str()],
        "{out}"
    );
    assert!(
        out.contains(&format!("(0x{SELF_TEST_ID:08X}), firmware 1;")),
        "{out}"
    );
}

/// The bring-up check reads the same verdict: OK with no fault (exit 0), and a FAIL is a fault
/// (exit 1) that names what differs.
#[test]
fn check_gives_the_verdict_too() {
    let (p, pulses, until) = pattern(4);
    let dir = tempfile::tempdir().unwrap();
    let (code, out) = run(dir.path(), &["check", "--file"], &model_bytes(&p, &pulses, until));
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains("self-test pattern: OK, ") && out.contains(&format!("id 0x{SELF_TEST_ID:08X}")),
        "{out}"
    );
    assert!(out.lines().any(|l| l == "no faults"), "{out}");
    let (code, out) = run(
        dir.path(),
        &["check", "--file"],
        &model_bytes(&p, &late_channel_3(pulses), until),
    );
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("fault: self-test pattern: FAIL, channel 3 θ angle off by")),
        "{out}"
    );
}

/// The pattern with channel 3's θ sweep pulses 3 ticks late: 2 × 1.5 ticks beyond the one-tick
/// tolerance.
fn late_channel_3(mut pulses: Vec<PinPulse>) -> Vec<PinPulse> {
    let w = SELF_TEST.window_ticks();
    let unit = SELF_TEST.unit_ticks as u64;
    for q in pulses.iter_mut() {
        let n = q.start / w;
        if q.channel == 3 && n.is_multiple_of(2) && q.end - q.start == unit {
            q.start += 3;
            q.end += 3;
        }
    }
    pulses
}

#[test]
fn a_late_channel_and_a_lossy_link_fail_with_what_differs() {
    let (p, pulses, until) = pattern(4);
    let pulses = late_channel_3(pulses);
    let mut bytes = model_bytes(&p, &pulses, until);
    let dir = tempfile::tempdir().unwrap();
    let out = decode(dir.path(), &bytes);
    let line = self_test_line(&out);
    assert_eq!(line.len(), 1, "{out}");
    assert!(
        line[0].starts_with("self-test pattern: FAIL, channel 3 θ angle off by +22.6 µrad (+3.0 ticks)"),
        "{out}"
    );
    assert!(!line[0].contains("channel 2") && !line[0].contains("φ"), "{out}");
    // A corrupted byte in the middle: a bad frame, and the FAIL says so.
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    let out = decode(dir.path(), &bytes);
    let line = self_test_line(&out);
    assert!(
        line.len() == 1
            && line[0].starts_with("self-test pattern: FAIL, ")
            && line[0].contains(" bad frames"),
        "{out}"
    );
}

//! The harness's waveforms (VCD): exact across the quiet-time jumps, the listed signals under
//! readable names, a time axis in nanoseconds of the 50 MHz clock, a UART line that decodes to
//! the run's own bytes, and a file GTKWave loads.

use std::path::Path;

use lighthouse_gateware::{
    simulate_top, traced_names, try_simulate_top_traced, try_simulate_top_traced_stepped, GatewareParams,
    PinPulse, TraceError,
};

mod common;
use common::vcd_read::{gtkwave_facts, uart_bytes, Waves};
use common::{assert_bytes_eq, tool};

fn pulse(channel: u8, start: u64, end: u64) -> PinPulse {
    PinPulse { channel, start, end }
}

/// A sync flash, a glitch, staggered pulses, a bridged dropout, a stuck input across two
/// epochs and an overflow burst into a 16-deep FIFO: every block has something to do, with
/// quiet stretches between for the jumps.
fn busy_stimulus() -> (GatewareParams, Vec<PinPulse>, u64) {
    let p = GatewareParams {
        baud: 2_500_000,
        fifo_depth_log2: 4,
        ..GatewareParams::with_sensors(4)
    };
    let mut s: Vec<PinPulse> = (0..4).map(|c| pulse(c, 200, 2_200)).collect();
    s.extend([
        pulse(0, 3_000, 3_002),
        pulse(1, 3_100, 3_400),
        pulse(2, 3_150, 3_500),
        pulse(3, 3_120, 3_350),
        pulse(3, 3_352, 3_360),
        pulse(0, 4_000, 140_000),
    ]);
    for n in 0..10u64 {
        for c in 1..4u8 {
            s.push(pulse(c, 142_000 + 20 * n, 142_010 + 20 * n));
        }
    }
    (p, s, 200_000)
}

fn traced(p: &GatewareParams, s: &[PinPulse], until: u64, stepped: bool) -> (Vec<u8>, Vec<u8>) {
    let mut vcd = Vec::new();
    let bytes = if stepped {
        try_simulate_top_traced_stepped(p, s, until, &mut vcd)
    } else {
        try_simulate_top_traced(p, s, until, &mut vcd)
    }
    .unwrap();
    (bytes, vcd)
}

fn write_temp(name: &str, data: &[u8]) -> std::path::PathBuf {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::write(&path, data).unwrap();
    path
}

#[test]
fn traced_run_jumps_over_quiet_time_and_writes_what_stepping_every_tick_writes() {
    let (p, s, until) = busy_stimulus();
    let t = std::time::Instant::now();
    let (bytes, vcd) = traced(&p, &s, until, false);
    let jumping = t.elapsed();
    let t = std::time::Instant::now();
    let (stepped_bytes, stepped_vcd) = traced(&p, &s, until, true);
    write_temp("busy.vcd", &vcd);
    let stepping = t.elapsed();
    let t = std::time::Instant::now();
    let untraced = simulate_top(&p, &s, until);
    eprintln!(
        "{until} ticks: untraced {:.2?}; traced {jumping:.2?} jumping, {stepping:.2?} stepping \
         every tick; {} bytes of VCD",
        t.elapsed(),
        vcd.len()
    );
    assert!(bytes == untraced, "tracing changed the bytes");
    assert!(stepped_bytes == bytes);
    if stepped_vcd != vcd {
        write_temp("busy-stepped.vcd", &stepped_vcd);
    }
    assert!(
        stepped_vcd == vcd,
        "the jumping run's waveform differs from the stepped one's"
    );
    // The stuck input saturates (two epochs pass while it is lit) and the burst overflows:
    // both show in the waveform.
    let w = Waves::read(&write_temp("busy.vcd", &vcd));
    assert!(w.bit("top.fifo.rejected").iter().any(|&(_, v)| v));
    assert!(w.changes["top.drops.dropped"].len() > 1);
}

#[test]
fn waveform_has_the_named_signals_true_times_and_the_uart_bytes() {
    let (p, s, until) = busy_stimulus();
    let (bytes, vcd) = traced(&p, &s, until, false);
    let w = Waves::read(&write_temp("named.vcd", &vcd));
    let names = traced_names(p.sensors);
    for n in &names {
        assert!(w.changes.contains_key(n), "{n} missing from the VCD");
    }
    for n in [
        "top.uart_tx",
        "top.fifo.fill_level",
        "top.framer.state",
        "top.channel_3.light",
    ] {
        assert!(names.iter().any(|m| m == n), "{n} not traced");
    }
    // 50 MHz in whole nanoseconds: a period is 20 units.
    assert_eq!(w.units_per_second, 1_000_000_000);
    let period = w.units_per_second / p.clock_hz as u64;
    // Pin k of an active-low build falls half a period before the edge that samples it, the
    // edge of tick `start` at (start + 1) periods.
    let pin1 = w.bit("top.channel_1.pin");
    let fall = pin1.iter().find(|&&(t, v)| !v && t > 3_000 * period).unwrap().0;
    assert_eq!(fall, (3_100 + 1) * period - period / 2);
    // The filter (G = 3) passes the light three samples after the synchroniser's two flops.
    let light1 = w.bit("top.channel_1.light");
    let rise = light1.iter().find(|&&(t, v)| v && t > 3_000 * period).unwrap().0;
    assert_eq!(rise / period - 1, 3_100 + 1 + p.glitch_ticks as u64);
    // The framer's states are its enum's names.
    let states: std::collections::BTreeSet<&str> = w.changes["top.framer.state"]
        .iter()
        .map(|(_, v)| v.as_str())
        .collect();
    assert!(states.contains("Idle") && states.contains("Emit"), "{states:?}");
    // The line alone, sampled at the gateware's baud, gives the run's bytes exactly.
    let bit = p.divisor() as u64 * period;
    assert_eq!(w.end, (until + 2) * period);
    let from_line = uart_bytes(&w.bit("top.uart_tx"), bit, w.end);
    assert_eq!(from_line.len(), bytes.len());
    assert!(from_line == bytes, "the VCD's UART line decodes to other bytes");
}

#[test]
fn a_write_error_is_reported_not_a_panic() {
    struct Full;
    impl std::io::Write for Full {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk full"))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let p = GatewareParams::with_sensors(2);
    let e = try_simulate_top_traced(&p, &[pulse(0, 100, 400)], 5_000, &mut Full).unwrap_err();
    assert!(matches!(e, TraceError::Io(_)), "{e}");
    let bad = GatewareParams {
        sensors: 0,
        ..GatewareParams::with_sensors(2)
    };
    let e = try_simulate_top_traced(&bad, &[], 5_000, &mut Vec::new()).unwrap_err();
    assert!(matches!(e, TraceError::Params(_)), "{e}");
}

/// A comparison that fails leaves the run's waveform where its message says, and that file
/// holds the run (its UART line gives the right bytes).
#[test]
fn a_byte_mismatch_leaves_the_waveform_and_says_where() {
    let p = GatewareParams {
        baud: 2_500_000,
        ..GatewareParams::with_sensors(2)
    };
    let s = [pulse(0, 100, 400), pulse(1, 150, 420)];
    let until = 6_000;
    let right = simulate_top(&p, &s, until);
    let mut wrong = right.clone();
    wrong[3] ^= 1;
    assert_bytes_eq("same", &right, &right, &p, &s, until);
    let failed = std::panic::catch_unwind(|| {
        assert_bytes_eq("demo", &wrong, &right, &p, &s, until);
    })
    .unwrap_err();
    let message = failed.downcast_ref::<String>().unwrap();
    assert!(message.contains("first difference at byte 3"), "{message}");
    let path = message
        .split("waveform of the rust-hdl run: ")
        .nth(1)
        .and_then(|rest| rest.split(" (").next())
        .unwrap();
    let w = Waves::read(Path::new(path));
    let bit = p.divisor() as u64 * (w.units_per_second / p.clock_hz as u64);
    assert_eq!(uart_bytes(&w.bit("top.uart_tx"), bit, w.end), right);
}

/// GTKWave (headless, under a virtual X server) loads the file, lists every traced signal and
/// sees the same UART line as the test's own reader.
#[test]
fn gtkwave_loads_the_waveform() {
    if !tool("gtkwave") || !tool("xvfb-run") {
        return;
    }
    let (p, s, until) = busy_stimulus();
    let (_, vcd) = traced(&p, &s, until, false);
    let path = write_temp("gtkwave.vcd", &vcd);
    let listed = gtkwave_facts(&path);
    for n in traced_names(p.sensors) {
        assert!(
            listed.names.contains(&n),
            "GTKWave does not list {n}: {:?}",
            listed.names
        );
    }
    let ours: Vec<(u64, bool)> = Waves::read(&path).bit("top.uart_tx");
    assert!(ours.len() > 100);
    assert_eq!(listed.uart_tx, ours, "GTKWave reads another uart_tx");
}

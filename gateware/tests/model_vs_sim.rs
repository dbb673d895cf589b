//! `model_bytes` must equal `simulate_top` byte for byte, and both must decode to the
//! expected pulses.

use lighthouse_gateware::{model_bytes, simulate_top, GatewareParams, PinPulse};
use lighthouse_wire::{decode_all, Frame};

mod common;

fn pulse(channel: u8, start: u64, end: u64) -> PinPulse {
    PinPulse { channel, start, end }
}

fn check(p: &GatewareParams, pulses: &[PinPulse], until: u64) -> Vec<Frame> {
    let sim = simulate_top(p, pulses, until);
    let model = model_bytes(p, pulses, until);
    common::assert_bytes_eq("model vs rust-hdl", &model, &sim, p, pulses, until);
    let (frames, stats) = decode_all(&sim);
    assert_eq!(stats.bad_frames(), 0, "{stats:?}");
    frames
}

fn pulses_of(frames: &[Frame]) -> Vec<(u8, u32, u16)> {
    frames
        .iter()
        .filter_map(|f| match f {
            Frame::Pulse(p) => Some((p.channel, p.rise, p.width)),
            _ => None,
        })
        .collect()
}

#[test]
fn sync_flash_on_all_channels_leaves_in_channel_order() {
    let p = GatewareParams::with_sensors(8);
    let flash: Vec<_> = (0..8).map(|c| pulse(c, 1000, 1000 + 3000)).collect();
    let f = check(&p, &flash, 120_000);
    let got = pulses_of(&f);
    let want: Vec<_> = (0..8).map(|c| (c, 1001, 3000)).collect();
    assert_eq!(got, want);
}

#[test]
fn staggered_glitches_and_a_stuck_input() {
    let p = GatewareParams::with_sensors(4);
    let mut s = vec![
        pulse(0, 500, 502), // glitch: 2 ticks, filtered
        pulse(1, 600, 603), // exactly G: kept
        pulse(2, 700, 900), // staggered
        pulse(3, 650, 910),
        pulse(2, 905, 906), // 5-tick gap then 1 tick: bridged into the previous pulse? no: gap 5 >= 3
        pulse(0, 1000, 81_000), // stuck: saturates
        pulse(1, 2000, 2100),
        pulse(1, 2101, 2200), // 1-tick dropout: bridged
    ];
    s.sort_by_key(|p| p.start);
    let f = check(&p, &s, 200_000);
    let got = pulses_of(&f);
    assert!(got.contains(&(1, 601, 3)), "{got:?}");
    assert!(got.contains(&(2, 701, 200)), "{got:?}");
    assert!(got.contains(&(3, 651, 260)), "{got:?}");
    assert!(got.contains(&(0, 1001, 0xFFFF)), "{got:?}");
    assert!(got.contains(&(1, 2001, 200)), "{got:?}");
    assert!(!got.iter().any(|&(c, r, _)| c == 0 && r == 501), "{got:?}");
    assert!(!got.iter().any(|&(c, _, w)| c == 2 && w == 1), "{got:?}");
}

#[test]
fn overflow_burst_counts_drops() {
    let mut p = GatewareParams::with_sensors(4);
    p.fifo_depth_log2 = 4;
    // 4 channels × 12 pulses of 10 ticks every 20 ticks: 48 pulses, FIFO 16, 1 frame per 11 µs.
    let mut s = Vec::new();
    for n in 0..12u64 {
        for c in 0..4u8 {
            s.push(pulse(c, 100 + 20 * n, 110 + 20 * n));
        }
    }
    let f = check(&p, &s, 700_000);
    let got = pulses_of(&f);
    assert!(got.len() < 48 && got.len() >= 16, "{}", got.len());
    let dropped = f
        .iter()
        .filter_map(|f| match f {
            Frame::Status(s) => Some(s.dropped),
            _ => None,
        })
        .next_back();
    // No rollover STATUS in this short run: the drop count is checked by the long test.
    assert_eq!(dropped, Some(0));
}

/// Tiny deterministic generator (no dependency needed for test stimuli).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self, n: u64) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) % n
    }
}

/// LH1-like traffic: every 8.333 ms window a sync flash on all sensors (62–135 µs, ends a few
/// ticks apart), then one sweep hit per sensor (~1–10 µs) somewhere in the window.
fn lh1_like(sensors: u8, windows: u64, seed: u64) -> Vec<PinPulse> {
    let mut r = Lcg(seed);
    let mut v = Vec::new();
    for w in 0..windows {
        let t0 = 1_000 + w * 416_667;
        let len = 3_100 + r.next(3_700);
        for c in 0..sensors {
            let s = t0 + r.next(4);
            v.push(pulse(c, s, s + len + r.next(4)));
        }
        for c in 0..sensors {
            let s = t0 + 20_000 + r.next(380_000);
            v.push(pulse(c, s, s + 50 + r.next(450)));
        }
    }
    v.sort_by_key(|p| p.start);
    v
}

#[test]
fn fifty_ms_of_lh1_like_traffic() {
    let p = GatewareParams::with_sensors(8);
    let s = lh1_like(8, 6, 7);
    let t = std::time::Instant::now();
    let f = check(&p, &s, 2_500_000);
    eprintln!("2.5 M ticks, 8 sensors: {:?} (simulate_top + model)", t.elapsed());
    let got = pulses_of(&f);
    // Every pulse that ended early enough to be sent is there, with its exact stamp.
    for q in s.iter().filter(|q| q.end < 2_000_000) {
        let want = (q.channel, (q.start + 1) as u32, (q.end - q.start) as u16);
        assert!(got.contains(&want), "missing {want:?}");
    }
}

#[test]
fn status_rollover_carries_the_drop_count() {
    let mut p = GatewareParams::with_sensors(4);
    p.fifo_depth_log2 = 4;
    let mut s = Vec::new();
    for n in 0..12u64 {
        for c in 0..4u8 {
            s.push(pulse(c, 100 + 20 * n, 110 + 20 * n));
        }
    }
    // Activity right around the rollover at 2^23.
    let r = 1u64 << 23;
    s.push(pulse(1, r - 40, r + 200));
    s.push(pulse(2, r + 5, r + 60));
    let f = check(&p, &s, r + 40_000);
    let statuses: Vec<_> = f
        .iter()
        .filter_map(|f| match f {
            Frame::Status(s) => Some((s.now, s.dropped)),
            _ => None,
        })
        .collect();
    assert_eq!(statuses.len(), 2, "{statuses:?}");
    assert_eq!(statuses[0], (0, 0));
    assert_eq!(statuses[1].0, r as u32);
    let sent = pulses_of(&f).iter().filter(|p| p.1 < 1_000).count() as u32;
    assert_eq!(statuses[1].1, 48 - sent, "dropped = pulses not sent");
    assert!(pulses_of(&f).contains(&(1, (r - 39) as u32, 240)));
    assert!(pulses_of(&f).contains(&(2, (r + 6) as u32, 55)));
}

#[test]
#[ignore = "long: two STATUS periods of dense traffic on 16 sensors"]
fn long_run_two_rollovers() {
    let p = GatewareParams::with_sensors(16);
    let s = lh1_like(16, 45, 11);
    let f = check(&p, &s, 2 * (1 << 23) + 50_000);
    let n = f.iter().filter(|f| matches!(f, Frame::Status(_))).count();
    assert_eq!(n, 3);
}

#[test]
fn model_handles_ten_minutes_of_traffic_fast() {
    let p = GatewareParams::with_sensors(8);
    // 3e10 ticks (600 s) of LH1-like traffic: about 1.15 million pulses.
    let windows = 30_000_000_000u64 / 416_667;
    let s = lh1_like(8, windows, 3);
    let t = std::time::Instant::now();
    let bytes = lighthouse_gateware::model_bytes(&p, &s, 30_000_000_000);
    let dt = t.elapsed();
    eprintln!(
        "model: {} pulses, 3e10 ticks, {} bytes in {dt:?}",
        s.len(),
        bytes.len()
    );
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(stats.bad_frames(), 0);
    let pulses = frames.iter().filter(|f| matches!(f, Frame::Pulse(_))).count();
    assert!(
        pulses + 16 >= s.len() && pulses <= s.len(),
        "{pulses} of {}",
        s.len()
    );
    let statuses: Vec<u32> = frames
        .iter()
        .filter_map(|f| match f {
            Frame::Status(s) => Some(s.dropped),
            _ => None,
        })
        .collect();
    assert_eq!(statuses.len() as u64, 30_000_000_000 / (1 << 23) + 1);
    assert!(statuses.iter().all(|&d| d == 0));
    assert!(dt.as_secs_f64() < 5.0, "model too slow: {dt:?}");
}

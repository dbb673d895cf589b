//! The gateware under stress (issue 6, point 4), in the rust-hdl simulation of the real top
//! level, checked against the stimulus by decoding the UART stream with `lighthouse_wire`.

use std::collections::HashSet;

use lighthouse_gateware::{model_bytes, simulate_top, try_simulate_top_with_reset, GatewareParams, PinPulse};
use lighthouse_wire::{decode_all, DecodeStats, Frame, PulseFrame, StatusFrame};

fn pulse(channel: u8, start: u64, end: u64) -> PinPulse {
    PinPulse { channel, start, end }
}

/// What the host should see for a pulse on the pin (ticks from reset).
fn reported(p: &PinPulse) -> (u8, u32, u16) {
    (
        p.channel,
        (p.start + 1) as u32,
        (p.end - p.start).min(0xFFFF) as u16,
    )
}

fn split(frames: &[Frame]) -> (Vec<(u8, u32, u16)>, Vec<StatusFrame>) {
    let mut pulses = Vec::new();
    let mut statuses = Vec::new();
    for f in frames {
        match f {
            Frame::Pulse(PulseFrame { channel, rise, width }) => pulses.push((*channel, *rise, *width)),
            Frame::Status(s) => statuses.push(*s),
        }
    }
    (pulses, statuses)
}

fn decode(bytes: &[u8]) -> (Vec<(u8, u32, u16)>, Vec<StatusFrame>, DecodeStats) {
    let (frames, stats) = decode_all(bytes);
    let (p, s) = split(&frames);
    (p, s, stats)
}

/// 2.5 Mbaud (divisor 20) keeps the runs short without changing what is tested.
fn fast(sensors: usize) -> GatewareParams {
    GatewareParams {
        baud: 2_500_000,
        ..GatewareParams::with_sensors(sensors)
    }
}

#[test]
fn sync_flash_on_32_channels_loses_nothing_and_leaves_in_channel_order() {
    let p = fast(32);
    // Two flashes: one ending in the same tick on every channel, one with ends ±3 ticks apart.
    let mut s: Vec<PinPulse> = (0..32).map(|c| pulse(c, 1_000, 4_000)).collect();
    s.extend((0..32).map(|c| pulse(c, 100_000 + (c as u64 * 7) % 5, 103_000 + (c as u64 * 5) % 7)));
    let until = 250_000;
    let bytes = simulate_top(&p, &s, until);
    assert!(bytes == model_bytes(&p, &s, until), "model and rust-hdl differ");
    let (got, statuses, stats) = decode(&bytes);
    assert_eq!(stats.bad_frames(), 0, "{stats:?}");
    assert_eq!(statuses.len(), 1);
    assert_eq!(statuses[0].dropped, 0);
    // The first flash leaves in channel order with exact stamps.
    let first: Vec<_> = s[..32].iter().map(reported).collect();
    assert_eq!(&got[..32], &first[..]);
    // Every pulse of the second flash is there, exactly once.
    let second: HashSet<_> = s[32..].iter().map(reported).collect();
    assert_eq!(got[32..].iter().copied().collect::<HashSet<_>>(), second);
    assert_eq!(got.len(), 64);
}

#[test]
fn sustained_overload_drops_whole_pulses_and_counts_each() {
    let p = GatewareParams {
        fifo_depth_log2: 4,
        ..fast(4)
    };
    // 4 channels × a 20-tick pulse every 100 ticks for 60,000 ticks: 2,400 pulses, about 90
    // times what the 2.5 Mbaud link carries (one 11-byte frame per 2,200 ticks).
    let mut s = Vec::new();
    for n in 0..600u64 {
        for c in 0..4u8 {
            let t = 1_000 + 100 * n + 7 * c as u64;
            s.push(pulse(c, t, t + 20));
        }
    }
    // Past the STATUS at the 2^23 rollover, which carries the drop count.
    let until = (1 << 23) + 20_000;
    let bytes = simulate_top(&p, &s, until);
    assert!(bytes == model_bytes(&p, &s, until), "model and rust-hdl differ");
    let (got, statuses, stats) = decode(&bytes);
    assert_eq!(stats.bad_frames(), 0, "the stream stays decodable: {stats:?}");
    assert_eq!(statuses.len(), 2);
    assert_eq!(statuses[1].now, 1 << 23);
    // Whole pulses only: each one sent is one of the stimulus' pulses, exactly as it was,
    // none twice, and each channel's in time order.
    let sent: HashSet<_> = s.iter().map(reported).collect();
    assert!(
        got.iter().all(|q| sent.contains(q)),
        "a pulse that was not in the stimulus"
    );
    assert_eq!(got.iter().copied().collect::<HashSet<_>>().len(), got.len());
    for c in 0..4 {
        let rises: Vec<u32> = got.iter().filter(|q| q.0 == c).map(|q| q.1).collect();
        assert!(rises.windows(2).all(|w| w[0] < w[1]), "channel {c} out of order");
    }
    // Every pulse is accounted for: out + dropped = in.
    let dropped = statuses[1].dropped as usize;
    assert!(
        got.len() > 16 && dropped > 2_000,
        "{} out, {dropped} dropped",
        got.len()
    );
    assert_eq!(got.len() + dropped, s.len());
}

#[test]
fn stuck_inputs_give_one_saturated_pulse_or_none_and_recover() {
    for active_high in [false, true] {
        let p = GatewareParams {
            active_high,
            ..fast(4)
        };
        // Channel 1 stuck at light for 300,000 ticks (more than 2^18), channel 2 stuck at dark
        // (no light at all), channel 0 pulsing throughout; then both stuck channels see a
        // normal pulse.
        let mut s = vec![pulse(1, 1_000, 301_000)];
        s.extend((0..15u64).map(|n| pulse(0, 5_000 + 20_000 * n, 5_000 + 20_000 * n + 300)));
        s.push(pulse(1, 310_000, 310_500));
        s.push(pulse(2, 312_000, 312_250));
        s.sort_by_key(|q| q.start);
        let until = 340_000;
        let bytes = simulate_top(&p, &s, until);
        assert!(bytes == model_bytes(&p, &s, until), "model and rust-hdl differ");
        let (got, statuses, stats) = decode(&bytes);
        assert_eq!(stats.bad_frames(), 0);
        assert_eq!(statuses.iter().map(|s| s.dropped).max(), Some(0));
        let on = |c: u8| got.iter().filter(|q| q.0 == c).copied().collect::<Vec<_>>();
        assert_eq!(
            on(1),
            vec![(1, 1_001, 0xFFFF), (1, 310_001, 500)],
            "active_high {active_high}"
        );
        assert_eq!(on(2), vec![(2, 312_001, 250)]);
        assert_eq!(on(0).len(), 15);
    }
}

#[test]
fn reset_mid_frame_recovers_with_a_status_first() {
    let p = fast(4);
    // A flash keeps the UART busy for ~9,000 ticks from tick ~3,000; reset_n is pressed in the
    // middle of it for 600 ticks (three byte times), and pulses follow after the reset.
    let flash: Vec<PinPulse> = (0..4).map(|c| pulse(c, 1_000, 3_000)).collect();
    let reset = 7_100..7_700;
    let after = [pulse(2, 9_000, 9_300), pulse(0, 9_100, 9_150)];
    // The reset does cut a frame: the bytes finished by then do not end with a delimiter.
    let before = simulate_top(&p, &flash, reset.start);
    assert_ne!(before.last(), Some(&0), "the reset must fall inside a frame");
    let mut s = flash.clone();
    s.extend(after);
    let until = 30_000;
    let bytes = try_simulate_top_with_reset(&p, &s, reset.clone(), until).unwrap();
    let (frames, stats) = decode_all(&bytes);
    // At most the one frame the reset cut is bad.
    assert_eq!(stats.bad_frames(), 1, "{stats:?}");
    let (got, statuses) = split(&frames);
    // Before the reset: the STATUS of power-up and the flash pulses that were complete.
    assert_eq!(statuses.len(), 2);
    assert!(matches!(frames[0], Frame::Status(s) if s.now == 0));
    let whole = decode(&before).0;
    assert!(!whole.is_empty() && whole.len() < 4);
    assert_eq!(&got[..whole.len()], &whole[..]);
    // After it: a STATUS first (counter restarted, nothing dropped), then the new pulses with
    // stamps from the restarted counter (0 in cycle reset.end + 1).
    let restart = frames
        .iter()
        .rposition(|f| matches!(f, Frame::Status(_)))
        .unwrap();
    assert!(matches!(frames[restart], Frame::Status(s) if s.now == 0 && s.dropped == 0));
    let zero = reset.end + 1;
    let want: Vec<_> = after
        .iter()
        .map(|q| (q.channel, (q.start - zero + 1) as u32, (q.end - q.start) as u16))
        .collect();
    let (later, _) = split(&frames[restart + 1..]);
    assert_eq!(later.len(), 2);
    assert!(want.iter().all(|w| later.contains(w)), "{later:?} vs {want:?}");
}

//! The real top level in the stepping loop, decoded with the wire crate.

use lighthouse_gateware::{simulate_top, simulate_top_stepped, GatewareParams, PinPulse};
use lighthouse_wire::{decode_all, Frame};

fn frames(bytes: &[u8]) -> Vec<Frame> {
    let (frames, stats) = decode_all(bytes);
    assert_eq!(stats.bad_frames(), 0, "bad frames: {stats:?}");
    frames
}

#[test]
fn one_pulse_and_the_reset_status() {
    let p = GatewareParams::with_sensors(4);
    let pulses = [PinPulse {
        channel: 2,
        start: 100,
        end: 350,
    }];
    let bytes = simulate_top(&p, &pulses, 20_000);
    let f = frames(&bytes);
    assert_eq!(f.len(), 2);
    assert!(matches!(f[0], Frame::Status(s) if s.now == 0 && s.dropped == 0 && s.sensors == 4));
    assert!(matches!(f[1], Frame::Pulse(p) if p.channel == 2 && p.rise == 101 && p.width == 250));
}

#[test]
fn jumps_over_quiet_time_change_nothing() {
    // A long pulse across an epoch boundary, a saturating one, and traffic during UART bytes.
    let p = GatewareParams {
        baud: 2_500_000,
        ..GatewareParams::with_sensors(4)
    };
    let pulses = [
        PinPulse {
            channel: 0,
            start: 60_000,
            end: 70_000,
        },
        PinPulse {
            channel: 1,
            start: 1_000,
            end: 140_000,
        },
        PinPulse {
            channel: 3,
            start: 150_000,
            end: 150_040,
        },
        PinPulse {
            channel: 2,
            start: 150_500,
            end: 150_600,
        },
    ];
    let until = 160_000;
    let jumped = simulate_top(&p, &pulses, until);
    assert_eq!(frames(&jumped).len(), 5);
    assert!(jumped == simulate_top_stepped(&p, &pulses, until));
}

/// A UART that never idles (a pulse every 2,000 ticks, more than the link carries, so the FIFO
/// stays full and drops): the jumps run across the bits of each byte, the harness shifting the
/// transmitter's registers and replaying the receiver's samples itself, with edges landing
/// mid-byte on every channel in turn, at the default 1 Mbaud and at an odd divisor.
#[test]
fn jumps_across_a_byte_s_bits_change_nothing() {
    let pulses: Vec<PinPulse> = (0..20u64)
        .map(|n| PinPulse {
            channel: (n % 4) as u8,
            start: 500 + 2_000 * n + 37 * (n % 3),
            end: 800 + 2_000 * n,
        })
        .collect();
    for baud in [1_000_000, 1_470_588] {
        let p = GatewareParams {
            baud,
            ..GatewareParams::with_sensors(4)
        };
        let until = 40_000;
        let jumped = simulate_top(&p, &pulses, until);
        // The run ends mid-frame (the link is never idle): that frame is cut, no other is bad.
        let (f, stats) = decode_all(&jumped);
        assert!(
            f.len() >= 6 && stats.bad_frames() == stats.truncated,
            "baud {baud}: {stats:?}"
        );
        assert!(jumped == simulate_top_stepped(&p, &pulses, until), "baud {baud}");
    }
}

//! Properties of the wire format that every reader of the stream relies on.

use lighthouse_wire::{decode_all, DecodeStats, Frame, PulseFrame, StatusFrame, StreamDecoder, DELIMITER};
use proptest::prelude::*;

fn frame() -> impl Strategy<Value = Frame> {
    prop_oneof![
        (any::<u8>(), any::<u32>(), any::<u16>())
            .prop_map(|(channel, rise, width)| Frame::Pulse(PulseFrame { channel, rise, width })),
        (any::<u32>(), any::<u32>(), any::<u32>(), any::<u8>(), any::<u8>()).prop_map(
            |(now, dropped, clock_hz, sensors, version)| Frame::Status(StatusFrame {
                now,
                dropped,
                clock_hz,
                sensors,
                version
            })
        ),
    ]
}

fn encode(frames: &[Frame]) -> Vec<u8> {
    let mut v = Vec::new();
    for f in frames {
        f.encode_into(&mut v);
    }
    v
}

fn decode_in_chunks(bytes: &[u8], cuts: &[usize]) -> (Vec<Frame>, DecodeStats) {
    let mut d = StreamDecoder::new();
    let mut out = Vec::new();
    let mut cuts: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    cuts.sort();
    let mut last = 0;
    for c in cuts.into_iter().chain([bytes.len()]) {
        d.push(&bytes[last..c], |f| out.push(f));
        last = c;
    }
    d.finish();
    (out, *d.stats())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn encode_decode_round_trip(frames in proptest::collection::vec(frame(), 0..50)) {
        let bytes = encode(&frames);
        let (back, stats) = decode_all(&bytes);
        prop_assert_eq!(&back, &frames);
        prop_assert_eq!(stats.bad_frames(), 0);
        prop_assert_eq!(stats.frames, frames.len() as u64);
        prop_assert_eq!(stats.bytes, bytes.len() as u64);
    }

    #[test]
    fn any_bytes_decode_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4000)) {
        let (frames, stats) = decode_all(&bytes);
        prop_assert_eq!(stats.frames, frames.len() as u64);
        // Every delimited block is either a frame or a counted bad frame.
        let blocks = bytes.split(|&b| b == DELIMITER).filter(|b| !b.is_empty()).count() as u64;
        prop_assert_eq!(stats.frames + stats.bad_frames(), blocks);
    }

    #[test]
    fn a_frame_after_garbage_is_recovered(
        garbage in proptest::collection::vec(any::<u8>(), 0..300),
        frames in proptest::collection::vec(frame(), 1..10),
    ) {
        let mut bytes = garbage;
        bytes.push(DELIMITER);
        bytes.extend(encode(&frames));
        let (back, _) = decode_all(&bytes);
        prop_assert!(back.len() >= frames.len());
        prop_assert_eq!(&back[back.len() - frames.len()..], &frames[..]);
    }

    #[test]
    fn split_points_do_not_change_the_result(
        frames in proptest::collection::vec(frame(), 0..30),
        noise in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..20),
        cuts in proptest::collection::vec(any::<usize>(), 0..40),
    ) {
        let mut bytes = encode(&frames);
        for (i, b) in noise {
            if !bytes.is_empty() {
                let n = bytes.len();
                bytes[i % n] = b;
            }
        }
        let whole = decode_all(&bytes);
        let chunked = decode_in_chunks(&bytes, &cuts);
        prop_assert_eq!(whole, chunked);
    }
}

#[test]
fn every_bad_cause_is_counted() {
    let good = Frame::Pulse(PulseFrame {
        channel: 1,
        rise: 2,
        width: 3,
    })
    .to_bytes();
    let mut crc = good.clone();
    crc[3] ^= 0x40;
    let cobs = vec![0x09, 1, 2, 0x00];
    // Valid COBS and CRC but a PULSE body one byte short.
    let mut short = vec![0x01, 1, 2, 3, 4, 5, 6];
    short.push(lighthouse_wire::crc8::crc8(&short));
    let mut short_frame = Vec::new();
    lighthouse_wire::cobs::encode(&short, &mut short_frame);
    short_frame.push(0);
    let mut unknown = vec![0x7F, 1, 2];
    unknown.push(lighthouse_wire::crc8::crc8(&unknown));
    let mut unknown_frame = Vec::new();
    lighthouse_wire::cobs::encode(&unknown, &mut unknown_frame);
    unknown_frame.push(0);
    let overlong = vec![0x55u8; 200];
    let bytes: Vec<u8> = [
        crc,
        cobs,
        short_frame,
        unknown_frame,
        overlong,
        vec![0],
        good.clone(),
        good[..5].to_vec(),
    ]
    .concat();
    let (frames, s) = decode_all(&bytes);
    assert_eq!(frames.len(), 1);
    assert_eq!(
        (s.bad_crc, s.bad_cobs, s.bad_length, s.bad_type, s.truncated),
        (1, 1, 2, 1, 1)
    );
    assert_eq!(s.bad_frames(), 6);
}

//! The wire decoders on arbitrary bytes in arbitrary chunk splits.
//!
//! Input layout: byte 0 seeds the chunk split, the rest is the stream (so a real recording
//! with one byte in front is a good seed). Properties checked:
//! * nothing panics (StreamDecoder, EventDecoder, decode_all);
//! * one push and split pushes give the same frames, the same bad-frame causes in the same
//!   order, the same stats and the same `finish` answer;
//! * EventDecoder's events are StreamDecoder's frames mapped by `Unwrapper::event`;
//! * every good frame re-encodes to bytes that decode back to the same frames.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lighthouse_wire::{decode_all, DecodeError, Event, EventDecoder, Frame, StreamDecoder, Unwrapper};

/// Chunk lengths from a tiny xorshift: 0 (an empty push) up to 63 bytes, sometimes one big one.
fn chunks(seed: u8, data: &[u8]) -> Vec<&[u8]> {
    let mut s = 0x9E37_79B9u32 ^ (u32::from(seed) << 8 | u32::from(seed)) | 1;
    let mut out = Vec::new();
    let mut rest = data;
    while !rest.is_empty() {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        let n = if s % 16 == 0 {
            (s >> 8) as usize % 1024
        } else {
            (s >> 8) as usize % 64
        };
        let n = n.min(rest.len());
        out.push(&rest[..n]);
        rest = &rest[n..];
    }
    out
}

fn stream(parts: &[&[u8]]) -> (Vec<Frame>, Vec<DecodeError>, lighthouse_wire::DecodeStats, bool) {
    let mut d = StreamDecoder::new();
    let (mut frames, mut bad) = (Vec::new(), Vec::new());
    for p in parts {
        d.push_with(p, |f| frames.push(f), |e| bad.push(e));
    }
    let partial = d.finish();
    (frames, bad, *d.stats(), partial)
}

fn events(parts: &[&[u8]]) -> (Vec<Event>, Vec<DecodeError>, lighthouse_wire::DecodeStats, bool) {
    let mut d = EventDecoder::new();
    let (mut ev, mut bad) = (Vec::new(), Vec::new());
    for p in parts {
        d.push_with(p, |e| ev.push(e), |e| bad.push(e));
    }
    let partial = d.finish();
    (ev, bad, *d.stats(), partial)
}

fuzz_target!(|input: &[u8]| {
    let Some((&seed, data)) = input.split_first() else {
        return;
    };
    let split = chunks(seed, data);

    let whole = stream(&[data]);
    let parts = stream(&split);
    assert_eq!(whole, parts, "StreamDecoder: one push and split pushes differ");

    let (all, all_stats) = decode_all(data);
    assert_eq!(all, whole.0, "decode_all differs from StreamDecoder");
    assert_eq!(all_stats, whole.2, "decode_all stats differ");

    let ev_whole = events(&[data]);
    let ev_parts = events(&split);
    assert_eq!(
        ev_whole, ev_parts,
        "EventDecoder: one push and split pushes differ"
    );
    assert_eq!(
        ev_whole.1, whole.1,
        "EventDecoder bad frames differ from StreamDecoder's"
    );
    assert_eq!(
        ev_whole.2, whole.2,
        "EventDecoder stats differ from StreamDecoder's"
    );

    let mut u = Unwrapper::new();
    let expected: Vec<Event> = whole
        .0
        .iter()
        .map(|f| u.event(*f))
        .collect();
    assert_eq!(
        ev_whole.0, expected,
        "EventDecoder events are not the unwrapped frames"
    );

    let mut re = Vec::new();
    for f in &whole.0 {
        f.encode_into(&mut re);
    }
    let (again, st) = decode_all(&re);
    assert_eq!(again, whole.0, "good frames do not survive re-encoding");
    assert_eq!(st.bad_frames(), 0, "re-encoded good frames decode with errors");
});

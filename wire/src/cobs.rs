//! Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999), general form.
//!
//! The encoder never emits 0x00, so 0x00 can delimit frames. The decoder accepts every valid
//! encoding, including code bytes of 0xFF (254 data bytes with no implied zero), which the
//! gateware never produces for frames this short.

/// Why a block is not valid COBS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CobsError {
    /// A zero byte inside the encoded block.
    ZeroByte,
    /// A code byte points past the end of the block.
    Overrun,
}

/// Appends the COBS encoding of `data` (without delimiter) to `out`.
pub fn encode(data: &[u8], out: &mut Vec<u8>) {
    let mut code_pos = out.len();
    out.push(0);
    let mut code: u8 = 1;
    for &b in data {
        if b == 0 {
            out[code_pos] = code;
            code_pos = out.len();
            out.push(0);
            code = 1;
        } else {
            out.push(b);
            code += 1;
            if code == 0xFF {
                out[code_pos] = code;
                code_pos = out.len();
                out.push(0);
                code = 1;
            }
        }
    }
    out[code_pos] = code;
}

/// Decodes one COBS block (delimiter already removed), appending the data to `out`.
pub fn decode(block: &[u8], out: &mut Vec<u8>) -> Result<(), CobsError> {
    // The data is never longer than its encoding.
    let start = out.len();
    out.resize(start + block.len(), 0);
    let decoded = decode_into(block, &mut out[start..]);
    out.truncate(start + *decoded.as_ref().unwrap_or(&0));
    decoded.map(|_| ())
}

/// Decodes one COBS block into `out` (at least `block.len()` long: the data is never longer
/// than its encoding) and returns the data's length. The stream decoder's path, without
/// allocation.
///
/// A frame-sized block (≤ 64 bytes, where a 0xFF code cannot fit its 254 bytes) is its own data
/// shifted by one with the code bytes turned to zeros: one copy, then one store per code. On
/// 11-byte frames that is half the general loop, whose runs of a few bytes cost a copy each.
/// Every invalid block takes the general loop, which says why.
pub fn decode_into(block: &[u8], out: &mut [u8]) -> Result<usize, CobsError> {
    let n = block.len();
    if (1..=64).contains(&n) && !block.contains(&0) {
        out[..n - 1].copy_from_slice(&block[1..]);
        let mut at = block[0] as usize;
        while at < n {
            out[at - 1] = 0;
            at += block[at] as usize;
        }
        if at == n {
            return Ok(n - 1);
        }
    }
    decode_general(block, out)
}

/// [`decode_into`] for any block: code by code.
fn decode_general(block: &[u8], out: &mut [u8]) -> Result<usize, CobsError> {
    let (mut i, mut o) = (0, 0);
    while i < block.len() {
        let code = block[i] as usize;
        if code == 0 {
            return Err(CobsError::ZeroByte);
        }
        let end = i + code;
        if end > block.len() {
            return Err(CobsError::Overrun);
        }
        let run = &block[i + 1..end];
        if run.contains(&0) {
            return Err(CobsError::ZeroByte);
        }
        out[o..o + run.len()].copy_from_slice(run);
        o += run.len();
        i = end;
        if code != 0xFF && i < block.len() {
            out[o] = 0;
            o += 1;
        }
    }
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn enc(d: &[u8]) -> Vec<u8> {
        let mut v = Vec::new();
        encode(d, &mut v);
        v
    }

    #[test]
    fn known_vectors() {
        // From the COBS paper and its common test set.
        assert_eq!(enc(&[]), vec![0x01]);
        assert_eq!(enc(&[0x00]), vec![0x01, 0x01]);
        assert_eq!(enc(&[0x00, 0x00]), vec![0x01, 0x01, 0x01]);
        assert_eq!(enc(&[0x11, 0x22, 0x00, 0x33]), vec![0x03, 0x11, 0x22, 0x02, 0x33]);
        assert_eq!(enc(&[0x11, 0x00, 0x00, 0x00]), vec![0x02, 0x11, 0x01, 0x01, 0x01]);
        let long: Vec<u8> = (1..=254).collect();
        let e = enc(&long);
        assert_eq!(e[0], 0xFF);
        assert_eq!(e.len(), 256);
        assert_eq!(e[255], 0x01);
    }

    #[test]
    fn malformed_blocks() {
        let mut v = Vec::new();
        assert_eq!(decode(&[0x05, 1, 2], &mut v), Err(CobsError::Overrun));
        assert_eq!(decode(&[0x03, 1, 0], &mut v), Err(CobsError::ZeroByte));
        assert_eq!(decode(&[0x00], &mut v), Err(CobsError::ZeroByte));
    }

    proptest! {
        #[test]
        fn the_frame_sized_path_equals_the_general_one(
            block in proptest::collection::vec(prop_oneof![Just(0u8), Just(0xFFu8), 1u8..8, any::<u8>()], 0..70),
        ) {
            let (mut a, mut b) = ([0u8; 80], [0u8; 80]);
            let fast = decode_into(&block, &mut a);
            let general = decode_general(&block, &mut b);
            prop_assert_eq!(fast, general);
            if let Ok(n) = fast {
                prop_assert_eq!(&a[..n], &b[..n]);
            }
        }

        #[test]
        fn round_trip(data in proptest::collection::vec(any::<u8>(), 0..1000)) {
            let e = enc(&data);
            prop_assert!(!e.contains(&0));
            prop_assert!(e.len() <= data.len() + 1 + data.len() / 254);
            let mut d = Vec::new();
            decode(&e, &mut d).unwrap();
            prop_assert_eq!(d, data);
        }

        #[test]
        fn decode_never_panics(data in proptest::collection::vec(any::<u8>(), 0..600)) {
            let mut d = Vec::new();
            let _ = decode(&data, &mut d);
        }
    }
}

//! OOTX: the slow data channel of an LH1 base station, one bit per sync flash.
//!
//! A frame is a preamble of 17 zeros and a 1, then 16-bit words each followed by a stuffing
//! bit that must be 1 (so 17 zeros never occur inside a frame), bits MSB first within each
//! byte: the payload length (u16, low byte first on the air), the payload padded with one zero
//! byte to an even length, and the CRC-32 (zlib) of the unpadded payload, little-endian.

/// Why an OOTX frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OotxError {
    /// A stuffing bit was 0: the frame is broken.
    Stuffing,
    /// The CRC-32 does not match.
    Crc,
    /// The payload is shorter than the LH1 info block.
    ShortPayload(usize),
    /// The length word is larger than any real payload.
    TooLong(usize),
}

impl core::fmt::Display for OotxError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            OotxError::Stuffing => write!(f, "OOTX stuffing bit was 0"),
            OotxError::Crc => write!(f, "OOTX CRC-32 mismatch"),
            OotxError::ShortPayload(n) => write!(f, "OOTX payload of {n} bytes is shorter than 33"),
            OotxError::TooLong(n) => write!(f, "OOTX length {n} is implausibly large"),
        }
    }
}

impl std::error::Error for OotxError {}

/// The longest payload the decoder waits for; a larger length word is a bit error.
pub const MAX_PAYLOAD: usize = 1024;
/// Zeros before the 1 that ends a preamble.
pub const PREAMBLE_ZEROS: u32 = 17;

/// The bits of one OOTX frame carrying `payload`, in air order.
pub fn encode_frame(payload: &[u8]) -> Vec<bool> {
    let mut bytes = Vec::with_capacity(payload.len() + 8);
    bytes.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    bytes.extend_from_slice(payload);
    if payload.len() % 2 == 1 {
        bytes.push(0);
    }
    bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    let mut bits = vec![false; PREAMBLE_ZEROS as usize];
    bits.push(true);
    for word in bytes.chunks(2) {
        for &b in word {
            for k in (0..8).rev() {
                bits.push(b >> k & 1 == 1);
            }
        }
        bits.push(true);
    }
    bits
}

/// The bits of a frame after its preamble (length word first, stuffing bits included) for a
/// payload of `len` bytes.
pub fn frame_bits_after_preamble(len: usize) -> usize {
    let bytes = 2 + len + len % 2 + 4;
    bytes / 2 * 17
}

/// The payload that several partial copies of the same frame agree on, or `None`.
///
/// A base station sends the same info block over and over; when lost flashes leave gaps in every
/// copy, the copies together may still hold every bit. `copies` are the bits after a preamble
/// (`None` where a flash was lost), each from the first bit of the length word; per position the
/// majority of the copies that saw it wins (so a misread bit is outvoted too). The result counts
/// only if every position was seen, every stuffing bit is 1 and the CRC-32 holds.
pub fn decode_stacked(copies: &[Vec<Option<bool>>]) -> Option<Vec<u8>> {
    let vote = |k: usize| -> Option<bool> {
        let (mut ones, mut zeros) = (0, 0);
        for c in copies {
            match c.get(k).copied().flatten() {
                Some(true) => ones += 1,
                Some(false) => zeros += 1,
                None => {}
            }
        }
        (ones + zeros > 0 && ones != zeros).then_some(ones > zeros)
    };
    // Words of 16 data bits, each followed by a stuffing bit.
    let word = |w: usize| -> Option<[u8; 2]> {
        let base = w * 17;
        let mut bytes = [0u8; 2];
        for (i, byte) in bytes.iter_mut().enumerate() {
            for k in 0..8 {
                *byte = *byte << 1 | vote(base + i * 8 + k)? as u8;
            }
        }
        vote(base + 16).filter(|&stuff| stuff)?;
        Some(bytes)
    };
    let len = u16::from_le_bytes(word(0)?) as usize;
    if len > MAX_PAYLOAD {
        return None;
    }
    let total = 2 + len + len % 2 + 4;
    let mut bytes = Vec::with_capacity(total);
    for w in 0..total / 2 {
        bytes.extend_from_slice(&word(w)?);
    }
    let payload = &bytes[2..2 + len];
    let c = &bytes[total - 4..total];
    (crc32fast::hash(payload) == u32::from_le_bytes([c[0], c[1], c[2], c[3]])).then(|| payload.to_vec())
}

/// Bit-by-bit OOTX decoder for one base station's data stream.
#[derive(Debug, Clone, Default)]
pub struct OotxDecoder {
    zeros: u32,
    in_frame: bool,
    bytes: Vec<u8>,
    byte: u8,
    bits_in_word: u32,
    expected: Option<usize>,
}

impl OotxDecoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether a frame is in progress (its preamble seen, not yet complete or broken).
    pub fn in_frame(&self) -> bool {
        self.in_frame
    }

    /// Feeds one bit. Returns `Some(Ok(payload))` when a frame completes with a good CRC,
    /// `Some(Err(_))` when a frame breaks, `None` otherwise.
    pub fn push(&mut self, bit: bool) -> Option<Result<Vec<u8>, OotxError>> {
        // A preamble restarts the decoder wherever it is: it cannot occur inside a frame.
        if !bit && self.zeros < PREAMBLE_ZEROS {
            self.zeros += 1;
        }
        let preamble_done = bit && self.zeros >= PREAMBLE_ZEROS;
        if bit {
            self.zeros = 0;
        }
        if preamble_done {
            let was_in_frame = self.in_frame && !self.bytes.is_empty();
            self.start();
            // A frame cut short by a new preamble is reported as broken stuffing.
            return if was_in_frame {
                Some(Err(OotxError::Stuffing))
            } else {
                None
            };
        }
        if !self.in_frame {
            return None;
        }
        if self.bits_in_word == 16 {
            // Stuffing bit.
            self.bits_in_word = 0;
            if !bit {
                self.in_frame = false;
                return Some(Err(OotxError::Stuffing));
            }
            return self.check_complete();
        }
        self.byte = self.byte << 1 | bit as u8;
        self.bits_in_word += 1;
        if self.bits_in_word.is_multiple_of(8) {
            self.bytes.push(self.byte);
            self.byte = 0;
            if self.bytes.len() == 2 {
                let len = u16::from_le_bytes([self.bytes[0], self.bytes[1]]) as usize;
                if len > MAX_PAYLOAD {
                    self.in_frame = false;
                    return Some(Err(OotxError::TooLong(len)));
                }
                self.expected = Some(2 + len + len % 2 + 4);
            }
        }
        None
    }

    fn start(&mut self) {
        self.in_frame = true;
        self.bytes.clear();
        self.byte = 0;
        self.bits_in_word = 0;
        self.expected = None;
    }

    fn check_complete(&mut self) -> Option<Result<Vec<u8>, OotxError>> {
        let total = self.expected?;
        if self.bytes.len() < total {
            return None;
        }
        self.in_frame = false;
        let len = u16::from_le_bytes([self.bytes[0], self.bytes[1]]) as usize;
        let payload = &self.bytes[2..2 + len];
        let c = &self.bytes[total - 4..total];
        let crc = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        if crc32fast::hash(payload) == crc {
            Some(Ok(payload.to_vec()))
        } else {
            Some(Err(OotxError::Crc))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn decode(bits: &[bool]) -> Vec<Result<Vec<u8>, OotxError>> {
        let mut d = OotxDecoder::new();
        bits.iter().filter_map(|&b| d.push(b)).collect()
    }

    #[test]
    fn stacked_copies_fill_each_others_gaps_and_outvote_a_misread_bit() {
        let payload: Vec<u8> = (0..33).map(|i| (i * 37 + 5) as u8).collect();
        let bits = encode_frame(&payload);
        let after = &bits[PREAMBLE_ZEROS as usize + 1..];
        assert_eq!(after.len(), frame_bits_after_preamble(33));
        let copy = |lost: &dyn Fn(usize) -> bool, flip: Option<usize>| -> Vec<Option<bool>> {
            after
                .iter()
                .enumerate()
                .map(|(k, &b)| (!lost(k)).then_some(if flip == Some(k) { !b } else { b }))
                .collect()
        };
        let a = copy(&|k| k % 3 == 0, None);
        let b = copy(&|k| k % 3 == 1, None);
        let c = copy(&|k| k % 3 == 2, None);
        let whole_but_one = copy(&|_| false, Some(101));
        // No copy alone (the whole one has a misread bit), any two of the gappy ones together.
        for one in [&a, &b, &c, &whole_but_one] {
            assert_eq!(decode_stacked(std::slice::from_ref(one)), None);
        }
        assert_eq!(
            decode_stacked(&[a.clone(), c.clone()]).as_deref(),
            Some(&payload[..])
        );
        // Bit 101 is seen right by a and b and wrong by the fourth copy: outvoted.
        assert_eq!(
            decode_stacked(&[a, b, c, whole_but_one]).as_deref(),
            Some(&payload[..])
        );
    }

    #[test]
    fn frame_layout() {
        let bits = encode_frame(&[0x80, 0x01, 0x02]);
        // 18 preamble bits + (2 len + 4 padded payload + 4 crc) bytes / 2 words × 17 bits.
        assert_eq!(bits.len(), 18 + 5 * 17);
        // Length word: low byte 3 first, MSB first: 00000011, then high byte 0.
        let len_bits: Vec<u8> = bits[18..34].iter().map(|&b| b as u8).collect();
        assert_eq!(len_bits, [0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0]);
        assert!(bits[34]);
    }

    #[test]
    fn broken_stuffing_and_crc_are_reported() {
        // Flip the stuffing bit after the first payload word (all ones, so the flip cannot
        // complete a preamble with its neighbours).
        let mut bits = encode_frame(&[0xFF; 4]);
        bits[18 + 17 + 16] = false;
        assert_eq!(decode(&bits), vec![Err(OotxError::Stuffing)]);
        let mut bits = encode_frame(&[1, 2, 3, 4]);
        let n = bits.len();
        bits[n - 5] = !bits[n - 5];
        assert_eq!(decode(&bits), vec![Err(OotxError::Crc)]);
    }

    proptest! {
        #[test]
        fn round_trip_after_garbage(
            garbage in proptest::collection::vec(any::<bool>(), 0..200),
            payload in proptest::collection::vec(any::<u8>(), 0..80),
        ) {
            let mut bits = garbage;
            bits.extend(encode_frame(&payload));
            bits.extend(encode_frame(&payload));
            let good: Vec<Vec<u8>> = decode(&bits).into_iter().filter_map(|r| r.ok()).collect();
            // The second copy always decodes; the first too unless garbage ate its preamble.
            prop_assert!(!good.is_empty());
            prop_assert!(good.iter().all(|p| *p == payload));
        }
    }
}

//! Whether a file is a recording of the capture board at all, decided after decoding it.
//!
//! Decoding never fails (every byte is either part of an intact frame or counted as bad), so
//! without this check an empty file, a file of the wrong kind or one recorded at the wrong baud
//! rate would pass as a recording in which nothing happened.

use lighthouse_decode::Decoded;

/// Why `d` is not a recording of the capture board, or `None` when it has intact frames.
pub fn unusable(d: &Decoded) -> Option<String> {
    let s = &d.stats;
    if s.bytes == 0 {
        return Some("the file is empty".to_string());
    }
    if s.frames == 0 {
        return Some(format!(
            "no intact frame in {} bytes ({} bad frames): not a recording of the capture board, or \
             recorded at another baud rate",
            s.bytes,
            s.bad_frames()
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_decode::decode_recording;

    #[test]
    fn empty_and_random_files_are_not_recordings() {
        assert_eq!(
            unusable(&decode_recording(b"")).as_deref(),
            Some("the file is empty")
        );
        // Bytes without a single zero delimiter, and text: no intact frame either way.
        let noise: Vec<u8> = (0..3000u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 7) as u8 | 1)
            .collect();
        let why = unusable(&decode_recording(&noise)).unwrap();
        assert!(why.starts_with("no intact frame in 3000 bytes"), "{why}");
        assert!(unusable(&decode_recording(b"name = \"frame\"\n")).is_some());
        let vector = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/vectors/swivel-paper/swivel-l1.lhs"
        );
        if let Ok(bytes) = std::fs::read(vector) {
            assert_eq!(unusable(&decode_recording(&bytes[..2000])), None);
        }
    }
}

//! Streaming decoder: bytes in chunks of any size → frames.
//!
//! Bytes are collected up to the next 0x00; each collected block is de-stuffed, checked and
//! parsed. A bad block is counted by cause and dropped; decoding resumes right after its
//! delimiter, so one bad byte costs at most the frame it is in (and, if it is a 0x00 turned
//! into something else, the frame after it).

use crate::{cobs, Frame, DELIMITER, MAX_ENCODED_LEN};

/// Why a block between two delimiters was not a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// The CRC-8 does not match.
    Crc,
    /// The block is not valid COBS.
    Cobs,
    /// Too short, too long, or a body length that does not fit its type.
    Length,
    /// A type byte this version does not know.
    UnknownType,
    /// The recording ended in the middle of a frame.
    Truncated,
}

/// Alias kept for readers who look for the spec's word.
pub type FrameError = DecodeError;

/// Counts of what the decoder has seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecodeStats {
    /// Bytes fed in.
    pub bytes: u64,
    /// Good frames.
    pub frames: u64,
    /// Good PULSE frames.
    pub pulses: u64,
    /// Good STATUS frames.
    pub statuses: u64,
    pub bad_crc: u64,
    pub bad_cobs: u64,
    pub bad_length: u64,
    pub bad_type: u64,
    /// A partial frame at the end of the input (counted by [`StreamDecoder::finish`]).
    pub truncated: u64,
}

impl DecodeStats {
    /// All bad frames, whatever the cause.
    pub fn bad_frames(&self) -> u64 {
        self.bad_crc + self.bad_cobs + self.bad_length + self.bad_type + self.truncated
    }

    fn count(&mut self, e: DecodeError) {
        match e {
            DecodeError::Crc => self.bad_crc += 1,
            DecodeError::Cobs => self.bad_cobs += 1,
            DecodeError::Length => self.bad_length += 1,
            DecodeError::UnknownType => self.bad_type += 1,
            DecodeError::Truncated => self.truncated += 1,
        }
    }
}

/// Incremental frame decoder. Never panics, whatever the input.
#[derive(Debug, Clone, Default)]
pub struct StreamDecoder {
    block: Vec<u8>,
    overlong: bool,
    stats: DecodeStats,
}

impl StreamDecoder {
    pub fn new() -> Self {
        StreamDecoder {
            block: Vec::with_capacity(MAX_ENCODED_LEN),
            ..Default::default()
        }
    }

    /// What has been seen so far.
    pub fn stats(&self) -> &DecodeStats {
        &self.stats
    }

    /// Feeds a chunk; `sink` gets every good frame and `on_bad` every bad one, in order.
    pub fn push_with(
        &mut self,
        bytes: &[u8],
        mut sink: impl FnMut(Frame),
        mut on_bad: impl FnMut(DecodeError),
    ) {
        self.stats.bytes += bytes.len() as u64;
        let mut rest = bytes;
        while let Some(i) = rest.iter().position(|&b| b == DELIMITER) {
            let (block, after) = (&rest[..i], &rest[i + 1..]);
            rest = after;
            let result = if self.block.is_empty() && !self.overlong {
                // The whole block is in this chunk (nearly always): read it where it lies.
                if block.is_empty() {
                    continue;
                }
                self.tally(Self::parse_block(block))
            } else {
                self.collect(block);
                match self.end_block() {
                    None => continue,
                    Some(r) => r,
                }
            };
            match result {
                Ok(f) => sink(f),
                Err(e) => on_bad(e),
            }
        }
        self.collect(rest);
    }

    /// Feeds a chunk; `sink` gets every good frame in order.
    pub fn push(&mut self, bytes: &[u8], sink: impl FnMut(Frame)) {
        self.push_with(bytes, sink, |_| {})
    }

    /// Declares the end of the input: a partial frame left over is counted as truncated.
    /// Returns whether there was one.
    pub fn finish(&mut self) -> bool {
        let partial = !self.block.is_empty() || self.overlong;
        if partial {
            self.stats.count(DecodeError::Truncated);
        }
        self.block.clear();
        self.overlong = false;
        partial
    }

    fn collect(&mut self, bytes: &[u8]) {
        if self.overlong {
            return;
        }
        if self.block.len() + bytes.len() > MAX_ENCODED_LEN {
            self.overlong = true;
            self.block.clear();
        } else {
            self.block.extend_from_slice(bytes);
        }
    }

    /// Closes the block at a delimiter. `None` for an empty block (two delimiters in a row
    /// carry no frame and are not an error).
    fn end_block(&mut self) -> Option<Result<Frame, DecodeError>> {
        let result = if self.overlong {
            Err(DecodeError::Length)
        } else if self.block.is_empty() {
            return None;
        } else {
            Self::parse_block(&self.block)
        };
        self.block.clear();
        self.overlong = false;
        Some(self.tally(result))
    }

    /// De-stuffs and parses one non-empty block, on the stack.
    fn parse_block(block: &[u8]) -> Result<Frame, DecodeError> {
        if block.len() > MAX_ENCODED_LEN {
            return Err(DecodeError::Length);
        }
        let mut data = [0u8; MAX_ENCODED_LEN];
        match cobs::decode_into(block, &mut data) {
            Err(_) => Err(DecodeError::Cobs),
            Ok(n) => Frame::parse(&data[..n]),
        }
    }

    /// Counts a block's outcome.
    fn tally(&mut self, result: Result<Frame, DecodeError>) -> Result<Frame, DecodeError> {
        match result {
            Ok(f) => {
                self.stats.frames += 1;
                match f {
                    Frame::Pulse(_) => self.stats.pulses += 1,
                    Frame::Status(_) => self.stats.statuses += 1,
                }
            }
            Err(e) => self.stats.count(e),
        }
        result
    }
}

/// Decodes a whole byte slice at once (a recording read into memory).
pub fn decode_all(bytes: &[u8]) -> (Vec<Frame>, DecodeStats) {
    let mut d = StreamDecoder::new();
    let mut frames = Vec::with_capacity(bytes.len() / crate::PULSE_WIRE_LEN + 1);
    d.push(bytes, |f| frames.push(f));
    d.finish();
    (frames, *d.stats())
}

//! OOTX data bits of each base station → its info block.
//!
//! Each station's flashes carry one bit each, in window order. A lost flash is a lost bit, which
//! would break the frame it falls in (and an info block takes ~3.5 s of flashes, so on a lossy
//! recording few frames would survive). Two ways around it:
//!
//! * for a gap of up to [`MAX_GUESSED_BITS`] lost flashes the decoder follows every value the
//!   lost bits could have had, and keeps the hypothesis whose frame passes the CRC-32 (a wrong
//!   guess passing it has odds of 2^-32);
//! * a station sends the same info block again and again, so while no frame has come whole, the
//!   copies seen so far (each from its preamble, lost bits marked) are stacked: every bit seen by
//!   some copy, the majority where they differ, the CRC-32 the judge
//!   (`lighthouse_lh1::ootx::decode_stacked`). That block counts as the station's info, not as a
//!   received frame.

use crate::Flash;
use lighthouse_lh1::ootx::{decode_stacked, frame_bits_after_preamble, PREAMBLE_ZEROS};
use lighthouse_lh1::{BaseStationInfo, OotxDecoder, Slot};

/// Gaps of up to this many lost flashes are bridged by guessing their bits.
pub const MAX_GUESSED_BITS: u64 = 3;
/// At most this many hypotheses are followed at once (beyond it the frame is given up).
const MAX_HYPOTHESES: usize = 64;

/// What one base-station slot sent over OOTX.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BaseStation {
    /// Which flash of a window is this station's.
    pub slot: Slot,
    /// The first complete, CRC-checked info block.
    pub info: Option<BaseStationInfo>,
    /// Good OOTX frames.
    pub frames: u32,
    /// Broken OOTX frames (stuffing, CRC, length), and frames given up after lost flashes.
    pub bad_frames: u32,
    /// Flashes seen from this slot.
    pub flashes: u64,
    /// Flashes of this slot that were lost (gaps in its window numbers).
    pub lost_flashes: u64,
    /// When `info` came from stacking partial copies rather than from one whole frame: how
    /// many copies.
    pub stacked_from: Option<usize>,
}

/// Bits of a station's stream kept for stacking (a few copies of an LH1 frame).
const HISTORY_BITS: usize = 4096;
/// Preamble zeros that must have been seen (the others may be lost) to take a 1 as a frame start.
const MIN_PREAMBLE_SEEN: usize = 12;

/// One slot's bit stream, with the hypotheses about its lost bits.
pub(crate) struct Stream {
    pub(crate) station: BaseStation,
    hypotheses: Vec<OotxDecoder>,
    last_window: Option<u64>,
    /// The latest bits (`None`: lost), the absolute index of the first, and frame starts seen.
    history: std::collections::VecDeque<Option<bool>>,
    first: u64,
    starts: Vec<u64>,
}

impl Stream {
    pub(crate) fn new(slot: Slot) -> Stream {
        Stream {
            station: BaseStation {
                slot,
                ..Default::default()
            },
            hypotheses: vec![OotxDecoder::new()],
            last_window: None,
            history: std::collections::VecDeque::new(),
            first: 0,
            starts: Vec::new(),
        }
    }

    /// Keeps `bit` for stacking, and tries the copies seen so far while no info block came.
    fn remember(&mut self, bit: Option<bool>) {
        if self.history.len() == HISTORY_BITS {
            self.history.pop_front();
            self.first += 1;
            let first = self.first;
            self.starts.retain(|&s| s >= first);
        }
        self.history.push_back(bit);
        let end = self.first + self.history.len() as u64; // one past the newest bit
        let zeros = PREAMBLE_ZEROS as usize;
        if bit == Some(true) && self.history.len() > zeros {
            let before = self
                .history
                .range(self.history.len() - 1 - zeros..self.history.len() - 1);
            let (mut seen, mut ones) = (0, 0);
            for b in before {
                match b {
                    Some(false) => seen += 1,
                    Some(true) => ones += 1,
                    None => {}
                }
            }
            if ones == 0 && seen >= MIN_PREAMBLE_SEEN {
                self.starts.push(end);
            }
        }
        if self.station.info.is_some() || self.starts.len() < 2 {
            return;
        }
        let span = frame_bits_after_preamble(lighthouse_lh1::info::PAYLOAD_LEN) as u64;
        let copies: Vec<Vec<Option<bool>>> = self
            .starts
            .iter()
            .filter(|&&s| s + span <= end)
            .map(|&s| {
                let from = (s - self.first) as usize;
                self.history.range(from..from + span as usize).copied().collect()
            })
            .collect();
        // Try when a copy has just been completed.
        if copies.len() >= 2 && self.starts.iter().any(|&s| s + span == end) {
            if let Some(info) = decode_stacked(&copies).and_then(|p| BaseStationInfo::from_payload(&p).ok()) {
                self.station.info = Some(info);
                self.station.stacked_from = Some(copies.len());
            }
        }
    }

    /// Feeds a bit to every hypothesis. A good frame (CRC and info block) from any of them is
    /// taken and the others dropped; a hypothesis whose frame breaks dies unless it is the last
    /// one. (A wrong guess can make a run of 17 zeros out of zero fields and fake a preamble; the
    /// empty frame that may follow has a valid CRC, so only a whole info block counts.)
    pub(crate) fn push(&mut self, bit: bool) {
        self.remember(Some(bit));
        let mut good: Option<(usize, BaseStationInfo)> = None;
        let mut alive = Vec::with_capacity(self.hypotheses.len());
        let mut broken = false;
        for (k, h) in self.hypotheses.iter_mut().enumerate() {
            match h.push(bit) {
                None => alive.push(k),
                Some(Ok(payload)) => match BaseStationInfo::from_payload(&payload) {
                    Ok(info) if good.is_none() => good = Some((k, info)),
                    Ok(_) => {}
                    Err(_) => broken = true,
                },
                Some(Err(_)) => broken = true,
            }
        }
        if let Some((k, info)) = good {
            let keep = self.hypotheses.swap_remove(k);
            self.hypotheses = vec![keep];
            self.station.frames += 1;
            if self.station.stacked_from.is_some() {
                // A whole frame beats a stacked one.
                self.station.info = Some(info);
                self.station.stacked_from = None;
            } else {
                self.station.info.get_or_insert(info);
            }
        } else if alive.is_empty() {
            // Every hypothesis broke: keep one (it has restarted its preamble search).
            self.hypotheses.truncate(1);
            if broken {
                self.station.bad_frames += 1;
            }
        } else if alive.len() < self.hypotheses.len() {
            let mut k = 0;
            self.hypotheses.retain(|_| {
                k += 1;
                alive.contains(&(k - 1))
            });
        }
    }

    /// `n` flashes were lost before the next one.
    pub(crate) fn lost(&mut self, n: u64) {
        self.station.lost_flashes += n;
        for _ in 0..n.min(HISTORY_BITS as u64) {
            self.remember(None);
        }
        if n > MAX_GUESSED_BITS || self.hypotheses.len() << n > MAX_HYPOTHESES {
            let in_frame = self.hypotheses.iter().any(|h| h.in_frame());
            self.hypotheses = vec![OotxDecoder::new()];
            if in_frame {
                self.station.bad_frames += 1;
            }
            return;
        }
        for _ in 0..n {
            let mut next = Vec::with_capacity(self.hypotheses.len() * 2);
            for h in &self.hypotheses {
                for bit in [false, true] {
                    let mut g = h.clone();
                    // A frame that completes on a guessed bit is as good as any (its CRC held).
                    if let Some(Ok(payload)) = g.push(bit) {
                        if let Ok(info) = BaseStationInfo::from_payload(&payload) {
                            self.station.frames += 1;
                            self.station.info.get_or_insert(info);
                        }
                        g = OotxDecoder::new();
                    }
                    next.push(g);
                }
            }
            self.hypotheses = next;
        }
    }
}

/// Feeds each slot's flashes' data bits to an OOTX decoder; `windows[i]` is the window number of
/// flash `i`.
pub fn decode(flashes: &[Flash], windows: &[u64]) -> Vec<BaseStation> {
    let mut streams: Vec<Stream> = Vec::new();
    for (f, &n) in flashes.iter().zip(windows) {
        let s = f.slot.index();
        while streams.len() <= s {
            streams.push(Stream::new(Slot::from_index(streams.len()).unwrap_or_default()));
        }
        let st = &mut streams[s];
        st.station.flashes += 1;
        match st.last_window {
            Some(last) if n <= last => continue, // a second flash in one window: not a bit
            Some(last) if n > last + 1 => st.lost(n - last - 1),
            _ => {}
        }
        st.last_window = Some(n);
        st.push(f.code.data);
    }
    streams.into_iter().map(|s| s.station).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_lh1::{ootx::encode_frame, SyncCode};

    fn info(id: u32) -> BaseStationInfo {
        BaseStationInfo {
            fw_version: 3,
            id,
            ..Default::default()
        }
    }

    /// Flashes of one slot carrying `bits`, window numbers 0, 1, 2, … except those in `lost`.
    fn stream(bits: &[bool], lost: &[usize]) -> (Vec<Flash>, Vec<u64>) {
        let mut f = Vec::new();
        let mut n = Vec::new();
        for (k, &b) in bits.iter().enumerate() {
            if lost.contains(&k) {
                continue;
            }
            f.push(Flash {
                rise: k as f64 * 400_000.0,
                t0: 0.0,
                end: 0,
                length: 0.0,
                code: SyncCode {
                    data: b,
                    ..Default::default()
                },
                sensors: 1,
                agreeing: 1,
                slot: Slot::First,
            });
            n.push(k as u64);
        }
        (f, n)
    }

    #[test]
    fn frames_survive_lost_flashes_by_guessing_their_bits() {
        let mut bits = Vec::new();
        for id in [7, 8, 9] {
            bits.extend(encode_frame(&info(id).to_payload()));
            bits.extend([false; 5]);
        }
        let (f, n) = stream(&bits, &[]);
        let clean = decode(&f, &n);
        assert_eq!(clean[0].frames, 3);
        assert_eq!(clean[0].info.as_ref().unwrap().id, 7);
        // Lost flashes inside each frame: two alone, then a gap of three, then of two.
        let len = bits.len() / 3;
        let lost = [
            40,
            60,
            len + 100,
            len + 101,
            len + 102,
            2 * len + 200,
            2 * len + 201,
        ];
        let (f, n) = stream(&bits, &lost);
        let d = decode(&f, &n);
        assert_eq!((d[0].frames, d[0].bad_frames, d[0].lost_flashes), (3, 0, 7));
        // A gap longer than can be guessed loses that frame only.
        let (f, n) = stream(&bits, &[len + 100, len + 101, len + 102, len + 103]);
        let d = decode(&f, &n);
        assert_eq!((d[0].frames, d[0].bad_frames), (2, 1));
    }

    #[test]
    fn copies_too_gappy_to_decode_alone_are_stacked() {
        // Six copies of one info block, each losing a long run of flashes somewhere else: no
        // frame comes whole, but together they hold every bit.
        let one = {
            let mut b = encode_frame(&info(0xABCD).to_payload());
            b.extend([false; 3]);
            b
        };
        let bits: Vec<bool> = std::iter::repeat_n(one.clone(), 6).flatten().collect();
        let l = one.len();
        let lost: Vec<usize> = (0..6)
            .flat_map(|c| (0..12).map(move |k| c * l + 30 + c * 50 + k))
            .collect();
        let (f, n) = stream(&bits, &lost);
        let d = decode(&f, &n);
        assert_eq!(d[0].frames, 0);
        assert_eq!(d[0].info.as_ref().map(|i| i.id), Some(0xABCD));
        assert!(d[0].stacked_from.is_some_and(|k| k >= 2));
    }
}

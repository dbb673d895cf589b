//! OOTX data bits of each base station → its info block.

use super::Flash;
use lighthouse_lh1::{BaseStationInfo, OotxDecoder};

/// What one base-station slot sent over OOTX.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Station {
    /// Slot: 0 for the first flash of a window, 1 for the second.
    pub slot: u8,
    /// The first complete, CRC-checked info block.
    pub info: Option<BaseStationInfo>,
    /// Good OOTX frames.
    pub frames: u32,
    /// Broken OOTX frames (stuffing, CRC, length).
    pub bad_frames: u32,
    /// Flashes seen from this slot.
    pub flashes: u64,
}

/// Feeds each slot's flashes' data bits to an OOTX decoder.
pub fn decode(flashes: &[Flash]) -> Vec<Station> {
    let mut out: Vec<(Station, OotxDecoder)> = Vec::new();
    for f in flashes {
        let s = f.station as usize;
        while out.len() <= s {
            let slot = out.len() as u8;
            out.push((
                Station {
                    slot,
                    ..Default::default()
                },
                OotxDecoder::new(),
            ));
        }
        let (st, dec) = &mut out[s];
        st.flashes += 1;
        match dec.push(f.code.data) {
            None => {}
            Some(Ok(payload)) => match BaseStationInfo::from_payload(&payload) {
                Ok(info) => {
                    st.frames += 1;
                    st.info.get_or_insert(info);
                }
                Err(_) => st.bad_frames += 1,
            },
            Some(Err(_)) => st.bad_frames += 1,
        }
    }
    out.into_iter().map(|(s, _)| s).collect()
}

//! OOTX data bits of each base station → its info block.

use crate::Flash;
use lighthouse_lh1::{BaseStationInfo, OotxDecoder, Slot};

/// What one base-station slot sent over OOTX.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BaseStation {
    /// Which flash of a window is this station's.
    pub slot: Slot,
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
pub fn decode(flashes: &[Flash]) -> Vec<BaseStation> {
    let mut out: Vec<(BaseStation, OotxDecoder)> = Vec::new();
    for f in flashes {
        let s = f.slot.index();
        while out.len() <= s {
            let slot = Slot::from_index(out.len()).unwrap_or_default();
            out.push((
                BaseStation {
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

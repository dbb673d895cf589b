//! The inputs of `lighthouse stations`: each recording (or hits CSV) decoded to sweep angles of
//! the frame's sensors, with what its base stations said of themselves over OOTX.
//!
//! A recording is one *segment*: the object's poses are its own, so recordings of the object
//! put down in different places (or waved about separately) add views without being tied to
//! each other. What must agree across segments is which station is in which slot: a slot whose
//! OOTX id changes between recordings means the stations were swapped or replaced, and one
//! stations file cannot describe both.

use crate::io::hits_csv;
use anyhow::{bail, Context, Result};
use lighthouse_decode::decode_recording;
use lighthouse_geometry::track::Observation;
use lighthouse_lh1::{Fcal, Slot};
use std::path::{Path, PathBuf};

/// A station's OOTX id and factory calibration, when a full OOTX frame arrived.
pub type Ootx = Option<(u32, Fcal)>;

/// One recording's angles of the frame's sensors and its stations' OOTX data.
#[derive(Debug, Clone)]
pub struct Segment {
    pub file: PathBuf,
    /// Angles of the frame's sensors (`sensor` indexes the frame's sensors, `station` the slot).
    pub observations: Vec<Observation>,
    /// Per slot: the OOTX id and factory calibration, when a full OOTX frame arrived.
    pub ootx: [Ootx; 2],
    /// Sweep hits per slot, all channels (before keeping the frame's sensors).
    pub hits: [usize; 2],
}

/// Reads one input: a hits CSV when the name ends in `.csv` (angles from any source: no OOTX,
/// so no ids and ideal angles), else a recording of the capture board.
pub fn read(path: &Path, channels: &[u8]) -> Result<Segment> {
    let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut seg = Segment {
        file: path.to_path_buf(),
        observations: Vec::new(),
        ootx: [None; 2],
        hits: [0; 2],
    };
    let sensor = |c: u8| channels.iter().position(|&x| x == c);
    if is_csv {
        let text =
            String::from_utf8(bytes).map_err(|_| anyhow::anyhow!("{}: not UTF-8 text", path.display()))?;
        let rows = hits_csv::parse(&text, &path.display().to_string())?;
        // No window numbers in a hits CSV: a window is the 8.33 ms slot its time falls in.
        for r in rows {
            seg.hits[r.station.index()] += 1;
            if let Some(j) = sensor(r.channel) {
                seg.observations.push(Observation {
                    time: r.time,
                    window: (r.time / lighthouse_lh1::WINDOW_S).floor().max(0.0) as u64,
                    station: r.station.index(),
                    sensor: j,
                    axis: r.axis,
                    angle: r.angle,
                });
            }
        }
    } else {
        let d = decode_recording(&bytes);
        if let Some(why) = crate::io::recording::unusable(&d) {
            bail!("{}: {why}", path.display());
        }
        for b in &d.base_stations {
            if let Some(info) = &b.info {
                seg.ootx[b.slot.index()] = Some((info.id, info.fcal));
            }
        }
        for h in &d.hits {
            seg.hits[h.slot.index()] += 1;
            if let Some(j) = sensor(h.channel) {
                seg.observations.push(Observation {
                    time: h.time,
                    window: h.window,
                    station: h.slot.index(),
                    sensor: j,
                    axis: h.axis,
                    angle: h.angle,
                });
            }
        }
    }
    for slot in Slot::BOTH {
        if seg.hits[slot.index()] == 0 {
            bail!(
                "{}: only base station slot {} sweeps the object in this recording; `stations` needs both stations seen",
                path.display(),
                slot.other()
            );
        }
    }
    for slot in Slot::BOTH {
        if !seg.observations.iter().any(|o| o.station == slot.index()) {
            bail!(
                "{}: station slot {slot} sees none of the frame's sensors (channels {:?})",
                path.display(),
                channels
            );
        }
    }
    Ok(seg)
}

/// Per slot, the OOTX id and calibration common to every segment that has one; an error when
/// two segments disagree. Warnings (a slot without OOTX anywhere) are returned for the caller
/// to print.
pub fn common_ootx(segments: &[Segment]) -> Result<([Ootx; 2], Vec<String>)> {
    let mut out = [None; 2];
    let mut warnings = Vec::new();
    for slot in Slot::BOTH {
        let k = slot.index();
        let mut first: Option<(&Segment, (u32, Fcal))> = None;
        for s in segments {
            let Some(x) = s.ootx[k] else {
                continue;
            };
            match first {
                None => first = Some((s, x)),
                Some((f, y)) if y.0 != x.0 => bail!(
                    "station slot {slot} is 0x{:08X} in {} but 0x{:08X} in {}: the recordings are not of the same stations",
                    y.0,
                    f.file.display(),
                    x.0,
                    s.file.display()
                ),
                Some(_) => {}
            }
        }
        match first {
            Some((_, x)) => out[k] = Some(x),
            None => warnings.push(format!(
                "no OOTX data from station slot {slot} in any recording: its id is left out and its angles are taken as ideal (no factory calibration)"
            )),
        }
    }
    Ok((out, warnings))
}

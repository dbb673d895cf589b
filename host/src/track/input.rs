//! Where the angles come from, made one shape: a recording (`.lhs`, decoded here), a hits CSV
//! (angles from any source), or — in [`super::live`] — a serial port. Each gives sweep hits
//! (time, window, slot, channel, axis, angle) and whatever it knows of the base stations' OOTX
//! blocks (ids and factory calibrations; a hits CSV knows none).
//!
//! A hits CSV has no window numbers, and the estimators need them (the filter's common-mode
//! state is per window; the unfiltered pairing of θ and φ needs to know which windows follow
//! which). They are recovered from the angles themselves: a hit at angle `a` comes
//! `sweep_time(a)` after its window's sync flash, so `time − sweep_time(angle)` is the window's
//! start whatever the sensor, and windows are one nominal period apart. The numbering starts at
//! the first row's window; only differences and equality are used downstream, so this gives the
//! same grouping as the decoder's numbers (`decode --csv` then `track --hits` reproduces the
//! poses from the recording: `host/tests/track_inputs.rs`).

use crate::io::hits_csv;
use anyhow::{Context, Result};
use lighthouse_decode::{decode_recording, Decoded};
use lighthouse_lh1::{sweep_time, Axis, Fcal, Slot, WINDOW_S};
use std::path::Path;

/// One sweep angle, before the frame's channel map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleHit {
    pub time: f64,
    pub window: u64,
    pub slot: Slot,
    pub channel: u8,
    pub axis: Axis,
    pub angle: f64,
}

impl From<&lighthouse_decode::Hit> for AngleHit {
    fn from(h: &lighthouse_decode::Hit) -> Self {
        AngleHit {
            time: h.time,
            window: h.window,
            slot: h.slot,
            channel: h.channel,
            axis: h.axis,
            angle: h.angle,
        }
    }
}

/// A base station's OOTX identity, as the input says it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ootx {
    pub id: u32,
    pub fcal: Fcal,
}

/// The angles of a file input and what it says about the stations.
#[derive(Debug, Clone, PartialEq)]
pub struct Angles {
    /// In time order.
    pub hits: Vec<AngleHit>,
    /// Per slot.
    pub ootx: [Option<Ootx>; 2],
    /// What the input was, for reports (`recording FILE`, `hits CSV FILE`).
    pub source: String,
}

impl Angles {
    /// Hits per slot.
    pub fn per_slot(&self) -> [usize; 2] {
        let mut n = [0; 2];
        for h in &self.hits {
            n[h.slot.index()] += 1;
        }
        n
    }
}

/// The hits and OOTX blocks of a decoded recording.
pub fn from_decoded(d: &Decoded, source: String) -> Angles {
    let mut ootx = [None; 2];
    for b in &d.base_stations {
        if let Some(info) = &b.info {
            ootx[b.slot.index()] = Some(Ootx {
                id: info.id,
                fcal: info.fcal,
            });
        }
    }
    Angles {
        hits: d.hits.iter().map(AngleHit::from).collect(),
        ootx,
        source,
    }
}

/// Reads and decodes a recording; an unusable one (empty, not the wire format, no light) is an
/// error, as for `decode`.
pub fn from_recording(path: &Path) -> Result<Angles> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read recording {}", path.display()))?;
    let d = decode_recording(&bytes);
    if let Some(why) = crate::io::recording::unusable(&d) {
        anyhow::bail!("{}: {why}", path.display());
    }
    Ok(from_decoded(&d, format!("recording {}", path.display())))
}

/// Reads a hits CSV (strict: see [`crate::io::hits_csv`]); window numbers recovered from the
/// angles (module doc).
pub fn from_hits_csv(path: &Path) -> Result<Angles> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read hits CSV {}", path.display()))?;
    let rows = hits_csv::parse(&text, &path.display().to_string())?;
    if rows.is_empty() {
        anyhow::bail!("{}: no hits (only the header)", path.display());
    }
    Ok(Angles {
        hits: number_windows(&rows),
        ootx: [None; 2],
        source: format!("hits CSV {}", path.display()),
    })
}

/// Window numbers for hits that carry none (module doc). Counted from window to window, so a
/// rotor a little off 60 Hz does not drift the numbers over a long file: a hit whose window
/// start is within half a window of the current window's is in it; otherwise it opens the
/// window that many nominal periods later.
pub fn number_windows(rows: &[hits_csv::HitRow]) -> Vec<AngleHit> {
    let start = |r: &hits_csv::HitRow| r.time - sweep_time(r.angle, WINDOW_S);
    let mut current: Option<(u64, f64)> = None;
    rows.iter()
        .map(|r| {
            let s = start(r);
            let window = match current {
                Some((n, at)) if (s - at).abs() < WINDOW_S / 2.0 => n,
                Some((n, at)) => {
                    let k = ((s - at) / WINDOW_S).round().max(1.0) as u64;
                    current = Some((n + k, s));
                    n + k
                }
                None => {
                    current = Some((0, s));
                    0
                }
            };
            AngleHit {
                time: r.time,
                window,
                slot: r.station,
                channel: r.channel,
                axis: r.axis,
                angle: r.angle,
            }
        })
        .collect()
}

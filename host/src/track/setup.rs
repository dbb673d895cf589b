//! Which base stations a run uses, in which frame, with whose factory calibration.
//!
//! * Without a stations file: one station — `--station SLOT`, or the one whose sweeps hit the
//!   frame's sensors most — and poses in that station's frame C. Its factory calibration is the
//!   input's OOTX block (a recording's; a hits CSV has none, so its angles are taken as ideal).
//! * With a stations file: every station it lists, poses in its world frame W. A station's
//!   `id`, when given, must be the OOTX id the input reports for that slot (a stations file of
//!   another room, or slots swapped, would otherwise give confident wrong poses); its `fcal`,
//!   when given, overrides the OOTX values. Angles of a slot the file lacks are an error, not
//!   dropped: a half-described setup is a mistake the user should hear about.
//!
//! `--no-fcal` drops the factory calibration everywhere (to measure what it is worth).

use super::input::Ootx;
use super::TrackError;
use lighthouse_geometry::stations::StationsSpec;
use lighthouse_geometry::track::Station;
use lighthouse_lh1::{Fcal, Slot};

/// Where a station's factory calibration came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FcalSource {
    StationsFile,
    Ootx,
    /// None known (a hits CSV without a stations-file `fcal`), or `--no-fcal`.
    None,
}

/// The stations of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// Index = the estimators' station index.
    pub stations: Vec<Station>,
    pub slots: Vec<Slot>,
    pub ids: Vec<Option<u32>>,
    pub fcal_source: Vec<FcalSource>,
    /// `None`: W of a stations file; `Some(slot)`: that station's frame C.
    pub frame_of: Option<Slot>,
}

impl Setup {
    /// One station at the origin (its frame C is the output frame).
    pub fn single(slot: Slot, ootx: Option<Ootx>, use_fcal: bool) -> Setup {
        let fcal = ootx.map(|o| o.fcal).filter(|_| use_fcal);
        Setup {
            stations: vec![Station::reference(fcal)],
            slots: vec![slot],
            ids: vec![ootx.map(|o| o.id)],
            fcal_source: vec![if fcal.is_some() {
                FcalSource::Ootx
            } else {
                FcalSource::None
            }],
            frame_of: Some(slot),
        }
    }

    /// The stations of a stations file, checked against the input's OOTX ids (`file` names
    /// the stations file in errors, `input` the input).
    pub fn from_file(
        spec: &StationsSpec,
        ootx: &[Option<Ootx>; 2],
        use_fcal: bool,
        file: &str,
        input: &str,
    ) -> Result<Setup, TrackError> {
        let mut s = Setup {
            stations: Vec::new(),
            slots: Vec::new(),
            ids: Vec::new(),
            fcal_source: Vec::new(),
            frame_of: None,
        };
        for st in &spec.stations {
            let seen = ootx[st.slot.index()];
            check_id(file, input, st.slot, st.id, seen.map(|o| o.id))?;
            let (fcal, source): (Option<Fcal>, FcalSource) = match (use_fcal, st.fcal, seen) {
                (false, _, _) => (None, FcalSource::None),
                (true, Some(f), _) => (Some(f), FcalSource::StationsFile),
                (true, None, Some(o)) => (Some(o.fcal), FcalSource::Ootx),
                (true, None, None) => (None, FcalSource::None),
            };
            let mut station = Station::from_spec(st);
            station.fcal = fcal;
            s.stations.push(station);
            s.slots.push(st.slot);
            s.ids.push(st.id.or(seen.map(|o| o.id)));
            s.fcal_source.push(source);
        }
        Ok(s)
    }

    /// The estimators' index of a slot.
    pub fn index(&self, slot: Slot) -> Option<usize> {
        self.slots.iter().position(|&s| s == slot)
    }

    /// A late OOTX block (a live run): checks the id, and fills in the factory calibration
    /// where none was known. Returns whether a station changed.
    pub fn learn(
        &mut self,
        slot: Slot,
        o: Ootx,
        use_fcal: bool,
        file: &str,
        input: &str,
    ) -> Result<bool, TrackError> {
        let Some(i) = self.index(slot) else {
            return Ok(false);
        };
        if self.frame_of.is_none() {
            check_id(file, input, slot, self.ids[i], Some(o.id))?;
        }
        self.ids[i] = Some(o.id);
        if use_fcal && self.fcal_source[i] == FcalSource::None {
            self.stations[i].fcal = Some(o.fcal);
            self.fcal_source[i] = FcalSource::Ootx;
            return Ok(true);
        }
        Ok(false)
    }

    /// How reports name the output frame.
    pub fn frame_name(&self) -> String {
        match self.frame_of {
            Some(slot) => format!("C of the station in slot {slot}"),
            None => "W of the stations file".to_string(),
        }
    }
}

fn check_id(
    file: &str,
    input: &str,
    slot: Slot,
    want: Option<u32>,
    seen: Option<u32>,
) -> Result<(), TrackError> {
    match (want, seen) {
        (Some(w), Some(s)) if w != s => Err(TrackError::WrongId {
            file: file.to_string(),
            input: input.to_string(),
            slot,
            want: w,
            seen: s,
        }),
        _ => Ok(()),
    }
}

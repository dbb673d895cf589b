//! The base stations in one world frame W, as the stations file describes them
//! (`shared/spec/cli-and-files.md`, "Stations file").
//!
//! These types are the file's schema; reading and writing it is the host's business, checking
//! that the description makes sense is here: a rotation that is not a rotation would make every
//! pose in W silently wrong.
//!
//! The origin is a [`Point<W>`] and the rotation a [`Rotation<C, W>`] (`crate::frames`), so
//! `R_WC` cannot be applied the wrong way round; [`StationSpec::pose`] is the station's
//! [`CToW`]. In the file they stay `[x, y, z]` and the rotation's rows.

use crate::frames::{CToW, Point, Rotation, C, W};
use lighthouse_lh1::{Fcal, Slot};
use serde::{Deserialize, Serialize};

/// A stations file: one entry per base station.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationsSpec {
    #[serde(rename = "station", default)]
    pub stations: Vec<StationSpec>,
}

/// One base station's pose in W.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationSpec {
    /// Flash order in a window: 0 first, 1 second.
    pub slot: Slot,
    /// OOTX id; checked against the recording when present.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u32>,
    /// The station's optical centre in W, metres.
    pub origin: Point<W>,
    /// `R_WC` (by rows in the file): `p_W = R·p_C + origin`. Checked by
    /// [`StationsSpec::validate`], not on reading.
    pub rotation: Rotation<C, W>,
    /// Factory calibration; when absent the recording's OOTX values are used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fcal: Option<Fcal>,
}

/// What is wrong with a stations description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StationsError {
    #[error("no [[station]] entries")]
    Empty,
    #[error("slot {0} appears more than once")]
    DuplicateSlot(Slot),
    #[error("id 0x{0:08X} appears more than once")]
    DuplicateId(u32),
    #[error("station in slot {0}: {1} is not a finite number")]
    NotFinite(Slot, &'static str),
    #[error(
        "station in slot {slot}: the rotation is not a rotation (‖RᵀR − I‖ = {error:.1e}, det {det:.6}); \
         give R_WC by rows, orthonormal with determinant +1"
    )]
    NotRotation { slot: Slot, error: f64, det: f64 },
}

/// How far from orthonormal a rotation may be (rounding of hand-typed or printed values).
pub const ROTATION_TOLERANCE: f64 = 1e-6;

impl StationsSpec {
    /// Checks the rules: at least one station, unique slots and ids, finite values, proper
    /// rotations.
    pub fn validate(&self) -> Result<(), StationsError> {
        if self.stations.is_empty() {
            return Err(StationsError::Empty);
        }
        for (i, s) in self.stations.iter().enumerate() {
            let rest = &self.stations[i + 1..];
            if rest.iter().any(|o| o.slot == s.slot) {
                return Err(StationsError::DuplicateSlot(s.slot));
            }
            if let Some(id) = s.id {
                if rest.iter().any(|o| o.id == Some(id)) {
                    return Err(StationsError::DuplicateId(id));
                }
            }
            if !s.origin.is_finite() {
                return Err(StationsError::NotFinite(s.slot, "origin"));
            }
            let rows = s.rotation.rows();
            if !rows.iter().flatten().all(|x| x.is_finite()) {
                return Err(StationsError::NotFinite(s.slot, "rotation"));
            }
            let (error, det) = orthonormality(&rows);
            if error > ROTATION_TOLERANCE || det <= 0.0 {
                return Err(StationsError::NotRotation {
                    slot: s.slot,
                    error,
                    det,
                });
            }
        }
        Ok(())
    }

    /// The station in `slot`, if any.
    pub fn station(&self, slot: Slot) -> Option<&StationSpec> {
        self.stations.iter().find(|s| s.slot == slot)
    }
}

impl StationSpec {
    /// The station's pose in W: `p_W = R_WC p_C + origin` (meaningful once validated).
    pub fn pose(&self) -> CToW {
        CToW::new(self.rotation, self.origin.coords)
    }
}

/// `‖RᵀR − I‖` (Frobenius) and `det R`.
fn orthonormality(r: &[[f64; 3]; 3]) -> (f64, f64) {
    let mut e = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            let dot: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
            let want = if i == j { 1.0 } else { 0.0 };
            e += (dot - want) * (dot - want);
        }
    }
    let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    (e.sqrt(), det)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> StationsSpec {
        StationsSpec {
            stations: vec![
                StationSpec {
                    slot: Slot::First,
                    id: Some(0xF77E21F3),
                    origin: Point::origin(),
                    rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].into(),
                    fcal: None,
                },
                StationSpec {
                    slot: Slot::Second,
                    id: None,
                    origin: Point::new(1.0, 0.0, 2.0),
                    rotation: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]].into(),
                    fcal: Some(Fcal::default()),
                },
            ],
        }
    }

    #[test]
    fn rules() {
        assert_eq!(spec().validate(), Ok(()));
        let mut s = spec();
        s.stations[1].slot = Slot::First;
        assert_eq!(s.validate(), Err(StationsError::DuplicateSlot(Slot::First)));
        let mut s = spec();
        let mut rows = s.stations[1].rotation.rows();
        rows[0][0] = 0.1;
        s.stations[1].rotation = rows.into();
        assert!(matches!(s.validate(), Err(StationsError::NotRotation { .. })));
        let mut s = spec();
        // A reflection: orthonormal, determinant −1.
        let mut rows = s.stations[0].rotation.rows();
        rows[2][2] = -1.0;
        s.stations[0].rotation = rows.into();
        assert!(matches!(s.validate(), Err(StationsError::NotRotation { det, .. }) if det < 0.0));
        let mut s = spec();
        s.stations[0].origin.coords.y = f64::NAN;
        assert_eq!(s.validate(), Err(StationsError::NotFinite(Slot::First, "origin")));
        assert_eq!(
            StationsSpec { stations: vec![] }.validate(),
            Err(StationsError::Empty)
        );
        let second = spec().station(Slot::Second).unwrap().pose();
        assert_eq!(second.origin(), Point::new(1.0, 0.0, 2.0));
        // R_WC by rows: C's x axis is W's y axis.
        let x_c = crate::frames::Direction::<C>::new_unchecked(nalgebra::Vector3::x());
        assert_eq!(second.rotate(&x_c).coords, nalgebra::Vector3::y());
    }

    #[test]
    fn the_spec_example_parses() {
        let text = r#"
[[station]]
slot = 0
id = 0xF77E21F3
origin = [0.0, 0.0, 0.0]
rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
[station.fcal]
phase = [0.0228, 0.0291]
tilt = [-0.0095, -0.0079]
curve = [0.0023, 0.0021]
gibphase = [1.81, -1.18]
gibmag = [0.0206, -0.0123]
"#;
        let s: StationsSpec = toml::from_str(text).unwrap();
        assert_eq!(s.stations[0].id, Some(0xF77E21F3));
        assert_eq!(s.stations[0].fcal.unwrap().phase, [0.0228, 0.0291]);
        assert_eq!(s.validate(), Ok(()));
        let back: StationsSpec = toml::from_str(&toml::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }
}

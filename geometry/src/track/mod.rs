//! Tracking an object of known sensor positions with one or two base stations, and solving the
//! base stations' poses from such an object: the estimation core of `lighthouse track` and
//! `lighthouse stations`.
//!
//! Everything here works on **single sweep angles**, each at its own time, predicted by one
//! measurement model ([`model`]): the ideal angles of the sensor in the station's frame C, then
//! the station's factory calibration applied *forward* (`Fcal::distort`, the form the OOTX
//! values are defined in, `shared/spec/lighthouse-v1.md`). Nothing corrects measured angles
//! first or pairs a θ with a φ: a θ and the φ of the same sensor are 8.33 ms apart, which is
//! 4 mm at 0.5 m/s, and a model that takes each angle at its own time needs no compensation.
//!
//! * [`model`]: the predicted measured angle of one axis and its analytic Jacobian with respect
//!   to the object's error state (and to a station's pose); which sensors face a station.
//! * [`ekf`]: an error-state Kalman filter on pose and rates, updated by every angle (predict to
//!   its time, one scalar update), outliers gated by Mahalanobis distance — a window's angles
//!   screened against each other first — and counted per sensor, station and axis, the
//!   per-window common-mode angle error in the state.
//! * [`joint`]: one pose from the angles of several stations taken at one instant, by
//!   Gauss–Newton/LM on SO(3), robust to a grossly wrong angle; and the closed-form start in W.
//! * [`survey`]: the second station's pose in the first one's frame, jointly with the object's
//!   states (static, or moving with its rates, tied by a motion prior), the object states
//!   eliminated through their block-tridiagonal band.
//! * [`robust`]: the Huber weights and the residual scale the solvers share.
//! * [`synthetic`]: a deterministic moving object seen by two stations (tests and benches).
//!
//! Conventions, as everywhere in this crate: frame W is the world (by default the frame C of
//! station 0), frame B the object's. A station's pose is a [`CToW`] (`p_W = R_WC·p_C + origin`),
//! the object's a [`BToW`](crate::frames::BToW) (`x_W = R_WB·s_B + p_WB`), and the object's
//! sensors are [`Point<B>`]s, so that a sensor cannot be handed over in the wrong frame nor a
//! pose the wrong way round (`crate::frames`). Error states perturb positions additively in W
//! and rotations on the right, in the body's own frame: `R = R̂·exp([δθ]×)`. 6-vectors and 6×6
//! covariances are ordered position first, then rotation.

pub mod ekf;
pub mod joint;
pub mod model;
pub mod robust;
pub mod survey;
pub mod synthetic;

#[cfg(test)]
mod tests;

use crate::frames::{CToW, Point, Pose, B, C, W};
use crate::stations::StationSpec;
use lighthouse_lh1::{Axis, Fcal, Slot};
use nalgebra::Rotation3;

/// A base station in the world frame W, and its factory calibration (`None`: angles are taken
/// as ideal, and reports say so).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Station {
    /// `p_W = R_WC·p_C + origin`: the translation is the optical centre in W, metres.
    pub pose: CToW,
    pub fcal: Option<Fcal>,
}

impl Station {
    pub fn new(pose: CToW, fcal: Option<Fcal>) -> Self {
        Station { pose, fcal }
    }

    /// The station whose frame C is W.
    pub fn reference(fcal: Option<Fcal>) -> Self {
        Station::new(Pose::identity(), fcal)
    }

    /// From a stations-file entry (assumed validated: `StationsSpec::validate`). The rotation
    /// is projected onto SO(3), so printed values rounded to 1e-6 still make a rotation.
    pub fn from_spec(spec: &StationSpec) -> Self {
        let r = crate::so3::nearest_rotation(spec.rotation.matrix());
        Station::new(Pose::from_matrix_unchecked(r, spec.origin.coords), spec.fcal)
    }

    /// As a stations-file entry.
    pub fn to_spec(&self, slot: Slot, id: Option<u32>) -> StationSpec {
        StationSpec {
            slot,
            id,
            origin: self.pose.origin(),
            rotation: self.pose.rotation,
            fcal: self.fcal,
        }
    }

    /// A point of W in this station's frame C.
    pub fn to_station(&self, p_w: &Point<W>) -> Point<C> {
        self.pose.inverse_transform(p_w)
    }
}

/// One sweep angle: what a decoded `Hit` carries, with the station and sensor as indices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Seconds: when the sweep crossed the sensor (the centre of the hit).
    pub time: f64,
    /// The decoder's window number. Angles of one window share one sync flash and so one
    /// common-mode error; the filter and the survey use it to tell windows apart.
    pub window: u64,
    /// Index into the stations the solver was given (`Slot::index` for the usual two).
    pub station: usize,
    /// Index into the object's sensors.
    pub sensor: usize,
    pub axis: Axis,
    /// Radians, as measured (factory calibration not removed).
    pub angle: f64,
}

/// The centroid of the sensors: the point every solver here moves the object about, so that a
/// frame B whose origin lies far from the sensors (a leg tip, a CAD origin) does not couple its
/// rotation and translation.
pub(crate) fn centroid(object: &[Point<B>]) -> Point<B> {
    Point::mean(object).unwrap_or_default()
}

/// The Jacobian taking a pose error about the point `c_B` (position of that point in W, body
/// rotation) to the same error about frame B's origin: `δp_o = δp_c + R·[c]×·δθ`.
pub(crate) fn about_origin(rotation: &Rotation3<f64>, c: &Point<B>) -> nalgebra::Matrix6<f64> {
    let mut t = nalgebra::Matrix6::identity();
    let rc = rotation.matrix() * crate::so3::hat(&c.coords);
    t.fixed_view_mut::<3, 3>(0, 3).copy_from(&rc);
    t
}

/// Windows of one station at most this far apart (in window numbers) are adjacent: a θ window
/// and the φ window after it (1), or a φ window and the next cycle's θ (3 with two stations in
/// A/B, 1 with one). The unfiltered pairing of `lighthouse track` uses the same span.
pub const PAIR_SPAN: u64 = 3;

/// Per observation, whether the same station saw the same sensor on the other axis in an
/// adjacent window (at most [`PAIR_SPAN`] window numbers away, either side).
///
/// A sensor that one rotor's sweep reaches and the other's never does is at the edge of what
/// the station sees (shadowed for one rotor by the housing or the object), and its angle is
/// biased: on the real Vive tracker of `data/real/libsurvive-lh1` each station has such a
/// sensor, seen in θ only, its angles 220 and 320 µrad off the still pose (2σ and 9σ). A pose
/// per θ/φ pair cannot use it; an estimator that takes single angles (the filter, the survey)
/// must leave it out too, or its depth from one station — which rests on the sensors' angular
/// spread — moves by millimetres (1.7 mm at 2.3 m there) and disagrees with the per-pair poses.
pub fn paired(observations: &[Observation]) -> Vec<bool> {
    let seen: std::collections::HashSet<(usize, usize, usize, u64)> = observations
        .iter()
        .map(|o| (o.station, o.sensor, o.axis.index(), o.window))
        .collect();
    observations
        .iter()
        .map(|o| {
            let other = 1 - o.axis.index();
            (1..=PAIR_SPAN).any(|d| {
                seen.contains(&(o.station, o.sensor, other, o.window + d))
                    || (o.window >= d && seen.contains(&(o.station, o.sensor, other, o.window - d)))
            })
        })
        .collect()
}

//! An error-state Kalman filter on the object's pose and rates, updated by every sweep angle.
//!
//! **Why one angle at a time.** A station sweeps θ and φ in windows 8.33 ms apart, and a second
//! station sweeps in between. A pose per θ/φ pair treats angles 8 ms apart as simultaneous (4 mm
//! at 0.5 m/s) and needs motion compensation; a filter that predicts to each angle's own time
//! and updates with that one scalar needs none, uses a sensor that only one axis saw, and mixes
//! stations without pairing anything.
//!
//! **State.** Nominal: the position of the sensors' centroid in W (the point the object is
//! moved about, so rotation and translation decouple whatever frame B's origin), its rates,
//! `R_WB`, the body-frame angular rates, and the current window's common-mode angle error.
//! Error state: `δp, δv (, δa)` in W, `δθ, δω (, δα)` in B (`R = R̂·exp([δθ]×)`), `δb` — 13
//! entries, or 19 with accelerations ([`covariance`] has the layouts). Fixed-size nalgebra matrices
//! throughout, no allocation per angle.
//!
//! **Motion models.** [`MotionModel::ConstantVelocity`]: constant velocity and angular
//! velocity driven by white acceleration (W) and white angular acceleration (B) of densities
//! [`EkfOptions::acceleration_psd`], [`EkfOptions::angular_acceleration_psd`].
//! [`MotionModel::ConstantAcceleration`] (the default): one derivative more, driven by white
//! jerk. Why the second is the default: each direction of the position is seen by one window
//! in four (station 0's θ sees x, station 1's θ mostly depth, the φ windows y), i.e. once per
//! 33 ms cycle, and over a cycle a hand-held object's 2–3 m/s² and 5–10 rad/s² move it
//! `a·T²/2` ≈ 1.4 mm and 4 mrad off a constant-velocity prediction; the filter can only trade
//! that lag against noise. A constant-acceleration prediction misses by `jerk·T³/6` instead,
//! tens of micrometres. On the tests' 0.5 m/s, 90°/s path: 0.175 mm and 0.094° RMS against
//! 0.60–0.63 mm and 0.115° at the best constant-velocity tuning; it costs 19 error states
//! instead of 13 (the bench: ~1.6× the time per angle).
//!
//! **The common-mode state.** All angles of one window hang on one sync flash, whose detected
//! time scatters by 25–45 µrad on real recordings (`shared/spec/lighthouse-v1.md`). Treated as
//! independent noise, the eight angles of a window would be believed eight times over. The
//! state carries that window's error `b` (the predicted angle is `m(x) + b`); when an angle of a
//! new window arrives, `b` restarts at 0 with variance [`EkfOptions::window_sigma`]²,
//! uncorrelated with the rest. Within a window `b` absorbs the common part and the pose learns
//! from what the angles say differently; across windows the errors average out.
//!
//! **Gating.** An angle whose innovation `r` has `r²/S > gate²` (`S = H·P·Hᵀ + σ²`) is not used
//! and is counted per station, sensor and axis ([`Ekf::gate_counts`]): a sensor that one
//! station sees ~1 mrad off (a real tracker's) is ~20σ out and rejected every time, so it shows
//! as a sensor whose angles are nearly all gated, while normal angles (σ 20–60 µrad,
//! innovations within a few σ) pass the default 5σ gate. Angle by angle the outcome depends on
//! the order (a bad angle that comes first, while the state is uncertain, can pass and pull
//! the state after it); [`Ekf::update_window`] screens a window's angles against each other
//! first and is what a tracker should call. Each station's angle noise may differ
//! ([`Ekf::set_angle_sigma`]; the real recording's two stations: ~50 and ~110 µrad).
//!
//! **Covariance update.** The Joseph form `(I − KH)·P·(I − KH)ᵀ + K·σ²·Kᵀ`, expanded for the
//! scalar update to `P − K·uᵀ − u·Kᵀ + S·K·Kᵀ` (`u = P·Hᵀ`): valid for any gain, so an error in
//! K changes P only to second order, and O(n²). It is evaluated on the upper triangle and
//! mirrored, and the propagation mirrors what it changes, so P stays exactly symmetric; an
//! update that would leave a negative variance is refused ([`Skip::Numerical`]). The error is
//! injected into the nominal state after each update; the reset Jacobian `I − ½[δθ]×` of the
//! rotation block is left out (δθ per angle is below 10⁻⁴ rad once converged).
//!
//! **Lifecycle.** [`Ekf::initialise`] from a closed-form or joint pose (rates zero, with the
//! uncertainty of a hand-held object), best with the joint pose's covariance; a partial
//! cycle's single-station pose can be centimetres off, and its covariance says so (start from
//! a pose whose covariance is a few millimetres). [`Ekf::loss`] says when to start again: no
//! accepted angle for [`LossCriteria::max_silence`], a run of gated angles, or the pose
//! uncertainty beyond a limit. Angles must come in time order (within
//! [`EkfOptions::max_lag`]); the decoder hands them over by window, so sort each window.

pub mod covariance;
mod filter;

use super::{Observation, Station};
use crate::frames::{BToW, Point, B};
use filter::Filter;
use nalgebra::{Matrix6, Vector3};

/// How the object is assumed to move between angles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionModel {
    /// Constant velocity and angular velocity; white (angular) acceleration. 13 error states.
    ConstantVelocity,
    /// Constant acceleration and angular acceleration; white (angular) jerk. 19 error states.
    ConstantAcceleration,
}

/// The filter's tuning. The defaults are for a hand-held object (up to ~0.5 m/s and ~90°/s,
/// accelerations of a few m/s²) at 1–3 m from LH1 stations; each field says why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfOptions {
    pub model: MotionModel,
    /// Independent noise of one angle, radians, for every station until
    /// [`Ekf::set_angle_sigma`] says otherwise. Default 40 µrad (the simulator's noisy vectors
    /// 21 µrad, real station 0x0AA54F65 ~35–50 µrad); real station F77E21F3 needs ~110 µrad. Too
    /// low is the dangerous side: good angles are gated, and a track that gates everything
    /// only extrapolates (see [`LossCriteria::max_gated_run`]).
    pub angle_sigma: f64,
    /// Common-mode error of one window's angles, radians. Default 35 µrad (25–45 µrad measured
    /// per window on the real recording). 0 turns the state off.
    pub window_sigma: f64,
    /// Constant velocity: density of the white acceleration (m²/s³) and of the white angular
    /// acceleration in B (rad²/s³). Defaults 0.1 and 1: on the tests' 0.5 m/s, 90°/s path
    /// (`tuning`) the position error is smallest at 0.03–0.1 (0.60–0.63 mm), the rotation's at
    /// ~1 (0.115°), and NEES is 4–6; ten times more follows sudden starts faster and doubles
    /// the error.
    pub acceleration_psd: f64,
    pub angular_acceleration_psd: f64,
    /// Constant acceleration: density of the white jerk (m²/s⁵) and angular jerk (rad²/s⁵).
    /// Defaults 10 and 100: on the same path the errors are flat from 3 to 10 (0.17–0.18 mm,
    /// 0.094–0.095°; NEES 4.7–5.9) and grow slowly above (30: 0.21 mm; 100: 0.34 mm); a
    /// hand-held object's jerks of 5–15 m/s³ and 20–40 rad/s³ are within the defaults'
    /// reach over the ~0.2 s the filter remembers.
    pub jerk_psd: f64,
    pub angular_jerk_psd: f64,
    /// Mahalanobis distance (in σ of the innovation) beyond which an angle is gated. Default 5.
    pub gate: f64,
    /// [`Ekf::update_window`]: an angle whose innovation against the prior and the window's
    /// other angles is beyond this many σ is an outlier. Default 5.
    pub window_gate: f64,
    /// Initial uncertainty of the position (m) and the rotation (rad) when
    /// [`Ekf::initialise`] gets no covariance. Defaults 5 mm and 10 mrad: a single-station
    /// closed-form pose at 2–3 m from a θ/φ window pair 8 ms apart while moving.
    pub initial_position_sigma: f64,
    pub initial_rotation_sigma: f64,
    /// Initial uncertainty of the rates, which start at zero: 0.5 m/s and 90°/s, what a
    /// hand-held object may be doing; 3 m/s² and 10 rad/s² for the accelerations.
    pub initial_velocity_sigma: f64,
    pub initial_angular_velocity_sigma: f64,
    pub initial_acceleration_sigma: f64,
    pub initial_angular_acceleration_sigma: f64,
    /// An angle up to this much older than the filter's time is taken at the filter's time
    /// (hits of one window handed over out of order); older ones are refused. Default 50 µs
    /// (25 µm at 0.5 m/s).
    pub max_lag: f64,
}

impl Default for EkfOptions {
    fn default() -> Self {
        EkfOptions {
            model: MotionModel::ConstantAcceleration,
            angle_sigma: 40e-6,
            window_sigma: 35e-6,
            acceleration_psd: 0.1,
            angular_acceleration_psd: 1.0,
            jerk_psd: 10.0,
            angular_jerk_psd: 100.0,
            gate: 5.0,
            window_gate: 5.0,
            initial_position_sigma: 5e-3,
            initial_rotation_sigma: 10e-3,
            initial_velocity_sigma: 0.5,
            initial_angular_velocity_sigma: 90f64.to_radians(),
            initial_acceleration_sigma: 3.0,
            initial_angular_acceleration_sigma: 10.0,
            max_lag: 50e-6,
        }
    }
}

/// When the caller should give up on the track and initialise again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossCriteria {
    /// Seconds without an accepted angle. Default 0.2 s (six A/B cycles).
    pub max_silence: f64,
    /// RMS radius of the position uncertainty (`√trace` of its 3×3 covariance), metres.
    /// Default 20 mm.
    pub max_position_sigma: f64,
    /// The same for the rotation, radians. Default 5°.
    pub max_rotation_sigma: f64,
    /// Angles gated in a row. Default 24 (three windows): a bad sensor gates only its own
    /// angles, a diverged track gates everything — and then only extrapolates, so this trips
    /// well before the silence does.
    pub max_gated_run: usize,
}

impl Default for LossCriteria {
    fn default() -> Self {
        LossCriteria {
            max_silence: 0.2,
            max_position_sigma: 0.02,
            max_rotation_sigma: 5f64.to_radians(),
            max_gated_run: 24,
        }
    }
}

/// Why the track is lost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Loss {
    NotInitialised,
    /// No angle accepted for this many seconds.
    Silent(f64),
    /// The pose uncertainty (position m, rotation rad, as in [`LossCriteria`]) is too large.
    Uncertain {
        position: f64,
        rotation: f64,
    },
    /// This many angles in a row were gated.
    Rejecting(usize),
}

/// What became of one angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Update {
    /// Used. `residual`: measured minus predicted (radians, before the update); `distance`: its
    /// Mahalanobis distance `|r|/√S`.
    Accepted { residual: f64, distance: f64 },
    /// Not used: beyond the gate.
    Gated { residual: f64, distance: f64 },
    /// Not used, for a reason that is not the angle's value.
    Skipped(Skip),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Skip {
    NotInitialised,
    /// Older than the filter's time by more than [`EkfOptions::max_lag`].
    OutOfOrder,
    UnknownStation,
    UnknownSensor,
    NotFinite,
    /// The predicted sensor position is behind the station.
    Behind,
    /// The update would have made a variance negative (refused, state unchanged).
    Numerical,
}

/// What became of one window's angles ([`Ekf::update_window`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WindowUpdate {
    pub accepted: usize,
    /// Beyond the Mahalanobis gate.
    pub gated: usize,
    /// Out of line with the window's other angles (counted as gated in [`GateCount`] too).
    pub outliers: usize,
    pub skipped: usize,
}

/// A window needs this many angles to screen them against each other.
pub const MIN_CONSENSUS: usize = 4;

/// Angles of one sensor from one station, used and gated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GateCount {
    pub accepted: u64,
    pub gated: u64,
}

impl GateCount {
    /// Gated over all (0 with no angles).
    pub fn gated_fraction(&self) -> f64 {
        let n = self.accepted + self.gated;
        if n == 0 {
            0.0
        } else {
            self.gated as f64 / n as f64
        }
    }
}

/// The filter (see the module documentation), of either motion model.
#[derive(Debug, Clone)]
pub struct Ekf(Inner);

// One filter per track, updated per angle: inline, not boxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Inner {
    Velocity(Filter<13>),
    Acceleration(Filter<19>),
}

macro_rules! each {
    ($self:expr, $f:ident => $e:expr) => {
        match $self {
            Inner::Velocity($f) => $e,
            Inner::Acceleration($f) => $e,
        }
    };
}

impl Ekf {
    /// A filter for an object with these sensors (frame B) seen by these stations (in W).
    pub fn new(object: &[Point<B>], stations: &[Station], options: EkfOptions) -> Self {
        Ekf(match options.model {
            MotionModel::ConstantVelocity => Inner::Velocity(Filter::new(object, stations, options)),
            MotionModel::ConstantAcceleration => Inner::Acceleration(Filter::new(object, stations, options)),
        })
    }

    pub fn options(&self) -> &EkfOptions {
        each!(&self.0, f => &f.options)
    }

    /// (Re)starts the track at `pose` (frame B's origin in W) at `time`, rates zero. The
    /// covariance of `pose` (δp in W, δθ in B, about the origin) defaults to the options'
    /// initial sigmas. Gate counts are kept: they describe the sensors, not the track.
    pub fn initialise(&mut self, time: f64, pose: &BToW, covariance: Option<&Matrix6<f64>>) {
        each!(&mut self.0, f => f.initialise(time, pose, covariance))
    }

    pub fn is_initialised(&self) -> bool {
        each!(&self.0, f => f.initialised)
    }

    /// The time of the state (the last angle's, or the last [`Ekf::predict`]).
    pub fn time(&self) -> f64 {
        each!(&self.0, f => f.time)
    }

    /// The pose of frame B in W.
    pub fn pose(&self) -> BToW {
        each!(&self.0, f => f.pose())
    }

    /// The 6×6 covariance of [`Ekf::pose`]: δp of frame B's origin in W, then δθ in B.
    pub fn pose_covariance(&self) -> Matrix6<f64> {
        each!(&self.0, f => f.pose_covariance())
    }

    /// The velocity of frame B's origin in W (m/s).
    pub fn velocity(&self) -> Vector3<f64> {
        each!(&self.0, f => f.velocity())
    }

    /// The angular velocity in B (rad/s).
    pub fn angular_velocity(&self) -> Vector3<f64> {
        each!(&self.0, f => f.angular_velocity)
    }

    /// The pose and its covariance extrapolated to `time` (the state is not changed).
    pub fn pose_at(&self, time: f64) -> (BToW, Matrix6<f64>) {
        each!(&self.0, f => {
            let mut g = f.clone_state();
            g.predict(time);
            (g.pose(), g.pose_covariance())
        })
    }

    /// Sets the angle noise of one station's angles (radians; the options' `angle_sigma` until
    /// then). Stations differ: on the real recording one station's residuals are ~50 µrad RMS,
    /// the other's ~110 µrad (per-sensor offsets that no pose removes); the survey's
    /// `SurveySolution::rms` per station is a good value.
    pub fn set_angle_sigma(&mut self, station: usize, sigma: f64) {
        each!(&mut self.0, f => if let Some(v) = f.variance.get_mut(station) { *v = sigma * sigma })
    }

    /// The angles of one sensor from one station, used and gated so far.
    pub fn gate_count(&self, station: usize, sensor: usize) -> GateCount {
        let [a, b] = self.gate_counts(station, sensor);
        GateCount {
            accepted: a.accepted + b.accepted,
            gated: a.gated + b.gated,
        }
    }

    /// The same per axis (`[θ, φ]`): a sensor may be off on one axis only (the real tracker's
    /// is 1.2 mrad off in φ, 0.3 mrad in θ).
    pub fn gate_counts(&self, station: usize, sensor: usize) -> [GateCount; 2] {
        each!(&self.0, f => f.counts.get(station * f.object.len() + sensor).copied().unwrap_or_default())
    }

    /// Whether the track should be given up at time `now` (see [`LossCriteria`]).
    pub fn loss(&self, now: f64, criteria: &LossCriteria) -> Option<Loss> {
        let (initialised, last, time, run) =
            each!(&self.0, f => (f.initialised, f.last_accepted, f.time, f.gated_run));
        if !initialised {
            return Some(Loss::NotInitialised);
        }
        if run > criteria.max_gated_run {
            return Some(Loss::Rejecting(run));
        }
        let silent = now - last;
        if silent > criteria.max_silence {
            return Some(Loss::Silent(silent));
        }
        let c = if now > time {
            self.pose_at(now).1
        } else {
            self.pose_covariance()
        };
        let position = c.fixed_view::<3, 3>(0, 0).trace().max(0.0).sqrt();
        let rotation = c.fixed_view::<3, 3>(3, 3).trace().max(0.0).sqrt();
        (position > criteria.max_position_sigma || rotation > criteria.max_rotation_sigma)
            .then_some(Loss::Uncertain { position, rotation })
    }

    /// Moves the state to `time` with the motion model (nothing happens for an earlier time).
    pub fn predict(&mut self, time: f64) {
        each!(&mut self.0, f => f.predict(time))
    }

    /// Predicts to the angle's time and updates with it (see [`Update`]).
    #[inline]
    pub fn update(&mut self, obs: &Observation) -> Update {
        each!(&mut self.0, f => f.update(obs))
    }

    /// All angles of one window (one station's sweep; any order), screened against each other
    /// before any of them updates, then updated one by one at their own times as
    /// [`Ekf::update`].
    ///
    /// The screen: with the window's innovations `r` and their joint covariance
    /// `S = H·P·Hᵀ + R` (the window state included), angle `a`'s innovation against the prior
    /// and all the window's other angles is `t_a = (S⁻¹r)_a / √(S⁻¹)_aa` σ (leave-one-out);
    /// the worst angle is dropped while `|t_a|` exceeds [`EkfOptions::window_gate`], keeping at
    /// least [`MIN_CONSENSUS`] − 1.
    ///
    /// Why: gating angle by angle depends on the order. On the real tracker the sensor that is
    /// 1.2 mrad off in φ is the first of its window; right after a start, while the state is
    /// uncertain, it passes the gate, the state follows it, and the good angles after it are
    /// gated — window after window. Against the window's other angles it stands out whatever
    /// the order and however uncertain the state. Costs one more model evaluation per angle
    /// and an `m × m` Cholesky per window (a window of fewer than [`MIN_CONSENSUS`] angles
    /// is updated as it comes).
    pub fn update_window(&mut self, window: &[Observation]) -> WindowUpdate {
        let gate = self.options().window_gate;
        each!(&mut self.0, f => f.update_window(window, gate, |_, _| {}))
    }

    /// [`Ekf::update_window`], telling `each` what became of every angle (its index in
    /// `window`, and the [`Update`]; an angle the screen dropped is `Gated` with its
    /// leave-one-out residual and distance): what a tracker needs for per-sensor residuals.
    pub fn update_window_each(
        &mut self,
        window: &[Observation],
        each: impl FnMut(usize, Update),
    ) -> WindowUpdate {
        let gate = self.options().window_gate;
        each!(&mut self.0, f => f.update_window(window, gate, each))
    }

    /// Multiplies the motion model's process noise densities (both models' translational
    /// and rotational ones) by `factor` from now on: a copy of a hand-held track made a
    /// near-still one (the tracker's multiple-model selection, `lighthouse track`).
    pub fn scale_process_noise(&mut self, factor: f64) {
        each!(&mut self.0, f => {
            let o = &mut f.options;
            o.acceleration_psd *= factor;
            o.angular_acceleration_psd *= factor;
            o.jerk_psd *= factor;
            o.angular_jerk_psd *= factor;
        })
    }

    /// The current angle noise of one station's angles (radians).
    pub fn angle_sigma(&self, station: usize) -> Option<f64> {
        each!(&self.0, f => f.variance.get(station).map(|v| v.sqrt()))
    }
}

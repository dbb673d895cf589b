//! `--filter ekf` (the default): the error-state Kalman filter of
//! `lighthouse_geometry::track::ekf`, driven window by window, started and restarted from a
//! joint pose.
//!
//! **Updates.** Each window's angles go to `Ekf::update_window`: screened against each other
//! (a sensor one station sees ~1 mrad off stands out against the window's others whatever the
//! order), then each angle predicted to its own time and used alone. Nothing is paired, so
//! motion needs no compensation.
//!
//! **Poses.** One per window that had an accepted angle, at the time of the window's last angle
//! (the filter's time), with the filter's 6×6 covariance; `sensors` counts the window's
//! accepted angles, `rms` is their innovations' RMS, `stations` the slots with an accepted
//! angle in the last A/B cycle ([`CYCLE`]). Per window rather than per cycle: the filter's
//! state is current after every window, and a consumer that wants 30 Hz can take every fourth.
//!
//! **Start and restart.** While there is no track the last [`START_WINDOWS`] windows per
//! station are kept; after each new window, the closed-form pose of a station with four
//! sensors seen on both axes starts `joint_pose` over the kept windows (all stations), and the
//! filter starts from that pose and covariance when its position σ is below [`START_SIGMA`].
//! `Ekf::loss` (silence, a run of gated angles, a covariance grown too large) ends a track; the
//! next start is counted as a restart.
//!
//! **Angle noise.** One σ for every station's angles: [`EkfOptions::angle_sigma`] (40 µrad) or
//! `--angle-sigma`. Learning it per station from the innovations was tried and dropped: the
//! innovations' mean square, less the state's part `H·P·Hᵀ`, drifts to any floor on the
//! simulated wand (the process noise makes `H·P·Hᵀ` conservative); the mean square itself
//! grows with every outlier it lets in until a sensor ~1 mrad off passes the gate.

use super::stats::Stats;
use super::TrackedPose;
use lighthouse_geometry::track::ekf::{Ekf, EkfOptions, LossCriteria, Update};
use lighthouse_geometry::track::joint::{closed_form_pose, joint_pose, JointOptions};
use lighthouse_geometry::track::{Observation, Station};
use lighthouse_lh1::WINDOW_S;
use nalgebra::Vector3;
use std::collections::VecDeque;

/// A start needs a joint pose whose position is known to this (√trace, metres): a partial
/// cycle's single-station pose can be centimetres off and says so in its covariance.
pub const START_SIGMA: f64 = 5e-3;
/// Windows per station kept for a start: one θ and one φ.
pub const START_WINDOWS: usize = 2;
/// One A/B cycle (four windows), for the `stations` column.
pub const CYCLE: f64 = 4.0 * WINDOW_S;

/// The filtered estimator (module doc).
#[derive(Debug, Clone)]
pub struct Filtered {
    ekf: Ekf,
    object: Vec<Vector3<f64>>,
    stations: Vec<Station>,
    criteria: LossCriteria,
    tracking: bool,
    kept: VecDeque<Vec<Observation>>,
    last_accepted: Vec<f64>,
    pub stats: Stats,
}

impl Filtered {
    pub fn new(
        object: &[Vector3<f64>],
        stations: &[Station],
        options: EkfOptions,
        criteria: LossCriteria,
        fixed_sigma: Option<f64>,
    ) -> Self {
        let options = EkfOptions {
            angle_sigma: fixed_sigma.unwrap_or(options.angle_sigma),
            ..options
        };
        Filtered {
            ekf: Ekf::new(object, stations, options),
            object: object.to_vec(),
            stations: stations.to_vec(),
            criteria,
            tracking: false,
            kept: VecDeque::new(),
            last_accepted: vec![f64::NEG_INFINITY; stations.len()],
            stats: Stats::new(stations.len(), object.len()),
        }
    }

    /// The angle noise per station now (radians).
    pub fn angle_sigmas(&self) -> Vec<f64> {
        (0..self.stations.len())
            .map(|s| self.ekf.angle_sigma(s).unwrap_or(f64::NAN))
            .collect()
    }

    /// One station's window, in time order with the others.
    pub fn push(&mut self, window: &[Observation], out: &mut Vec<TrackedPose>) {
        let Some(first) = window.first() else { return };
        if first.station >= self.stations.len() {
            return;
        }
        let now = window.iter().map(|o| o.time).fold(f64::INFINITY, f64::min);
        if self.tracking && self.ekf.loss(now, &self.criteria).is_some() {
            self.tracking = false;
            self.stats.restarts += 1;
            self.kept.clear();
        }
        if !self.tracking {
            self.kept.push_back(window.to_vec());
            let per_station = START_WINDOWS * self.stations.len();
            while self.kept.len() > per_station {
                self.kept.pop_front();
            }
            self.start();
            return;
        }
        let Filtered { ekf, stats, .. } = self;
        let mut sum_sq = 0.0;
        let mut accepted = 0usize;
        let u = ekf.update_window_each(window, |i, up| {
            let o = &window[i];
            match up {
                Update::Accepted { residual, .. } => {
                    stats.used(o.station, o.sensor, o.axis.index(), residual);
                    sum_sq += residual * residual;
                    accepted += 1;
                }
                Update::Gated { .. } => stats.gated(o.station, o.sensor, o.axis.index()),
                Update::Skipped(_) => {}
            }
        });
        if u.accepted == 0 {
            return;
        }
        let t = self.ekf.time();
        self.last_accepted[first.station] = t;
        let stations: Vec<usize> = (0..self.stations.len())
            .filter(|&s| t - self.last_accepted[s] < CYCLE)
            .collect();
        out.push(TrackedPose {
            time: t,
            pose: self.ekf.pose(),
            covariance: self.ekf.pose_covariance(),
            stations,
            sensors: accepted,
            rms: (sum_sq / accepted as f64).sqrt(),
        });
    }

    /// Nothing is held back.
    pub fn finish(&mut self, _out: &mut Vec<TrackedPose>) {}

    /// Tries to start the track from the kept windows (module doc).
    fn start(&mut self) {
        let obs: Vec<Observation> = self.kept.iter().flatten().copied().collect();
        let Some(t) = obs.iter().map(|o| o.time).reduce(f64::max) else {
            return;
        };
        let Some(start) =
            (0..self.stations.len()).find_map(|s| closed_form_pose(&self.object, &self.stations, s, &obs))
        else {
            return;
        };
        let sigma = self.angle_sigmas().into_iter().fold(0.0f64, f64::max);
        let options = JointOptions {
            sigma,
            ..JointOptions::default()
        };
        let Ok(j) = joint_pose(&self.object, &self.stations, &obs, &start, &options) else {
            return;
        };
        if j.covariance.fixed_view::<3, 3>(0, 0).trace().sqrt() > START_SIGMA {
            return;
        }
        self.ekf.initialise(t, &j.pose, None);
        self.tracking = true;
        self.kept.clear();
    }
}

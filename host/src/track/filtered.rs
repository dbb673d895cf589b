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
//! filter starts from that pose when its position σ is below the loss criterion's (a partial
//! cycle's single-station pose can be centimetres off, and says so), with that covariance plus
//! the options' initial uncertainty (see `start`).
//! `Ekf::loss` (silence, a run of gated angles, a covariance grown too large), asked from the
//! [`GRACE`]th window after a start on, ends a track; the next start is counted as a restart.
//!
//! **Counts.** The summary's residuals and gate counts are those of a settled track: the
//! first [`GRACE`] windows after each start are left out (their innovations are the start's
//! error, not the angles'; on the real tracker they made the RMS 530 µrad instead of 90).
//!
//! **Angle noise.** Stations differ (the real recording's: ~35 and ~90 µrad post-fit), and a
//! σ set too low gates good angles while one set too high lets a sensor a few hundred µrad off
//! pull the pose. So by default each station's σ is learnt from post-fit residuals: the
//! unfiltered single-station solver ([`Unfiltered`]) runs alongside on the same windows, and
//! its robust scale of each station's recent residuals (`stats::NoiseScale`: `1.4826 × median
//! |r|`, blind to the few angles of a bad sensor) is the filter's σ for that station (the
//! options' σ until 50 residuals are in). It costs one small least-squares solve per θ/φ pair.
//! The filter's own innovations were tried and dropped: sequential innovations shrink within
//! a window as the state fits it (their scale drifts to any floor on the simulated wand), and
//! on the real still tracker they carry the state's wander (twice the post-fit residual).
//! `--angle-sigma` fixes σ instead.

use super::stats::Stats;
use super::unfiltered::Unfiltered;
use super::TrackedPose;
use lighthouse_geometry::track::ekf::{Ekf, EkfOptions, LossCriteria, Update};
use lighthouse_geometry::track::joint::{closed_form_pose, joint_pose, JointOptions};
use lighthouse_geometry::track::{Observation, Station};
use lighthouse_lh1::WINDOW_S;
use nalgebra::Vector3;
use std::collections::VecDeque;

/// Windows per station kept for a start: one θ and one φ.
pub const START_WINDOWS: usize = 2;
/// Windows after a start before `Ekf::loss` is asked: a fresh track's rates are uncertain by
/// a hand's speed (0.5 m/s), so with one station of an A/B pair (a θ/φ pair every 33 ms) the
/// predicted position's σ passes the loss criterion's 20 mm before the first update; a few
/// windows of updates bring it to millimetres.
pub const GRACE: usize = 8;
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
    /// Windows since the start.
    windows: usize,
    kept: VecDeque<Vec<Observation>>,
    last_accepted: Vec<f64>,
    pub stats: Stats,
    /// The unfiltered single-station solver run alongside, for its post-fit residuals: the
    /// learnt σ (module doc).
    noise: Option<Box<Unfiltered>>,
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
            windows: 0,
            kept: VecDeque::new(),
            last_accepted: vec![f64::NEG_INFINITY; stations.len()],
            stats: Stats::new(stations.len(), object.len()),
            noise: fixed_sigma.is_none().then(|| {
                Box::new(Unfiltered::new(
                    object,
                    stations,
                    false,
                    JointOptions {
                        sigma: options.angle_sigma,
                        ..JointOptions::default()
                    },
                    None,
                ))
            }),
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
        if let Some(n) = self.noise.as_mut() {
            let mut discard = Vec::new();
            n.push(window, &mut discard);
            if let Some(sigma) = n.sigma(first.station) {
                self.ekf.set_angle_sigma(first.station, sigma);
            }
        }
        let now = window.iter().map(|o| o.time).fold(f64::INFINITY, f64::min);
        if self.tracking && self.windows > GRACE && self.ekf.loss(now, &self.criteria).is_some() {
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
        self.windows += 1;
        let settled = self.windows > GRACE;
        let Filtered { ekf, stats, .. } = self;
        let mut sum_sq = 0.0;
        let mut accepted = 0usize;
        let u = ekf.update_window_each(window, |i, up| {
            let o = &window[i];
            match up {
                Update::Accepted { residual, .. } => {
                    if settled {
                        stats.used(o.station, o.sensor, o.axis.index(), residual);
                    }
                    sum_sq += residual * residual;
                    accepted += 1;
                }
                Update::Gated { .. } => {
                    if settled {
                        stats.gated(o.station, o.sensor, o.axis.index());
                    }
                }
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
        if j.covariance.fixed_view::<3, 3>(0, 0).trace().sqrt() > self.criteria.max_position_sigma {
            return;
        }
        // The joint pose treats the kept windows (up to a cycle, 33 ms) as one instant; a
        // moving object has moved millimetres meanwhile, which its covariance does not know.
        // The options' initial uncertainty is added for that: started from the joint
        // covariance alone, the filter trusted a pose 16 mm off on the wand and took a second
        // to recover (RMS 11 mm in that second, against 0.8 mm so).
        let o = self.ekf.options();
        let (p, r) = (o.initial_position_sigma.powi(2), o.initial_rotation_sigma.powi(2));
        let cov = j.covariance + nalgebra::Matrix6::from_diagonal(&nalgebra::Vector6::new(p, p, p, r, r, r));
        self.ekf.initialise(t, &j.pose, Some(&cov));
        self.tracking = true;
        self.windows = 0;
        self.kept.clear();
    }
}

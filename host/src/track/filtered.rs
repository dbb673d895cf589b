//! `--filter ekf` (the default): the error-state Kalman filter of
//! `lighthouse_geometry::track::ekf`, driven window by window, started and restarted from a
//! joint pose.
//!
//! **Updates.** Each window's angles go to `Ekf::update_window`: screened against each other
//! (a sensor one station sees ~1 mrad off stands out against the window's others whatever the
//! order), then each angle predicted to its own time and used alone. Nothing is paired, so
//! motion needs no compensation.
//!
//! **Pairing rule.** A sensor's angle is used only when the station's last window of the other
//! axis (within [`PAIR_SPAN`] window numbers) saw that sensor and did not reject it; without
//! such a window (the first, after a loss) every angle is used. It is the single-angle form
//! of what a θ/φ sample needs (`lighthouse_geometry::track::paired`): a sensor one rotor's
//! sweep reaches and the other's never does is at the edge of the station's view and its
//! angle is biased (on the real tracker one such sensor per station, 220 and 320 µrad off),
//! and a sensor rejected on one axis is suspect on the other (the real tracker's sensor that
//! is 1 mrad off in φ is 0.23 mrad off in θ, which passes the gate). From one station each
//! window sees one axis, so such an angle moves the depth in every θ window and not in the φ
//! windows: the state saw-toothed between the two (static σ 1.3 and 2.0 mm).
//!
//! **Two motion models, selected by their evidence.** The options' model (for a hand-held
//! object) forgets within a cycle or two, so a still object's pose is about as noisy as one
//! window's, whose depth from one station rests on one axis' spread of the sensors. A copy of
//! the filter with [`STILL_NOISE`] times the process noise (a near-still object) runs on the
//! same angles. Each window adds to the evidence `E` the log-likelihood of its innovations
//! under the still copy minus that under the hand-held filter (`−½d² − ln √S` per angle, `d`
//! capped at the gate for an angle not used), `E` forgotten over [`EVIDENCE_TIME`]. When `E`
//! falls to 0 the still copy restarts from the hand-held filter's state (`E = 0`); the still
//! copy's pose is given while `E` exceeds [`STILL_EVIDENCE`] nats (a likelihood ratio of e³⁰,
//! decisive by any standard). Measured: a still tracker's `E` settles at 90–130 (one or two
//! stations), a hand-held object's stays below 16 (the simulated wand, 30 s), so a still
//! object gets the long memory and a moving one never pays for it. Nor does it pay in time:
//! the still copy runs only while the hand-held filter's rates are below [`STILL_SPEED`] and
//! [`STILL_RATE`] (or its evidence is positive), since an object moving faster cannot gather
//! evidence for a model that holds it still; it restarts from the hand-held state when it
//! runs again. Loss is judged on the
//! hand-held filter; the counts and the pairing rule follow the model whose pose is given.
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
//! options' σ until 50 residuals are in). Until then the solver sees every window; after, one
//! block of [`NOISE_BLOCK`] windows in [`NOISE_EVERY`] (two whole A/B cycles, so its θ/φ
//! pairs and their θ interpolation are intact), one every two seconds: a station's noise
//! changes over seconds, not windows, and the solves cost four times the filter itself when
//! run on every pair. The start matters: a σ far too low for seconds (the options' 40 µrad
//! against the real recording's ~110) gates a good but biased sensor window after window, and
//! the pairing rule then keeps it out for good.
//! The filter's own innovations were tried and dropped: sequential innovations shrink within
//! a window as the state fits it (their scale drifts to any floor on the simulated wand), and
//! on the real still tracker they carry the state's wander (twice the post-fit residual).
//! `--angle-sigma` fixes σ instead.

use super::stats::Stats;

/// The σ-learning solver sees blocks of this many consecutive windows (module doc) …
const NOISE_BLOCK: u64 = 8;
/// … one block in this many.
const NOISE_EVERY: u64 = 32;
use super::unfiltered::Unfiltered;
use super::TrackedPose;
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::track::ekf::{Ekf, EkfOptions, LossCriteria, Update};
use lighthouse_geometry::track::joint::{closed_form_pose, joint_pose, JointOptions};
use lighthouse_geometry::track::{Observation, Station, PAIR_SPAN};
use lighthouse_lh1::WINDOW_S;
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
/// The near-still model's process noise densities relative to the options' (module doc).
pub const STILL_NOISE: f64 = 1e-6;
/// Seconds over which the two models' evidence is remembered (module doc).
pub const EVIDENCE_TIME: f64 = 0.5;
/// The evidence (natural log of the likelihood ratio) above which the near-still model's pose
/// is given (module doc).
pub const STILL_EVIDENCE: f64 = 30.0;
/// The near-still model runs while the hand-held filter's speed (m/s) and rate (rad/s) are
/// below these (module doc): ten times a hand's slowest drift, and far above what a still
/// object's estimated rates wander by (mm/s, mrad/s).
pub const STILL_SPEED: f64 = 0.05;
pub const STILL_RATE: f64 = 0.2;

/// A station's last window of one axis: its number and, per sensor, whether it was seen and
/// not rejected.
type SeenWindow = Option<(u64, Vec<bool>)>;

/// The filtered estimator (module doc).
#[derive(Debug, Clone)]
pub struct Filtered {
    /// The options' (hand-held) motion model.
    ekf: Ekf,
    /// The same filter with [`STILL_NOISE`] times its process noise (module doc).
    still: Ekf,
    /// Log-likelihood of the recent angles under the near-still model minus that under the
    /// hand-held one, forgotten over [`EVIDENCE_TIME`]; never negative (the still model is
    /// restarted from the hand-held one when it falls behind).
    evidence: f64,
    evidence_time: f64,
    /// Whether the near-still model is running (module doc).
    still_active: bool,
    /// Per station and axis: the last window's number and, per sensor, whether it was seen and
    /// not rejected (the pairing rule, module doc).
    last_window: Vec<[SeenWindow; 2]>,
    object: Vec<Point<B>>,
    stations: Vec<Station>,
    criteria: LossCriteria,
    tracking: bool,
    /// Windows since the start.
    windows: usize,
    kept: VecDeque<Vec<Observation>>,
    last_accepted: Vec<f64>,
    pub stats: Stats,
    /// Tracked windows, and those whose pose was the near-still model's.
    pub model_windows: u64,
    pub still_windows: u64,
    /// The unfiltered single-station solver run alongside, for its post-fit residuals: the
    /// learnt σ (module doc).
    noise: Option<Box<Unfiltered>>,
}

impl Filtered {
    pub fn new(
        object: &[Point<B>],
        stations: &[Station],
        options: EkfOptions,
        criteria: LossCriteria,
        fixed_sigma: Option<f64>,
    ) -> Self {
        let options = EkfOptions {
            angle_sigma: fixed_sigma.unwrap_or(options.angle_sigma),
            ..options
        };
        let ekf = Ekf::new(object, stations, options);
        Filtered {
            still: still_copy(&ekf),
            ekf,
            evidence: 0.0,
            evidence_time: f64::NEG_INFINITY,
            still_active: true,
            last_window: vec![[None, None]; stations.len()],
            object: object.to_vec(),
            stations: stations.to_vec(),
            criteria,
            tracking: false,
            windows: 0,
            kept: VecDeque::new(),
            last_accepted: vec![f64::NEG_INFINITY; stations.len()],
            stats: Stats::new(stations.len(), object.len()),
            model_windows: 0,
            still_windows: 0,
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
        let block = (first.window / NOISE_BLOCK).is_multiple_of(NOISE_EVERY);
        if let Some(n) = self
            .noise
            .as_mut()
            .filter(|n| block || !n.sigma_ready(first.station))
        {
            let mut discard = Vec::new();
            n.push(window, &mut discard);
            if let Some(sigma) = n.sigma(first.station) {
                self.ekf.set_angle_sigma(first.station, sigma);
                self.still.set_angle_sigma(first.station, sigma);
            }
        }
        let now = window.iter().map(|o| o.time).fold(f64::INFINITY, f64::min);
        // The window's update predicts to `now` first anyway; doing it here lets the loss be
        // judged on the state itself instead of an extrapolated copy.
        if self.tracking {
            self.ekf.predict(now);
        }
        if self.tracking && self.windows > GRACE && self.ekf.loss(now, &self.criteria).is_some() {
            self.tracking = false;
            self.stats.restarts += 1;
            self.kept.clear();
        }
        // The pairing rule (module doc): keep a sensor's angle only when the station's last
        // window of the other axis, within a cycle, saw that sensor and did not reject it.
        let (station, axis) = (first.station, first.axis.index());
        let keep: Vec<bool> = match &self.last_window[station][1 - axis] {
            Some((w, ok)) if first.window > *w && first.window - w <= PAIR_SPAN => window
                .iter()
                .map(|o| ok.get(o.sensor).copied().unwrap_or(false))
                .collect(),
            _ => vec![true; window.len()],
        };
        let mut seen_ok = vec![false; self.object.len()];
        for o in window {
            if let Some(x) = seen_ok.get_mut(o.sensor) {
                *x = true;
            }
        }
        if !self.tracking {
            self.remember(station, axis, first.window, seen_ok);
            self.kept.push_back(window.to_vec());
            let per_station = START_WINDOWS * self.stations.len();
            while self.kept.len() > per_station {
                self.kept.pop_front();
            }
            self.start();
            return;
        }
        let used: Vec<Observation> = window
            .iter()
            .zip(&keep)
            .filter(|(_, &k)| k)
            .map(|(o, _)| *o)
            .collect();
        self.windows += 1;
        let settled = self.windows > GRACE;
        let gate = self.ekf.options().gate;
        let slow =
            self.ekf.velocity().norm() < STILL_SPEED && self.ekf.angular_velocity().norm() < STILL_RATE;
        if slow && !self.still_active {
            self.still = still_copy(&self.ekf);
            self.evidence = 0.0;
            self.still_active = true;
        }
        let mut outcomes: [Vec<(usize, Update)>; 2] = [Vec::new(), Vec::new()];
        let mut ll = [0.0; 2];
        let models = if self.still_active { 2 } else { 1 };
        for (m, f) in [&mut self.ekf, &mut self.still]
            .into_iter()
            .enumerate()
            .take(models)
        {
            let (out_m, ll_m) = (&mut outcomes[m], &mut ll[m]);
            f.update_window_each(&used, |i, up| {
                *ll_m += log_likelihood(&up, gate);
                out_m.push((i, up));
            });
        }
        if !self.still_active {
            ll[1] = ll[0];
        }
        // Model selection (module doc).
        let t_now = self.ekf.time();
        let forget = (-(t_now - self.evidence_time).max(0.0) / EVIDENCE_TIME).exp();
        self.evidence = self.evidence * forget + (ll[1] - ll[0]);
        self.evidence_time = t_now;
        let selected = usize::from(self.evidence > STILL_EVIDENCE);
        self.model_windows += 1;
        self.still_windows += selected as u64;
        let Filtered { stats, .. } = self;
        let mut sum_sq = 0.0;
        let mut accepted = 0usize;
        for &(i, up) in &outcomes[selected] {
            let o = &used[i];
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
                    if let Some(x) = seen_ok.get_mut(o.sensor) {
                        *x = false;
                    }
                }
                Update::Skipped(_) => {}
            }
        }
        self.remember(station, axis, first.window, seen_ok);
        let (pose, covariance, t) = {
            let f = if selected == 1 { &self.still } else { &self.ekf };
            (f.pose(), f.pose_covariance(), f.time())
        };
        if self.evidence <= 0.0 {
            // Behind: restarted from the hand-held state, or set aside while the object moves.
            self.still_active = slow;
            if slow {
                self.still = still_copy(&self.ekf);
            }
            self.evidence = 0.0;
        }
        if accepted == 0 {
            return;
        }
        self.last_accepted[first.station] = t;
        let stations: Vec<usize> = (0..self.stations.len())
            .filter(|&s| t - self.last_accepted[s] < CYCLE)
            .collect();
        out.push(TrackedPose {
            time: t,
            pose,
            covariance,
            stations,
            sensors: accepted,
            rms: (sum_sq / accepted as f64).sqrt(),
        });
    }

    /// The sensors a window saw and did not reject, for the pairing rule; a later part of the
    /// same window (a live tracker takes a window early) adds to what its first part saw.
    fn remember(&mut self, station: usize, axis: usize, window: u64, mut seen_ok: Vec<bool>) {
        if let Some((w, before)) = &self.last_window[station][axis] {
            if *w == window {
                seen_ok.iter_mut().zip(before).for_each(|(x, &b)| *x |= b);
            }
        }
        self.last_window[station][axis] = Some((window, seen_ok));
    }

    /// Whether the near-still model's pose is the one given now.
    pub fn still_selected(&self) -> bool {
        self.evidence > STILL_EVIDENCE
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
        self.still = still_copy(&self.ekf);
        self.still_active = true;
        self.evidence = 0.0;
        self.evidence_time = t;
        self.tracking = true;
        self.windows = 0;
        self.kept.clear();
    }
}

/// The near-still copy of a filter: its state, with [`STILL_NOISE`] times its process noise.
fn still_copy(ekf: &Ekf) -> Ekf {
    let mut s = ekf.clone();
    s.scale_process_noise(STILL_NOISE);
    s
}

/// The log-likelihood of one angle's innovation, `−½·d² − ln √S` (`d = |r|/√S`), with `d`
/// capped at the gate for an angle not used (an outlier costs both models the same).
fn log_likelihood(up: &Update, gate: f64) -> f64 {
    let (r, d, used) = match *up {
        Update::Accepted { residual, distance } => (residual, distance, true),
        Update::Gated { residual, distance } => (residual, distance, false),
        Update::Skipped(_) => return 0.0,
    };
    if !(r != 0.0 && d > 0.0 && r.is_finite() && d.is_finite()) {
        return 0.0;
    }
    let sqrt_s = r.abs() / d;
    let d = if used { d } else { gate };
    -0.5 * d * d - sqrt_s.ln()
}

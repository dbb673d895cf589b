//! The second base station's pose in the first one's frame, from a known object both see.
//!
//! **Problem.** W is station 0's frame C. Unknowns: station 1's pose `(R_WC1, o1)` and the
//! object's state in every chosen sample; residuals: every angle of both stations, with each
//! station's factory calibration forward ([`super::model`]). The scale comes from the object's
//! known sensor positions.
//!
//! **Start** (`start.rs`). In each sample each station gives a closed-form pose of the object
//! (its angles corrected by `Fcal::correct`, paired per sensor, `pose::solve`), so each sample
//! with both gives `T_C0C1 = T_C0B·T_C1B⁻¹`. These are averaged robustly (the candidate with the
//! smallest median distance to the others, then the mean of those near it), and the object
//! poses start from station 0's closed form (station 1's, moved into W, where station 0 has
//! none).
//!
//! **Motion.** The stations sweep in turn (A-axis0, A-axis1, B-axis0, B-axis1, 8.33 ms each),
//! so within one A/B cycle a hand-held object moves ~12 mm between station 0's θ and station
//! 1's φ. Three treatments ([`Motion`]):
//!
//! * `Static`: one pose for all angles.
//! * `NearestPose`: a pose per sample (one cycle by default), every angle taken at it. The
//!   motion within the cycle is not the same for both stations (station 0 sweeps its first
//!   half, station 1 its second), so it goes into the station pose: on the test's 0.5 m/s path
//!   several millimetres.
//! * `Moving` (the default): each sample also has its velocity, acceleration, angular velocity
//!   and angular acceleration, each angle is predicted at its own time
//!   (`p(t) = p_k + v_k·τ + a_k·τ²/2`, `R(t) = R_k·exp([ω_k τ + α_k τ²/2]×)`, `τ = t − t_k` from
//!   the mean time of the sample's angles), and consecutive samples are tied by a
//!   constant-acceleration motion prior (`prior.rs`: without it a common velocity offset of all
//!   samples would absorb any shift of station 1). What is left of the motion is third order,
//!   `jerk·τ³/6` with `|τ| ≤ 17 ms`: ~10 µm at 12 m/s³.
//!
//! **Structure** (`solver.rs`). A sample couples only with its neighbours (the prior) and the
//! station's 6 unknowns, so every step eliminates the samples through their block-tridiagonal
//! band and solves a 6×6 Schur complement for the station: O(samples) per step, hundreds of
//! samples in well under a second.
//!
//! **Angles used.** Only those of a sensor that the same station also saw on the other axis in
//! an adjacent window ([`super::paired`]), as a θ/φ sample of `lighthouse track` needs them. A
//! sensor one sweep reaches and the other never does sits at the edge of what the station sees
//! (shadowed by the housing for one rotor), and its angle is biased: on the real tracker such a
//! sensor's θ is 220 µrad off for 0xF77E21F3 (2σ of that station's angles, every window), and
//! with it the still pose moved 1.7 mm in depth from the mean of the per-sample poses, which
//! cannot use it.
//!
//! **Robustness and covariance.** As in [`super::joint`]: Huber weights while iterating (the
//! knee at each station's own robust residual scale once a pass has given it, never below
//! [`SurveyOptions::sigma`]), then angles beyond [`SurveyOptions::reject`] robust scales (per
//! station) dropped and the problem solved again. The station's covariance is `s²·S⁻¹`, `S` the undamped Schur complement of the
//! inliers' normal equations (the marginal covariance: the object poses' uncertainty is in it),
//! `s` the larger of the a-priori σ and the residuals' standard deviation. Common-mode window
//! errors (shared by a window's angles) are not modelled here: over hundreds of windows they
//! average out, but the covariance is then somewhat optimistic.

mod prior;
mod solver;
mod start;

use super::{centroid, Observation, Station};
use crate::frames::{BToW, Point, Pose, B};
use lighthouse_lh1::Fcal;
use nalgebra::{Matrix6, Vector3};
use solver::{Problem, State};

/// How the object moved while it was recorded (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// One pose for all angles.
    Static,
    /// One pose per sample, each angle taken at its sample's pose.
    NearestPose,
    /// A pose and its rates per sample, each angle at its own time, samples tied by a motion
    /// prior.
    Moving,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurveyOptions {
    pub motion: Motion,
    /// Windows per sample when not static (default 4: one A/B cycle, 33 ms).
    pub windows_per_sample: u64,
    /// At most this many samples are used, evenly spread over the recording (default 1000:
    /// 33 s of cycles; a step costs ~1 ms per 100 samples).
    pub max_samples: usize,
    /// A sample is used when each station has at least this many angles in it (default 4).
    pub min_angles_per_station: usize,
    /// A-priori angle noise, Huber knee (in σ), rejection threshold (in robust scales); as in
    /// [`super::joint::JointOptions`].
    pub sigma: f64,
    pub huber: f64,
    pub reject: f64,
    /// The motion prior's densities of white jerk (m²/s⁵) and angular jerk (rad²/s⁵, body
    /// frame), see `prior.rs`. Defaults 30 and 300: a hand-held object's jerks (5–15 m/s³,
    /// 20–40 rad/s³) change its accelerations between samples by about half the prior's σ, so
    /// the prior ties the samples without pulling the path (the survey test sweeps them).
    pub jerk_psd: f64,
    pub angular_jerk_psd: f64,
    pub max_iterations: usize,
}

impl Default for SurveyOptions {
    fn default() -> Self {
        SurveyOptions {
            motion: Motion::Moving,
            windows_per_sample: 4,
            max_samples: 1000,
            min_angles_per_station: 4,
            sigma: 40e-6,
            huber: 2.0,
            reject: 5.0,
            jerk_psd: 30.0,
            angular_jerk_psd: 300.0,
            max_iterations: 50,
        }
    }
}

/// One object state of the solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurveySample {
    /// The sample's time (mean of its angles' times).
    pub time: f64,
    /// Frame B in W at `time`.
    pub pose: BToW,
    /// Velocity of frame B's origin in W and angular velocity in B (zero unless moving).
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
    /// Angles of this sample used.
    pub angles: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SurveySolution {
    /// Station 1 in W (= station 0's frame C), with the calibration it was given.
    pub station: Station,
    /// Its covariance: δo in W, then δφ in its own frame (`R_WC = R̂·exp([δφ]×)`).
    pub covariance: Matrix6<f64>,
    /// The robust average of the per-sample closed-form estimates the solve started from.
    pub start: Station,
    /// RMS angle residual per station (inliers), radians.
    pub rms: [f64; 2],
    /// Angles used, and those dropped as outliers (indices into the observations).
    pub used: usize,
    pub rejected: Vec<usize>,
    /// Angles not used because their sensor's other axis was not seen by that station in an
    /// adjacent window ([`super::paired`]).
    pub unpaired: usize,
    pub samples: Vec<SurveySample>,
    pub iterations: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurveyError {
    #[error("observation of station {0}; the survey takes stations 0 and 1")]
    UnknownStation(usize),
    #[error("observation of sensor {0}, which the object does not have")]
    UnknownSensor(usize),
    #[error("an angle, a time or a sensor position is not finite")]
    NotFinite,
    #[error("no sample has both stations' angles of at least 4 sensors on both axes")]
    NoCommonSample,
    #[error("the solve went behind a station")]
    Behind,
    #[error("the angles do not determine the station's pose (singular normal equations)")]
    Singular,
}

/// Station 1's pose in station 0's frame C, and the object's states, from `observations` of
/// both (`station` 0 or 1) and the two stations' calibrations.
pub fn solve_stations(
    object: &[Point<B>],
    fcal: [Option<Fcal>; 2],
    observations: &[Observation],
    options: &SurveyOptions,
) -> Result<SurveySolution, SurveyError> {
    for o in observations {
        if o.station > 1 {
            return Err(SurveyError::UnknownStation(o.station));
        }
        if o.sensor >= object.len() {
            return Err(SurveyError::UnknownSensor(o.sensor));
        }
        if !(o.angle.is_finite() && o.time.is_finite()) {
            return Err(SurveyError::NotFinite);
        }
    }
    if !object.iter().all(Point::is_finite) {
        return Err(SurveyError::NotFinite);
    }
    let c = centroid(object);
    let lever: Vec<Vector3<f64>> = object.iter().map(|&s| s - c).collect();
    let groups = start::groups(observations, options);
    let (station, samples, mut states) =
        start::start(object, &c, fcal, observations, &groups).ok_or(SurveyError::NoCommonSample)?;
    let start_station = start::station(&station, fcal[1]);
    if options.motion == Motion::Moving {
        start::rates(&samples, &mut states, options);
    }
    let mut problem = Problem {
        lever: &lever,
        observations,
        options,
        fcal,
        samples,
        sigma: [options.sigma; 2],
    };
    let mut state = State {
        samples: states,
        station,
    };
    let mut active = vec![false; observations.len()];
    let paired = super::paired(observations);
    for s in &problem.samples {
        for &i in &s.members {
            active[i] = paired[i];
        }
    }
    let unpaired = active.len() - paired.iter().filter(|&&p| p).count();
    let mut iterations = 0;
    let mut rejected = Vec::new();
    for _pass in 0..6 {
        let (s, it) = problem.minimise(state, &active).ok_or(SurveyError::Behind)?;
        state = s;
        iterations += it;
        let residuals = problem.residuals(&state, &active).ok_or(SurveyError::Behind)?;
        let mut worst = Vec::new();
        let mut knee_moved = false;
        for st in 0..2 {
            let mine = || residuals.iter().filter(|(i, _)| observations[*i].station == st);
            let robust = super::robust::scale(mine().map(|(_, r)| *r), options.sigma);
            worst.extend(
                mine()
                    .filter(|(_, r)| r.abs() > options.reject * robust)
                    .map(|(i, _)| *i),
            );
            // The Huber knee follows the station's own scale: with the a-priori 40 µrad on a
            // station whose honest residuals are ~100 µrad (real 0xF77E21F3) most good angles
            // were down-weighted and the still pose moved 2.7 mm in depth.
            knee_moved |= (robust / problem.sigma[st] - 1.0).abs() > 0.05;
            problem.sigma[st] = robust;
        }
        if worst.is_empty() && !knee_moved {
            break;
        }
        for &i in &worst {
            active[i] = false;
        }
        rejected.extend(worst);
    }
    rejected.sort_unstable();
    let residuals = problem.residuals(&state, &active).ok_or(SurveyError::Behind)?;
    let mut per = [(0.0, 0usize); 2];
    for (i, r) in &residuals {
        let p = &mut per[observations[*i].station];
        p.0 += r * r;
        p.1 += 1;
    }
    let used = residuals.len();
    let unknowns = 6 + problem.samples.len() * if problem.moving() { solver::K } else { 6 };
    let ss = per[0].0 + per[1].0;
    let s2 = (options.sigma * options.sigma).max(ss / (used as f64 - unknowns as f64).max(1.0));
    let information = problem
        .station_information(&state, &active)
        .ok_or(SurveyError::Singular)?;
    let covariance = information.cholesky().ok_or(SurveyError::Singular)?.inverse() * s2;
    Ok(SurveySolution {
        station: start::station(&state.station, fcal[1]),
        covariance,
        start: start_station,
        rms: per.map(|(s, n)| if n > 0 { (s / n as f64).sqrt() } else { f64::NAN }),
        used,
        rejected,
        unpaired,
        samples: problem
            .samples
            .iter()
            .zip(&state.samples)
            .map(|(s, x)| SurveySample {
                time: s.time,
                pose: Pose::new(x.rotation.into(), x.position - x.rotation * c.coords),
                velocity: x.velocity + x.rotation * x.angular_velocity.cross(&-c.coords),
                angular_velocity: x.angular_velocity,
                angles: s.members.iter().filter(|&&i| active[i]).count(),
            })
            .collect(),
        iterations,
    })
}

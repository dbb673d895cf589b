//! One pose from the angles of one or several stations taken at one instant.
//!
//! Gauss–Newton with Levenberg–Marquardt damping on SO(3) × R³, residuals the measured angles
//! minus [`super::model`]'s predictions (the factory calibration forward, so no angle is
//! corrected first and every station keeps its own calibration). With one station this is the
//! single-station refinement of `pose::refine`, with the calibration inside; with two it is
//! the pose both stations agree on, which is better conditioned in depth than either alone
//! (each station's depth is the other's lateral direction).
//!
//! The object moves about its sensors' centroid (δp of the centroid in W, δθ in B): the
//! normal equations of a frame whose origin is far from the sensors would otherwise couple
//! rotation and translation and condition badly. Covariance and pose are reported for
//! frame B's origin.
//!
//! A grossly wrong angle (a sensor ~1 mrad off from one station) is handled in two stages
//! ([`super::robust`]): Huber weights while iterating, then angles beyond
//! [`JointOptions::reject`] robust scales are dropped and the pose solved again from the rest.
//! The covariance is `s²·(JᵀJ)⁻¹` over the inliers, `s` the larger of the a-priori σ and the
//! residuals' own standard deviation (so a pose that fits worse than expected says so).

use super::model::jacobian_at;
use super::robust::{huber_cost, huber_weight, scale};
use super::{about_origin, centroid, Observation, Station};
use crate::frames::{BToW, Point, Pose, B};
use nalgebra::{Matrix6, Rotation3, Vector3, Vector6};

/// Tuning of [`joint_pose`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointOptions {
    /// A-priori noise of one angle, radians (default 40 µrad, as [`super::ekf::EkfOptions`]).
    pub sigma: f64,
    /// Huber knee in units of `sigma` (default 2).
    pub huber: f64,
    /// Angles beyond this many robust scales (`max(σ, 1.4826·MAD)`) are dropped (default 5).
    pub reject: f64,
    pub max_iterations: usize,
    /// Stop when a step moves less than this (radians plus metres over the distance).
    pub step_tolerance: f64,
}

impl Default for JointOptions {
    fn default() -> Self {
        JointOptions {
            sigma: 40e-6,
            huber: 2.0,
            reject: 5.0,
            max_iterations: 30,
            step_tolerance: 1e-10,
        }
    }
}

/// The solved pose.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSolution {
    pub pose: BToW,
    /// Of `pose`: δp of frame B's origin in W, δθ in B.
    pub covariance: Matrix6<f64>,
    /// RMS angle residual of the angles used, radians.
    pub rms: f64,
    /// The same per station (`None`: no angle of that station used).
    pub rms_per_station: Vec<Option<f64>>,
    /// Angles used.
    pub used: usize,
    /// Indices (into the observations) of the angles dropped as outliers.
    pub rejected: Vec<usize>,
    /// LM iterations over all passes.
    pub iterations: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointError {
    #[error("{0} angles; a pose needs at least 6")]
    TooFewAngles(usize),
    #[error("observation of station {0}, which was not given")]
    UnknownStation(usize),
    #[error("observation of sensor {0}, which the object does not have")]
    UnknownSensor(usize),
    #[error("an angle or a position is not finite")]
    NotFinite,
    #[error("the start puts a sensor behind a station")]
    Behind,
    #[error("the angles do not determine a pose (singular normal equations)")]
    Singular,
}

/// Minimum number of angles for a pose (six unknowns).
pub const MIN_ANGLES: usize = 6;

/// The pose that best explains `observations` (their times are ignored), started from
/// `start` (a closed-form pose transformed into W, or the previous pose).
pub fn joint_pose(
    object: &[Point<B>],
    stations: &[Station],
    observations: &[Observation],
    start: &BToW,
    options: &JointOptions,
) -> Result<JointSolution, JointError> {
    for o in observations {
        if o.station >= stations.len() {
            return Err(JointError::UnknownStation(o.station));
        }
        if o.sensor >= object.len() {
            return Err(JointError::UnknownSensor(o.sensor));
        }
        if !o.angle.is_finite() {
            return Err(JointError::NotFinite);
        }
    }
    if !object.iter().all(Point::is_finite) || !start.origin().is_finite() {
        return Err(JointError::NotFinite);
    }
    if observations.len() < MIN_ANGLES {
        return Err(JointError::TooFewAngles(observations.len()));
    }
    let c = centroid(object);
    let lever: Vec<Vector3<f64>> = object.iter().map(|&s| s - c).collect();
    let problem = Problem {
        lever: &lever,
        stations,
        observations,
        options,
    };
    let mut state = (
        *start.rotation.rotation3(),
        start.translation + start.matrix() * c.coords,
    );
    let mut active = vec![true; observations.len()];
    let mut iterations = 0;
    loop {
        let (s, it) = problem.minimise(state, &active)?;
        state = s;
        iterations += it;
        let residuals = problem.residuals(&state)?;
        let robust = scale(
            residuals.iter().zip(&active).filter(|(_, &a)| a).map(|(r, _)| *r),
            options.sigma,
        );
        let worst: Vec<usize> = (0..residuals.len())
            .filter(|&i| active[i] && residuals[i].abs() > options.reject * robust)
            .collect();
        let left = active.iter().filter(|&&a| a).count() - worst.len();
        if worst.is_empty() || left < MIN_ANGLES {
            return problem.solution(state, &active, &residuals, iterations, &c);
        }
        for i in worst {
            active[i] = false;
        }
    }
}

/// Relative cost decrease at which LM has converged. Angles beyond the Huber threshold make
/// its steps shrink geometrically rather than quadratically (a step half the last one), so a
/// step tolerance alone was reached after ~20 steps and then a run of steps refused for
/// rounding; a decrease below 1e-12 of the cost moves the pose by nanometres and nanoradians.
const CONVERGED: f64 = 1e-12;

struct Problem<'a> {
    lever: &'a [Vector3<f64>],
    stations: &'a [Station],
    observations: &'a [Observation],
    options: &'a JointOptions,
}

type State = (Rotation3<f64>, Vector3<f64>);

impl Problem<'_> {
    /// Residual and gradient of observation `o` at `(r, pc)`.
    fn row(&self, o: &Observation, (r, pc): &State) -> Option<(f64, Vector6<f64>)> {
        let s = &self.lever[o.sensor];
        let (j, _, _) = jacobian_at(&self.stations[o.station], r, &(r * s), pc, s, o.axis)?;
        let mut g = Vector6::zeros();
        g.fixed_rows_mut::<3>(0).copy_from(&j.d_position);
        g.fixed_rows_mut::<3>(3).copy_from(&j.d_rotation);
        Some((o.angle - j.angle, g))
    }

    fn residuals(&self, state: &State) -> Result<Vec<f64>, JointError> {
        self.observations
            .iter()
            .map(|o| self.row(o, state).map(|x| x.0).ok_or(JointError::Behind))
            .collect()
    }

    /// Robust cost, `Σ w·j·jᵀ` and `Σ w·j·r` with Huber weights (`weighted` false: unit
    /// weights, for the covariance).
    fn normal(
        &self,
        state: &State,
        active: &[bool],
        weighted: bool,
    ) -> Option<(f64, Matrix6<f64>, Vector6<f64>)> {
        let (sigma, k) = (self.options.sigma, self.options.huber);
        let mut cost = 0.0;
        let mut h = Matrix6::zeros();
        let mut g = Vector6::zeros();
        for (o, _) in self.observations.iter().zip(active).filter(|(_, &a)| a) {
            let (r, j) = self.row(o, state)?;
            let w = if weighted { huber_weight(r, sigma, k) } else { 1.0 };
            cost += huber_cost(r, sigma, k);
            h.ger(w, &j, &j, 1.0);
            g.axpy(w * r, &j, 1.0);
        }
        Some((cost, h, g))
    }

    /// LM from `state` on the active angles.
    fn minimise(&self, mut state: State, active: &[bool]) -> Result<(State, usize), JointError> {
        let (mut cost, mut h, mut g) = self.normal(&state, active, true).ok_or(JointError::Behind)?;
        let mut lambda = 1e-6;
        let mut iterations = 0;
        let distance = state.1.norm().max(0.1);
        'outer: while iterations < self.options.max_iterations {
            iterations += 1;
            for _ in 0..10 {
                let mut a = h;
                for i in 0..6 {
                    a[(i, i)] += lambda * h[(i, i)].max(1e-18);
                }
                let Some(ch) = a.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let d = ch.solve(&g);
                let next = step(&state, &d);
                let size = d.fixed_rows::<3>(3).norm() + d.fixed_rows::<3>(0).norm() / distance;
                match self.normal(&next, active, true) {
                    Some((c, hn, gn)) if c <= cost => {
                        state = next;
                        let done = size < self.options.step_tolerance || cost - c <= CONVERGED * cost;
                        (cost, h, g) = (c, hn, gn);
                        lambda = (lambda * 0.1).max(1e-12);
                        if done {
                            break 'outer;
                        }
                        continue 'outer;
                    }
                    _ => {
                        if size < self.options.step_tolerance {
                            break 'outer;
                        }
                        lambda *= 10.0;
                    }
                }
            }
            break;
        }
        if h.cholesky().is_none() {
            return Err(JointError::Singular);
        }
        Ok((state, iterations))
    }

    fn solution(
        &self,
        state: State,
        active: &[bool],
        residuals: &[f64],
        iterations: usize,
        c: &Point<B>,
    ) -> Result<JointSolution, JointError> {
        let (_, h, _) = self.normal(&state, active, false).ok_or(JointError::Behind)?;
        let used = active.iter().filter(|&&a| a).count();
        let ss: f64 = residuals
            .iter()
            .zip(active)
            .filter(|(_, &a)| a)
            .map(|(r, _)| r * r)
            .sum();
        let rms = (ss / used.max(1) as f64).sqrt();
        let s2 = (self.options.sigma * self.options.sigma).max(ss / (used as f64 - 6.0).max(1.0));
        if conditioning(&h) < MIN_CONDITIONING {
            return Err(JointError::Singular);
        }
        let inv = h.cholesky().ok_or(JointError::Singular)?.inverse() * s2;
        let t = about_origin(&state.0, c);
        let mut per = vec![(0.0, 0usize); self.stations.len()];
        for ((o, r), _) in self
            .observations
            .iter()
            .zip(residuals)
            .zip(active)
            .filter(|(_, &a)| a)
        {
            per[o.station].0 += r * r;
            per[o.station].1 += 1;
        }
        Ok(JointSolution {
            pose: Pose::new(state.0.into(), state.1 - state.0 * c.coords),
            covariance: t * inv * t.transpose(),
            rms,
            rms_per_station: per
                .into_iter()
                .map(|(s, n)| (n > 0).then(|| (s / n as f64).sqrt()))
                .collect(),
            used,
            rejected: (0..active.len()).filter(|&i| !active[i]).collect(),
            iterations,
        })
    }
}

/// The single-station closed-form pose of the object in W from one station's angles: per
/// sensor the mean θ and the mean φ (a sensor needs both), the factory calibration removed
/// (`Fcal::correct`), `pose::solve` in the station's frame C, then moved into W. `None` with
/// fewer than four such sensors or when the closed form fails. This is the start the filter
/// and [`joint_pose`] take; pairing θ and φ of windows 8.33 ms apart is fine for a start (the
/// error is the motion in between, millimetres), not for a measurement.
pub fn closed_form_pose(
    object: &[Point<B>],
    stations: &[Station],
    station: usize,
    observations: &[Observation],
) -> Option<BToW> {
    let st = stations.get(station)?;
    let mut sums = vec![[(0.0, 0usize); 2]; object.len()];
    for o in observations
        .iter()
        .filter(|o| o.station == station && o.sensor < object.len())
    {
        let a = &mut sums[o.sensor][o.axis.index()];
        a.0 += o.angle;
        a.1 += 1;
    }
    let mut obj = Vec::new();
    let mut img = Vec::new();
    for (j, [t, p]) in sums.iter().enumerate() {
        if t.1 == 0 || p.1 == 0 {
            continue;
        }
        let measured = [t.0 / t.1 as f64, p.0 / p.1 as f64];
        let ideal = st.fcal.map_or(measured, |f| f.correct(measured));
        obj.push(object[j]);
        img.push(crate::image::ImagePoint::from_angles(ideal[0], ideal[1])?);
    }
    if obj.len() < 4 {
        return None;
    }
    let sol = crate::pose::solve(&obj, &img).ok()?;
    // T_WB = T_WC·T_CB.
    Some(st.pose * sol.pose)
}

/// The smallest eigenvalue of the normal matrix scaled to a unit diagonal (1 for independent
/// unknowns, 0 for an undetermined combination).
pub fn conditioning(h: &Matrix6<f64>) -> f64 {
    let d = h.diagonal().map(|x| if x > 0.0 { 1.0 / x.sqrt() } else { 0.0 });
    let scaled = Matrix6::from_fn(|i, j| h[(i, j)] * d[i] * d[j]);
    scaled.symmetric_eigenvalues().min()
}

/// Below this [`conditioning`] a pose counts as undetermined: angles of one axis of one
/// station, say, leave the depth to the perspective alone. Measured on the synthetic scene:
/// 0.5 for one A/B cycle of both stations, 5e-2 and 7e-4 for either station's θ and φ alone,
/// 6e-9 for one station's θ alone.
pub const MIN_CONDITIONING: f64 = 1e-5;

/// `(R·exp([δθ]×), p + δp)` for the step `d = (δp, δθ)`.
fn step((r, p): &State, d: &Vector6<f64>) -> State {
    let mut next = r * Rotation3::new(d.fixed_rows::<3>(3).into_owned());
    next.renormalize();
    (next, p + d.fixed_rows::<3>(0))
}

//! Levenberg–Marquardt on the survey's unknowns, the object's samples eliminated.
//!
//! The normal equations have the samples' 12×12 blocks on a block-tridiagonal band (each
//! sample couples with its neighbours through the motion prior, [`super::prior`]) and the
//! station's 6 unknowns as an arrow coupled with every sample. A step factors the band by
//! block Cholesky (`T = L·Lᵀ`, `L` block lower-bidiagonal), solves it for the arrow's 6
//! columns and the gradient at once, takes the station's 6×6 Schur complement
//! `S = H_ss − Cᵀ·T⁻¹·C`, and back-substitutes: O(samples) work and memory per step. The
//! damping is added to the diagonal before the elimination, so the step is the full damped
//! system's. Without motion (static, or the nearest pose) the band is block-diagonal and the
//! rate unknowns are pinned.
//!
//! Within a sample an angle at `τ` from the sample's time sees the object at
//! `p + v·τ + a·τ²/2`, `R·exp([ω·τ + α·τ²/2]×)`.

use super::prior::{self, Kinematic};
use super::{Motion, SurveyOptions};
use crate::frames::{Point, Pose};
use crate::track::model::predict_angle_with_station_jacobian;
use crate::track::robust::{huber_cost, huber_weight};
use crate::track::{Observation, Station};
use lighthouse_lh1::Fcal;
use nalgebra::{Matrix6, Rotation3, SMatrix, SVector, Vector3, Vector6};

/// Unknowns per sample: position, rotation, velocity, angular velocity, acceleration, angular
/// acceleration (the rates pinned unless moving).
pub(super) const K: usize = 18;
type Mk = SMatrix<f64, K, K>;
type Vk = SVector<f64, K>;
type Mks = SMatrix<f64, K, 6>;
/// The right-hand sides solved through the band: the station's 6 columns and the gradient.
type Rhs = SMatrix<f64, K, 7>;

/// The angles of one sample and its time.
pub(super) struct Sample {
    pub time: f64,
    pub members: Vec<usize>,
}

#[derive(Debug, Clone)]
pub(super) struct State {
    pub samples: Vec<Kinematic>,
    /// Station 1: `R_WC`, origin.
    pub station: (Rotation3<f64>, Vector3<f64>),
}

pub(super) struct Problem<'a> {
    pub lever: &'a [Vector3<f64>],
    pub observations: &'a [Observation],
    pub options: &'a SurveyOptions,
    pub fcal: [Option<Fcal>; 2],
    pub samples: Vec<Sample>,
    /// Each station's Huber knee scale (radians): the larger of the a-priori σ and the
    /// station's robust residual scale of the previous pass.
    pub sigma: [f64; 2],
}

/// The normal equations by blocks.
pub(super) struct Normal {
    pub cost: f64,
    /// `H_kk` and `H_(k+1),k`.
    diag: Vec<Mk>,
    off: Vec<Mk>,
    /// `H_k,station` and the gradients.
    ks: Vec<Mks>,
    gk: Vec<Vk>,
    ss: Matrix6<f64>,
    gs: Vector6<f64>,
}

impl Problem<'_> {
    /// Whether samples carry rates (and the prior ties them).
    pub fn moving(&self) -> bool {
        self.options.motion == Motion::Moving
    }

    fn station(&self, state: &State, s: usize) -> Station {
        if s == 0 {
            Station::reference(self.fcal[0])
        } else {
            super::start::station(&state.station, self.fcal[1])
        }
    }

    /// Residual of observation `i` of sample `k`, with its sample-block and station-block rows.
    fn row(&self, state: &State, k: usize, i: usize) -> Option<(f64, Vk, Vector6<f64>)> {
        let o = &self.observations[i];
        let x = &state.samples[k];
        let tau = if self.moving() {
            o.time - self.samples[k].time
        } else {
            0.0
        };
        let h = tau * tau / 2.0;
        let wt = x.angular_velocity * tau + x.angular_acceleration * h;
        let turn = Rotation3::new(wt);
        let pose = Pose::new(
            (x.rotation * turn).into(),
            x.position + x.velocity * tau + x.acceleration * h,
        );
        // The lever arm as a point of B moved to the centroid: the model's rotation gradient is
        // about the point its sensors are given from.
        let j = predict_angle_with_station_jacobian(
            &self.station(state, o.station),
            &pose,
            &Point::from_coords(self.lever[o.sensor]),
            o.axis,
        )?;
        let mut jk = Vk::zeros();
        jk.fixed_rows_mut::<3>(0).copy_from(&j.object.d_position);
        // R(τ) = R·exp(δθ)·exp([ωτ]×) = R(τ)·exp(exp(−[ωτ]×)·δθ).
        jk.fixed_rows_mut::<3>(3).copy_from(&(turn * j.object.d_rotation));
        if self.moving() {
            // R·exp(φ + δφ) ≈ R·exp(φ)·exp(J_r(φ)·δφ), δφ = δω·τ + δα·τ²/2.
            let dr = crate::track::ekf::covariance::right_jacobian(&wt).transpose() * j.object.d_rotation;
            jk.fixed_rows_mut::<3>(6).copy_from(&(j.object.d_position * tau));
            jk.fixed_rows_mut::<3>(9).copy_from(&(dr * tau));
            jk.fixed_rows_mut::<3>(12).copy_from(&(j.object.d_position * h));
            jk.fixed_rows_mut::<3>(15).copy_from(&(dr * h));
        }
        let mut js = Vector6::zeros();
        if o.station == 1 {
            js.fixed_rows_mut::<3>(0).copy_from(&j.d_origin);
            js.fixed_rows_mut::<3>(3).copy_from(&j.d_station_rotation);
        }
        Some((o.angle - j.object.angle, jk, js))
    }

    /// `(index, residual)` of every active angle.
    pub fn residuals(&self, state: &State, active: &[bool]) -> Option<Vec<(usize, f64)>> {
        let mut out = Vec::new();
        for (k, s) in self.samples.iter().enumerate() {
            for &i in s.members.iter().filter(|&&i| active[i]) {
                out.push((i, self.row(state, k, i)?.0));
            }
        }
        Some(out)
    }

    /// The prior between samples `k` and `k + 1`, scaled to the angles' units (`σ²·Λ`).
    fn prior(&self, state: &State, k: usize) -> (Vk, SMatrix<f64, K, { 2 * K }>, Mk) {
        let dt = self.samples[k + 1].time - self.samples[k].time;
        let (r, j) = prior::residual(&state.samples[k], &state.samples[k + 1], dt);
        let o = self.options;
        let info = prior::information(dt, o.jerk_psd, o.angular_jerk_psd) * (o.sigma * o.sigma);
        (r, j, info)
    }

    pub fn cost(&self, state: &State, active: &[bool]) -> Option<f64> {
        let h = self.options.huber;
        let mut cost = 0.0;
        for (k, s) in self.samples.iter().enumerate() {
            for &i in s.members.iter().filter(|&&i| active[i]) {
                let sigma = self.sigma[self.observations[i].station];
                cost += huber_cost(self.row(state, k, i)?.0, sigma, h);
            }
        }
        if self.moving() {
            for k in 0..self.samples.len().saturating_sub(1) {
                let (r, _, info) = self.prior(state, k);
                cost += (r.transpose() * info * r)[0];
            }
        }
        Some(cost)
    }

    /// The normal equations at `state`: Huber-weighted (`weighted`) or plain (covariance).
    pub fn normal(&self, state: &State, active: &[bool], weighted: bool) -> Option<Normal> {
        let h = self.options.huber;
        let n = self.samples.len();
        let mut ne = Normal {
            cost: 0.0,
            diag: vec![Mk::zeros(); n],
            off: vec![Mk::zeros(); n.saturating_sub(1)],
            ks: vec![Mks::zeros(); n],
            gk: vec![Vk::zeros(); n],
            ss: Matrix6::zeros(),
            gs: Vector6::zeros(),
        };
        for (k, s) in self.samples.iter().enumerate() {
            for &i in s.members.iter().filter(|&&i| active[i]) {
                let (r, jk, js) = self.row(state, k, i)?;
                let sigma = self.sigma[self.observations[i].station];
                let w = if weighted { huber_weight(r, sigma, h) } else { 1.0 };
                ne.cost += huber_cost(r, sigma, h);
                ne.diag[k].ger(w, &jk, &jk, 1.0);
                ne.gk[k].axpy(w * r, &jk, 1.0);
                if self.observations[i].station == 1 {
                    ne.ks[k].ger(w, &jk, &js, 1.0);
                    ne.ss.ger(w, &js, &js, 1.0);
                    ne.gs.axpy(w * r, &js, 1.0);
                }
            }
        }
        if self.moving() {
            for k in 0..n.saturating_sub(1) {
                let (r, j, info) = self.prior(state, k);
                ne.cost += (r.transpose() * info * r)[0];
                let jti = j.transpose() * info;
                let hh = jti * j;
                let g = -(jti * r);
                ne.diag[k] += hh.fixed_view::<K, K>(0, 0);
                ne.diag[k + 1] += hh.fixed_view::<K, K>(K, K);
                ne.off[k] += hh.fixed_view::<K, K>(K, 0);
                ne.gk[k] += g.fixed_rows::<K>(0);
                ne.gk[k + 1] += g.fixed_rows::<K>(K);
            }
        } else {
            for d in ne.diag.iter_mut() {
                for x in 6..K {
                    d[(x, x)] = 1.0;
                }
            }
        }
        Some(ne)
    }

    /// The damped step `(δ_samples, δ_station)` and the station's Schur complement; `None` when
    /// a block is not positive definite.
    pub fn step(&self, ne: &Normal, lambda: f64) -> Option<(Vec<Vk>, Vector6<f64>, Matrix6<f64>)> {
        let n = ne.diag.len();
        // Block Cholesky of the band: L_k L_kᵀ = D_k − M_(k−1)·M_(k−1)ᵀ, M_k = H_(k+1),k·L_k⁻ᵀ.
        let mut l: Vec<Mk> = Vec::with_capacity(n);
        let mut m: Vec<Mk> = Vec::with_capacity(n.saturating_sub(1));
        for k in 0..n {
            let mut a = ne.diag[k];
            for d in 0..K {
                a[(d, d)] += lambda * ne.diag[k][(d, d)].max(1e-18);
            }
            if k > 0 {
                a -= m[k - 1] * m[k - 1].transpose();
            }
            let lk = a.cholesky()?.l();
            if k + 1 < n {
                m.push(lk.solve_lower_triangular(&ne.off[k].transpose())?.transpose());
            }
            l.push(lk);
        }
        // Forward: z_k = L_k⁻¹·(B_k − M_(k−1)·z_(k−1)); backward: x_k = L_k⁻ᵀ·(z_k − M_kᵀ·x_(k+1)).
        let rhs = |k: usize| {
            let mut b = Rhs::zeros();
            b.fixed_view_mut::<K, 6>(0, 0).copy_from(&ne.ks[k]);
            b.set_column(6, &ne.gk[k]);
            b
        };
        let mut z: Vec<Rhs> = Vec::with_capacity(n);
        for k in 0..n {
            let mut b = rhs(k);
            if k > 0 {
                b -= m[k - 1] * z[k - 1];
            }
            z.push(l[k].solve_lower_triangular(&b)?);
        }
        let mut x = vec![Rhs::zeros(); n];
        for k in (0..n).rev() {
            let mut b = z[k];
            if k + 1 < n {
                b -= m[k].transpose() * x[k + 1];
            }
            x[k] = l[k].tr_solve_lower_triangular(&b)?;
        }
        let mut s = ne.ss;
        for d in 0..6 {
            s[(d, d)] += lambda * ne.ss[(d, d)].max(1e-18);
        }
        let mut b = ne.gs;
        for (c, xk) in ne.ks.iter().zip(&x) {
            s -= c.transpose() * xk.fixed_view::<K, 6>(0, 0);
            b -= c.transpose() * xk.column(6);
        }
        let ds = s.cholesky()?.solve(&b);
        let dk = x
            .iter()
            .map(|xk| xk.column(6) - xk.fixed_view::<K, 6>(0, 0) * ds)
            .collect();
        Some((dk, ds, s))
    }

    pub fn apply(&self, state: &State, dk: &[Vk], ds: &Vector6<f64>) -> State {
        let rot = |r: &Rotation3<f64>, d: Vector3<f64>| {
            let mut x = r * Rotation3::new(d);
            x.renormalize();
            x
        };
        State {
            samples: state
                .samples
                .iter()
                .zip(dk)
                .map(|(x, d)| Kinematic {
                    position: x.position + d.fixed_rows::<3>(0),
                    rotation: rot(&x.rotation, d.fixed_rows::<3>(3).into_owned()),
                    velocity: x.velocity + d.fixed_rows::<3>(6),
                    angular_velocity: x.angular_velocity + d.fixed_rows::<3>(9),
                    acceleration: x.acceleration + d.fixed_rows::<3>(12),
                    angular_acceleration: x.angular_acceleration + d.fixed_rows::<3>(15),
                })
                .collect(),
            station: (
                rot(&state.station.0, ds.fixed_rows::<3>(3).into_owned()),
                state.station.1 + ds.fixed_rows::<3>(0),
            ),
        }
    }

    /// LM from `state` on the active angles: the state and the iterations taken.
    pub fn minimise(&self, mut state: State, active: &[bool]) -> Option<(State, usize)> {
        let mut ne = self.normal(&state, active, true)?;
        let mut lambda = 1e-4;
        let mut iterations = 0;
        let scale = state.station.1.norm().max(0.1);
        'outer: while iterations < self.options.max_iterations {
            iterations += 1;
            for _ in 0..10 {
                let Some((dk, ds, _)) = self.step(&ne, lambda) else {
                    lambda *= 10.0;
                    continue;
                };
                let size = ds.fixed_rows::<3>(3).norm()
                    + ds.fixed_rows::<3>(0).norm() / scale
                    + dk.iter()
                        .map(|d| d.fixed_rows::<3>(3).norm() + d.fixed_rows::<3>(0).norm() / scale)
                        .fold(0.0, f64::max);
                let next = self.apply(&state, &dk, &ds);
                match self.cost(&next, active) {
                    Some(c) if c <= ne.cost => {
                        let done = size < 1e-10 || ne.cost - c <= 1e-12 * ne.cost;
                        state = next;
                        ne = self.normal(&state, active, true)?;
                        lambda = (lambda * 0.1).max(1e-12);
                        if done {
                            break 'outer;
                        }
                        continue 'outer;
                    }
                    _ => {
                        if size < 1e-10 {
                            break 'outer;
                        }
                        lambda *= 10.0;
                    }
                }
            }
            break;
        }
        Some((state, iterations))
    }

    /// The station's marginal information: the undamped Schur complement of the plain normal
    /// equations.
    pub fn station_information(&self, state: &State, active: &[bool]) -> Option<Matrix6<f64>> {
        let ne = self.normal(state, active, false)?;
        self.step(&ne, 0.0).map(|(_, _, s)| s)
    }
}

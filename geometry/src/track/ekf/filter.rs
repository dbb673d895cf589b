//! The filter for either motion model, generic over the error state's size (13 or 19, see
//! [`super::motion`]) so that both are fixed-size and share one update.

use super::covariance::{joseph, propagate, quat_exp, right_jacobian, Layout, Noise};
use super::{EkfOptions, GateCount, MotionModel, Skip, Update, WindowUpdate, MIN_CONSENSUS};
use crate::frames::{BToW, Point, Pose, B};
use crate::track::model::jacobian_at;
use crate::track::{about_origin, centroid, Observation, Station};
use nalgebra::{Matrix6, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

/// The active angle whose innovation against the prior and all the other active angles is
/// largest, and that value in σ: `t_a = (S⁻¹r)_a / √(S⁻¹)_aa` over the rows and columns
/// `active` of `s`; `None` when that part of `s` is not positive definite. By hand on the
/// window's few angles (a Cholesky factor `L`, its inverse, `S⁻¹ = L⁻ᵀL⁻¹`): nalgebra's
/// general inverse cost more than the rest of the screen.
fn worst_left_out(
    s: &nalgebra::DMatrix<f64>,
    r: &nalgebra::DVector<f64>,
    active: &[usize],
    scratch: &mut Vec<f64>,
) -> Option<(usize, f64)> {
    let k = active.len();
    scratch.clear();
    scratch.resize(2 * k * k + k, 0.0);
    let (l, rest) = scratch.split_at_mut(k * k);
    let (inv, z) = rest.split_at_mut(k * k);
    for i in 0..k {
        for j in 0..=i {
            let sum = s[(active[i], active[j])] - (0..j).map(|p| l[i * k + p] * l[j * k + p]).sum::<f64>();
            if i == j {
                // Not positive definite (or not a number): no screen.
                if sum.is_nan() || sum <= 0.0 {
                    return None;
                }
                l[i * k + i] = sum.sqrt();
            } else {
                l[i * k + j] = sum / l[j * k + j];
            }
        }
    }
    for j in 0..k {
        inv[j * k + j] = 1.0 / l[j * k + j];
        for i in j + 1..k {
            let sum: f64 = (j..i).map(|p| l[i * k + p] * inv[p * k + j]).sum();
            inv[i * k + j] = -sum / l[i * k + i];
        }
    }
    for (i, zi) in z.iter_mut().enumerate() {
        *zi = (0..=i).map(|p| inv[i * k + p] * r[active[p]]).sum();
    }
    (0..k)
        .map(|a| {
            let y: f64 = (a..k).map(|i| inv[i * k + a] * z[i]).sum();
            let d: f64 = (a..k).map(|i| inv[i * k + a] * inv[i * k + a]).sum();
            (a, (y / d.max(f64::MIN_POSITIVE).sqrt()).abs())
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The shortest step the covariance is propagated by, seconds. The angles of one sweep come
/// within a millisecond of each other, and over that the covariance grows by far less than its
/// own uncertainty (a hand's jerk moves the position by nanometres): the mean is predicted to
/// every angle's own time, the covariance once per window, which is an eighth of the
/// propagations.
pub const COVARIANCE_STEP: f64 = 2e-3;

#[derive(Debug, Clone)]
pub(crate) struct Filter<const N: usize> {
    /// Sensors relative to their centroid, frame B.
    pub object: Vec<Vector3<f64>>,
    pub centroid: Point<B>,
    pub stations: Vec<Station>,
    pub options: EkfOptions,
    pub initialised: bool,
    pub time: f64,
    /// The time `p` is propagated to: at most [`COVARIANCE_STEP`] behind `time` (see
    /// [`Filter::predict`]).
    pub p_time: f64,
    /// The centroid's position, velocity and acceleration in W.
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    /// `R_WB`, kept in step with `orientation`.
    pub rotation: Rotation3<f64>,
    /// Body frame.
    pub angular_velocity: Vector3<f64>,
    pub angular_acceleration: Vector3<f64>,
    pub bias: f64,
    pub window: Option<(usize, u64)>,
    pub p: SMatrix<f64, N, N>,
    pub last_accepted: f64,
    /// Angles gated since the last accepted one.
    pub gated_run: usize,
    /// Angle variance per station.
    pub variance: Vec<f64>,
    /// Per station and sensor, per axis.
    pub counts: Vec<[GateCount; 2]>,
    /// [`Filter::update_window`]'s buffers, kept from window to window.
    scratch: WindowScratch<N>,
}

/// What [`Filter::update_window`] works in. A recording has a window every 4 ms, and each used
/// to allocate eight vectors and a matrix: kept, they save ~4 % of the filter's time.
#[derive(Debug, Clone)]
struct WindowScratch<const N: usize> {
    order: Vec<usize>,
    outlier: Vec<Option<(f64, f64)>>,
    rows: Vec<Option<(f64, SVector<f64, N>)>>,
    idx: Vec<usize>,
    u: Vec<SVector<f64, N>>,
    s: nalgebra::DMatrix<f64>,
    r: nalgebra::DVector<f64>,
    active: Vec<usize>,
    cholesky: Vec<f64>,
}

impl<const N: usize> Default for WindowScratch<N> {
    fn default() -> Self {
        WindowScratch {
            order: Vec::new(),
            outlier: Vec::new(),
            rows: Vec::new(),
            idx: Vec::new(),
            u: Vec::new(),
            s: nalgebra::DMatrix::zeros(0, 0),
            r: nalgebra::DVector::zeros(0),
            active: Vec::new(),
            cholesky: Vec::new(),
        }
    }
}

impl<const N: usize> Filter<N> {
    const L: Layout = Layout::of(N);

    pub fn new(object: &[Point<B>], stations: &[Station], options: EkfOptions) -> Self {
        let c = centroid(object);
        Filter {
            object: object.iter().map(|&s| s - c).collect(),
            centroid: c,
            stations: stations.to_vec(),
            options,
            initialised: false,
            time: 0.0,
            p_time: 0.0,
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            rotation: Rotation3::identity(),
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
            bias: 0.0,
            window: None,
            p: SMatrix::identity(),
            last_accepted: 0.0,
            gated_run: 0,
            variance: vec![options.angle_sigma * options.angle_sigma; stations.len()],
            counts: vec![[GateCount::default(); 2]; stations.len() * object.len()],
            scratch: WindowScratch::default(),
        }
    }

    fn noise(&self) -> Noise {
        let o = &self.options;
        match o.model {
            MotionModel::ConstantVelocity => Noise {
                q: o.acceleration_psd,
                q_rot: o.angular_acceleration_psd,
            },
            MotionModel::ConstantAcceleration => Noise {
                q: o.jerk_psd,
                q_rot: o.angular_jerk_psd,
            },
        }
    }

    pub fn initialise(&mut self, time: f64, pose: &BToW, covariance: Option<&Matrix6<f64>>) {
        let (o, l) = (self.options, Self::L);
        self.time = time;
        self.p_time = time;
        self.rotation = *pose.rotation.rotation3();
        self.orientation = pose.quaternion();
        self.position = pose.translation + pose.matrix() * self.centroid.coords;
        self.velocity = Vector3::zeros();
        self.acceleration = Vector3::zeros();
        self.angular_velocity = Vector3::zeros();
        self.angular_acceleration = Vector3::zeros();
        self.bias = 0.0;
        self.window = None;
        let pose_cov = match covariance {
            Some(c) => {
                // From the origin to the centroid: δp_c = δp_o − R·[c]×·δθ.
                let mut t = about_origin(pose.rotation.rotation3(), &self.centroid);
                let off = -t.fixed_view::<3, 3>(0, 3).into_owned();
                t.fixed_view_mut::<3, 3>(0, 3).copy_from(&off);
                t * c * t.transpose()
            }
            None => {
                let (sp, sr) = (o.initial_position_sigma, o.initial_rotation_sigma);
                Matrix6::from_diagonal(&Vector6::new(
                    sp * sp,
                    sp * sp,
                    sp * sp,
                    sr * sr,
                    sr * sr,
                    sr * sr,
                ))
            }
        };
        let mut p = SMatrix::<f64, N, N>::zeros();
        for (i, a) in [l.p, l.r].into_iter().enumerate() {
            for (j, b) in [l.p, l.r].into_iter().enumerate() {
                p.fixed_view_mut::<3, 3>(a, b)
                    .copy_from(&pose_cov.fixed_view::<3, 3>(3 * i, 3 * j));
            }
        }
        let mut rates = vec![
            (l.v, o.initial_velocity_sigma),
            (l.w, o.initial_angular_velocity_sigma),
        ];
        if l.acc {
            rates.push((l.a, o.initial_acceleration_sigma));
            rates.push((l.al, o.initial_angular_acceleration_sigma));
        }
        for (x, s) in rates {
            for k in 0..3 {
                p[(x + k, x + k)] = s * s;
            }
        }
        p[(l.b, l.b)] = o.window_sigma * o.window_sigma;
        self.p = p;
        self.last_accepted = time;
        self.gated_run = 0;
        self.initialised = true;
    }

    pub fn pose(&self) -> BToW {
        Pose::new(
            self.rotation.into(),
            self.position - self.rotation * self.centroid.coords,
        )
    }

    /// The pose block of the error covariance, moved from the centroid to frame B's origin.
    pub fn pose_covariance(&self) -> Matrix6<f64> {
        let l = Self::L;
        let mut m = Matrix6::zeros();
        for (i, a) in [l.p, l.r].into_iter().enumerate() {
            for (j, b) in [l.p, l.r].into_iter().enumerate() {
                m.fixed_view_mut::<3, 3>(3 * i, 3 * j)
                    .copy_from(&self.p.fixed_view::<3, 3>(a, b));
            }
        }
        let t = about_origin(&self.rotation, &self.centroid);
        t * m * t.transpose()
    }

    pub fn velocity(&self) -> Vector3<f64> {
        self.velocity + self.rotation * self.angular_velocity.cross(&-self.centroid.coords)
    }

    pub fn predict(&mut self, time: f64) {
        let dt = time - self.time;
        if dt.is_nan() || dt <= 0.0 {
            return;
        }
        let l = Self::L;
        let half = dt * dt / 2.0;
        let phi = if l.acc {
            self.angular_velocity * dt + self.angular_acceleration * half
        } else {
            self.angular_velocity * dt
        };
        let dq = quat_exp(&phi);
        if l.acc {
            self.position += self.velocity * dt + self.acceleration * half;
            self.velocity += self.acceleration * dt;
            self.angular_velocity += self.angular_acceleration * dt;
        } else {
            self.position += self.velocity * dt;
        }
        self.orientation = UnitQuaternion::new_unchecked(self.orientation.into_inner() * dq.into_inner());
        self.orientation.renormalize_fast();
        self.rotation = self.orientation.to_rotation_matrix();
        self.time = time;
        // The covariance in steps of at least COVARIANCE_STEP, with the rates at the step's end.
        let dt = time - self.p_time;
        if dt >= COVARIANCE_STEP {
            let phi = if l.acc {
                self.angular_velocity * dt - self.angular_acceleration * (dt * dt / 2.0)
            } else {
                self.angular_velocity * dt
            };
            let a = quat_exp(&phi).inverse().to_rotation_matrix().into_inner();
            let noise = self.noise();
            propagate(&mut self.p, dt, &a, &right_jacobian(&phi), noise);
            self.p_time = time;
        }
    }

    pub fn update(&mut self, obs: &Observation) -> Update {
        let l = Self::L;
        if !self.initialised {
            return Update::Skipped(Skip::NotInitialised);
        }
        if !(obs.angle.is_finite() && obs.time.is_finite()) {
            return Update::Skipped(Skip::NotFinite);
        }
        if obs.station >= self.stations.len() {
            return Update::Skipped(Skip::UnknownStation);
        }
        let Some(sensor) = self.object.get(obs.sensor) else {
            return Update::Skipped(Skip::UnknownSensor);
        };
        if obs.time < self.time - self.options.max_lag {
            return Update::Skipped(Skip::OutOfOrder);
        }
        let sensor = *sensor;
        self.predict(obs.time);
        self.enter_window(obs);
        let lever = self.rotation * sensor;
        let station = &self.stations[obs.station];
        let Some((j, _, _)) = jacobian_at(station, &self.rotation, &lever, &self.position, &sensor, obs.axis)
        else {
            return Update::Skipped(Skip::Behind);
        };
        let residual = obs.angle - (j.angle + self.bias);
        // u = P·Hᵀ (H is zero but at δp, δθ and δb), from P's contiguous columns.
        let hp = [j.d_position.x, j.d_position.y, j.d_position.z];
        let hr = [j.d_rotation.x, j.d_rotation.y, j.d_rotation.z];
        let c = &self.p.data.0;
        let mut u = c[l.b];
        for k in 0..3 {
            for (x, (y, z)) in u.iter_mut().zip(c[l.p + k].iter().zip(&c[l.r + k])) {
                *x += hp[k] * y + hr[k] * z;
            }
        }
        let hu = (0..3)
            .map(|k| hp[k] * u[l.p + k] + hr[k] * u[l.r + k])
            .sum::<f64>()
            + u[l.b];
        let var = self.variance[obs.station];
        let s = hu + var;
        let distance = (residual * residual / s).sqrt();
        let index = obs.station * self.object.len() + obs.sensor;
        if distance.is_nan() || distance > self.options.gate {
            self.counts[index][obs.axis.index()].gated += 1;
            self.gated_run += 1;
            return Update::Gated { residual, distance };
        }
        let k: [f64; N] = std::array::from_fn(|i| u[i] / s);
        // The Joseph form (see `joseph`); a negative variance refuses the update.
        let mut lowest = f64::INFINITY;
        for i in 0..N {
            lowest = lowest.min(c[i][i] - 2.0 * k[i] * u[i] + s * (k[i] * k[i]));
        }
        if !(lowest >= 0.0 && lowest.is_finite()) {
            return Update::Skipped(Skip::Numerical);
        }
        joseph(&mut self.p, &k, &u, s);
        self.counts[index][obs.axis.index()].accepted += 1;
        let dx = SVector::<f64, N>::from(k) * residual;
        self.position += dx.fixed_rows::<3>(l.p);
        self.velocity += dx.fixed_rows::<3>(l.v);
        let dq = quat_exp(&dx.fixed_rows::<3>(l.r).into_owned());
        self.orientation = UnitQuaternion::new_unchecked(self.orientation.into_inner() * dq.into_inner());
        self.orientation.renormalize_fast();
        self.rotation = self.orientation.to_rotation_matrix();
        self.angular_velocity += dx.fixed_rows::<3>(l.w);
        if l.acc {
            self.acceleration += dx.fixed_rows::<3>(l.a);
            self.angular_acceleration += dx.fixed_rows::<3>(l.al);
        }
        self.bias += dx[l.b];
        self.last_accepted = obs.time;
        self.gated_run = 0;
        Update::Accepted { residual, distance }
    }

    /// Resets the window state when `obs` opens a new window.
    fn enter_window(&mut self, obs: &Observation) {
        let l = Self::L;
        if self.window != Some((obs.station, obs.window)) {
            self.window = Some((obs.station, obs.window));
            self.bias = 0.0;
            self.p.fixed_rows_mut::<1>(l.b).fill(0.0);
            self.p.fixed_columns_mut::<1>(l.b).fill(0.0);
            self.p[(l.b, l.b)] = self.options.window_sigma * self.options.window_sigma;
        }
    }

    /// The nominal state's predicted angle of `obs` at its own time (the covariance untouched)
    /// and the Jacobian row at the current state: for screening a window.
    fn screen_row(&self, obs: &Observation) -> Option<(f64, SVector<f64, N>)> {
        let l = Self::L;
        let dt = (obs.time - self.time).max(0.0);
        let half = dt * dt / 2.0;
        let (position, phi) = if l.acc {
            (
                self.position + self.velocity * dt + self.acceleration * half,
                self.angular_velocity * dt + self.angular_acceleration * half,
            )
        } else {
            (self.position + self.velocity * dt, self.angular_velocity * dt)
        };
        let rotation = (self.orientation * quat_exp(&phi)).to_rotation_matrix();
        let station = self.stations.get(obs.station)?;
        let sensor = self.object.get(obs.sensor)?;
        let (j, _, _) = jacobian_at(
            station,
            &rotation,
            &(rotation * sensor),
            &position,
            sensor,
            obs.axis,
        )?;
        let mut h = SVector::<f64, N>::zeros();
        h.fixed_rows_mut::<3>(l.p).copy_from(&j.d_position);
        h.fixed_rows_mut::<3>(l.r).copy_from(&j.d_rotation);
        h[l.b] = 1.0;
        Some((obs.angle - j.angle - self.bias, h))
    }

    /// One window's angles (any order; one station, one window): see `Ekf::update_window`.
    /// `each` is told what became of every angle (by its index in `window`); an angle screened
    /// out as an outlier is `Update::Gated` with its leave-one-out residual and distance.
    pub fn update_window(
        &mut self,
        window: &[Observation],
        gate: f64,
        mut each: impl FnMut(usize, Update),
    ) -> WindowUpdate {
        let mut out = WindowUpdate::default();
        // Taken for the window (and put back at the end), so that `self` stays free to update.
        let mut w = std::mem::take(&mut self.scratch);
        w.order.clear();
        w.order.extend(0..window.len());
        w.order
            .sort_by(|&a, &b| window[a].time.total_cmp(&window[b].time));
        w.outlier.clear();
        w.outlier.resize(window.len(), None);
        let same = window
            .iter()
            .all(|o| (o.station, o.window) == (window[0].station, window[0].window));
        if self.initialised
            && same
            && window.len() >= MIN_CONSENSUS
            && window[w.order[0]].time >= self.time - self.options.max_lag
        {
            self.predict(window[w.order[0]].time);
            self.enter_window(&window[0]);
            w.rows.clear();
            w.rows.extend(window.iter().map(|o| self.screen_row(o)));
            w.idx.clear();
            w.idx.extend((0..window.len()).filter(|&i| w.rows[i].is_some()));
            let m = w.idx.len();
            if m >= MIN_CONSENSUS {
                // S = H·P·Hᵀ + R over the window, and the innovations.
                // A row of H is zero but at δp, δθ and δb: P·h from those seven columns of P,
                // and h·u from those seven entries.
                let var = self.variance.get(window[0].station).copied().unwrap_or(0.0);
                let l = Self::L;
                let nonzero = [l.p, l.p + 1, l.p + 2, l.r, l.r + 1, l.r + 2, l.b];
                w.u.clear();
                w.u.extend(w.idx.iter().map(|&i| {
                    let h = w.rows[i].unwrap().1;
                    nonzero.iter().fold(SVector::<f64, N>::zeros(), |acc, &k| {
                        acc + self.p.column(k) * h[k]
                    })
                }));
                w.s.resize_mut(m, m, 0.0);
                w.r.resize_vertically_mut(m, 0.0);
                for (a, &i) in w.idx.iter().enumerate() {
                    let (residual, h) = w.rows[i].unwrap();
                    for (b, ub) in w.u.iter().enumerate() {
                        w.s[(a, b)] = nonzero.iter().map(|&k| h[k] * ub[k]).sum();
                    }
                    w.s[(a, a)] += var;
                    w.r[a] = residual;
                }
                // Leave one out: t_a = (S⁻¹r)_a / √(S⁻¹)_aa is angle a's innovation against
                // the prior and all the window's other angles, in σ. Drop the worst while it
                // is beyond the gate, keeping at least MIN_CONSENSUS − 1.
                w.active.clear();
                w.active.extend(0..m);
                while w.active.len() >= MIN_CONSENSUS {
                    let Some((worst, t)) = worst_left_out(&w.s, &w.r, &w.active, &mut w.cholesky) else {
                        break;
                    };
                    if t.is_nan() || t <= gate {
                        break;
                    }
                    w.outlier[w.idx[w.active[worst]]] = Some((w.r[w.active[worst]], t));
                    w.active.remove(worst);
                }
            }
        }
        for &i in &w.order {
            if let Some((residual, distance)) = w.outlier[i] {
                each(i, Update::Gated { residual, distance });
                let o = &window[i];
                if let Some(c) = self.counts.get_mut(o.station * self.object.len() + o.sensor) {
                    c[o.axis.index()].gated += 1;
                }
                self.gated_run += 1;
                out.outliers += 1;
                continue;
            }
            let u = self.update(&window[i]);
            match u {
                Update::Accepted { .. } => out.accepted += 1,
                Update::Gated { .. } => out.gated += 1,
                Update::Skipped(_) => out.skipped += 1,
            }
            each(i, u);
        }
        self.scratch = w;
        out
    }

    /// A copy without the object, stations and counts (for extrapolation).
    pub fn clone_state(&self) -> Self {
        Filter {
            object: Vec::new(),
            stations: Vec::new(),
            counts: Vec::new(),
            variance: Vec::new(),
            scratch: WindowScratch::default(),
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::worst_left_out;
    use nalgebra::{DMatrix, DVector};

    /// The hand-made screen gives what the textbook form gives: `(S⁻¹r)_a / √(S⁻¹)_aa` from
    /// nalgebra's inverse, on subsets of a random positive definite `S`, and refuses a matrix
    /// that is not positive definite.
    #[test]
    fn the_leave_one_out_screen_is_the_inverse_form() {
        // The project's generator (the same sequence as written out here before).
        let mut rng = crate::bench_inputs::Lcg(7);
        let mut next = || rng.uniform() - 0.5;
        for m in [3usize, 5, 9, 16] {
            let a = DMatrix::from_fn(m, m + 2, |_, _| next());
            let s = &a * a.transpose() + DMatrix::identity(m, m) * 0.1;
            let r = DVector::from_fn(m, |_, _| next());
            for active in [
                (0..m).collect::<Vec<_>>(),
                (0..m).filter(|i| i % 3 != 1).collect(),
            ] {
                let k = active.len();
                let sub = DMatrix::from_fn(k, k, |x, y| s[(active[x], active[y])]);
                let inv = sub.clone().cholesky().unwrap().inverse();
                let y = &inv * DVector::from_fn(k, |x, _| r[active[x]]);
                let want = (0..k)
                    .map(|x| (x, (y[x] / inv[(x, x)].sqrt()).abs()))
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                let got = worst_left_out(&s, &r, &active, &mut Vec::new()).unwrap();
                assert_eq!(got.0, want.0);
                assert!(
                    (got.1 - want.1).abs() < 1e-10 * want.1.max(1.0),
                    "{got:?} vs {want:?}"
                );
            }
        }
        let not_pd = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(worst_left_out(&not_pd, &DVector::zeros(3), &[0, 1, 2], &mut Vec::new()).is_none());
    }
}

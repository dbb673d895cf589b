//! The filter for either motion model, generic over the error state's size (13 or 19, see
//! [`super::motion`]) so that both are fixed-size and share one update.

use super::covariance::{joseph, propagate, quat_exp, right_jacobian, Layout, Noise};
use super::{EkfOptions, GateCount, MotionModel, Skip, Update};
use crate::track::model::jacobian_at;
use crate::track::{about_origin, centroid, BodyPose, Observation, Station};
use nalgebra::{Matrix6, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

#[derive(Debug, Clone)]
pub(crate) struct Filter<const N: usize> {
    /// Sensors relative to their centroid, frame B.
    pub object: Vec<Vector3<f64>>,
    pub centroid: Vector3<f64>,
    pub stations: Vec<Station>,
    pub options: EkfOptions,
    pub initialised: bool,
    pub time: f64,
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
    pub counts: Vec<GateCount>,
}

impl<const N: usize> Filter<N> {
    const L: Layout = Layout::of(N);

    pub fn new(object: &[Vector3<f64>], stations: &[Station], options: EkfOptions) -> Self {
        let c = centroid(object);
        Filter {
            object: object.iter().map(|s| s - c).collect(),
            centroid: c,
            stations: stations.to_vec(),
            options,
            initialised: false,
            time: 0.0,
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
            counts: vec![GateCount::default(); stations.len() * object.len()],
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

    pub fn initialise(&mut self, time: f64, pose: &BodyPose, covariance: Option<&Matrix6<f64>>) {
        let (o, l) = (self.options, Self::L);
        self.time = time;
        self.rotation = pose.rotation;
        self.orientation = UnitQuaternion::from_rotation_matrix(&pose.rotation);
        self.position = pose.position + pose.rotation * self.centroid;
        self.velocity = Vector3::zeros();
        self.acceleration = Vector3::zeros();
        self.angular_velocity = Vector3::zeros();
        self.angular_acceleration = Vector3::zeros();
        self.bias = 0.0;
        self.window = None;
        let pose_cov = match covariance {
            Some(c) => {
                // From the origin to the centroid: δp_c = δp_o − R·[c]×·δθ.
                let mut t = about_origin(&pose.rotation, &self.centroid);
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
        self.initialised = true;
    }

    pub fn pose(&self) -> BodyPose {
        BodyPose::new(self.rotation, self.position - self.rotation * self.centroid)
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
        self.velocity + self.rotation * self.angular_velocity.cross(&-self.centroid)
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
        let a = dq.inverse().to_rotation_matrix().into_inner();
        let noise = self.noise();
        propagate(&mut self.p, dt, &a, &right_jacobian(&phi), noise);
        self.time = time;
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
        if self.window != Some((obs.station, obs.window)) {
            self.window = Some((obs.station, obs.window));
            self.bias = 0.0;
            self.p.fixed_rows_mut::<1>(l.b).fill(0.0);
            self.p.fixed_columns_mut::<1>(l.b).fill(0.0);
            self.p[(l.b, l.b)] = self.options.window_sigma * self.options.window_sigma;
        }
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
        let var = self.options.angle_sigma * self.options.angle_sigma;
        let s = hu + var;
        let distance = (residual * residual / s).sqrt();
        let index = obs.station * self.object.len() + obs.sensor;
        if distance.is_nan() || distance > self.options.gate {
            self.counts[index].gated += 1;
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
        self.counts[index].accepted += 1;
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
        Update::Accepted { residual, distance }
    }

    /// A copy without the object, stations and counts (for extrapolation).
    pub fn clone_state(&self) -> Self {
        Filter {
            object: Vec::new(),
            stations: Vec::new(),
            counts: Vec::new(),
            ..*self
        }
    }
}

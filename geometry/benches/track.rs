//! The tracking filter's cost per sweep angle (predict to the angle's time + one scalar update
//! with the factory calibration in the model), on the synthetic two-station recording of
//! `geometry::track::synthetic` (8 sensors, ~0.5 m/s and ~90°/s, 30 µrad noise). Target: ≤ 1 µs
//! per angle.
//!
//! Baselines timed in the same run on the same angles:
//! * `dynamic`: the same constant-velocity filter written the direct way with nalgebra's
//!   dynamic `DMatrix` (dense `F·P·Fᵀ + Q`, dense Joseph form `(I − KH)·P·(I − KH)ᵀ + K·R·Kᵀ`),
//!   the measurement model shared;
//! * `joint pose per cycle`: no filter, one LM pose (`track::joint::joint_pose`) from each A/B
//!   cycle's angles, warm-started from the previous one; reported per angle it consumes.
//!
//! `fixed, by window` is `Ekf::update_window` (each window's angles screened against each
//! other first). `survey` times the station solve of a 10 s moving recording.
//!
//! Each measurement runs the whole recording from a fresh initialisation (the filter needs its
//! angles in time order), and criterion's throughput gives the time per angle.

use criterion::{black_box, criterion_group, BenchmarkId, Criterion, Throughput};
use lighthouse_geometry::frames::{BToW, Point, B};
use lighthouse_geometry::track::ekf::{Ekf, EkfOptions, MotionModel};
use lighthouse_geometry::track::joint::{joint_pose, JointOptions};
use lighthouse_geometry::track::model::predict_angle_with_jacobian;
use lighthouse_geometry::track::survey::{solve_stations, SurveyOptions};
use lighthouse_geometry::track::synthetic::{moving_scene, sweep, Noise, Scene};
use lighthouse_geometry::track::{Observation, Station};
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use std::time::Duration;

/// The constant-velocity error-state filter of `track::ekf` (13 states, same model, same
/// options), with `DMatrix` everywhere: the baseline.
struct Dynamic {
    /// Relative to the centroid, which the state moves about.
    object: Vec<Point<B>>,
    stations: Vec<Station>,
    o: EkfOptions,
    time: f64,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    orientation: UnitQuaternion<f64>,
    angular_velocity: Vector3<f64>,
    bias: f64,
    window: Option<(usize, u64)>,
    p: DMatrix<f64>,
}

impl Dynamic {
    fn new(object: &[Point<B>], stations: &[Station], o: EkfOptions, time: f64, pose: &BToW) -> Self {
        let c = Point::mean(object).unwrap().coords;
        let mut p = DMatrix::zeros(13, 13);
        for k in 0..3 {
            p[(k, k)] = o.initial_position_sigma.powi(2);
            p[(3 + k, 3 + k)] = o.initial_velocity_sigma.powi(2);
            p[(6 + k, 6 + k)] = o.initial_rotation_sigma.powi(2);
            p[(9 + k, 9 + k)] = o.initial_angular_velocity_sigma.powi(2);
        }
        Dynamic {
            object: object.iter().map(|&s| s - c).collect(),
            stations: stations.to_vec(),
            o,
            time,
            position: pose.translation + pose.matrix() * c,
            velocity: Vector3::zeros(),
            orientation: pose.quaternion(),
            angular_velocity: Vector3::zeros(),
            bias: 0.0,
            window: None,
            p,
        }
    }

    fn update(&mut self, obs: &Observation) -> bool {
        let dt = obs.time - self.time;
        if dt > 0.0 {
            let w = self.angular_velocity * dt;
            let dq = UnitQuaternion::from_scaled_axis(w);
            self.position += self.velocity * dt;
            self.orientation *= dq;
            let mut f = DMatrix::<f64>::identity(13, 13);
            let a = dq.inverse().to_rotation_matrix().into_inner();
            for i in 0..3 {
                f[(i, 3 + i)] = dt;
                for j in 0..3 {
                    f[(6 + i, 6 + j)] = a[(i, j)];
                }
                f[(6 + i, 9 + i)] = dt;
            }
            let mut q = DMatrix::<f64>::zeros(13, 13);
            for (x, y, s) in [
                (0, 3, self.o.acceleration_psd),
                (6, 9, self.o.angular_acceleration_psd),
            ] {
                for k in 0..3 {
                    q[(x + k, x + k)] = s * dt * dt * dt / 3.0;
                    q[(x + k, y + k)] = s * dt * dt / 2.0;
                    q[(y + k, x + k)] = s * dt * dt / 2.0;
                    q[(y + k, y + k)] = s * dt;
                }
            }
            self.p = &f * &self.p * f.transpose() + q;
            self.time = obs.time;
        }
        if self.window != Some((obs.station, obs.window)) {
            self.window = Some((obs.station, obs.window));
            self.bias = 0.0;
            for i in 0..13 {
                self.p[(12, i)] = 0.0;
                self.p[(i, 12)] = 0.0;
            }
            self.p[(12, 12)] = self.o.window_sigma.powi(2);
        }
        let rotation = self.orientation.to_rotation_matrix();
        let pose = BToW::new(rotation.into(), self.position);
        let Some(j) = predict_angle_with_jacobian(
            &self.stations[obs.station],
            &pose,
            &self.object[obs.sensor],
            obs.axis,
        ) else {
            return false;
        };
        let mut h = DMatrix::<f64>::zeros(1, 13);
        for k in 0..3 {
            h[(0, k)] = j.d_position[k];
            h[(0, 6 + k)] = j.d_rotation[k];
        }
        h[(0, 12)] = 1.0;
        let r = self.o.angle_sigma.powi(2);
        let s = (&h * &self.p * h.transpose())[(0, 0)] + r;
        let residual = obs.angle - j.angle - self.bias;
        if residual * residual / s > self.o.gate * self.o.gate {
            return false;
        }
        let k: DVector<f64> = (&self.p * h.transpose()).column(0) / s;
        let ikh = DMatrix::<f64>::identity(13, 13) - &k * &h;
        self.p = &ikh * &self.p * ikh.transpose() + &k * k.transpose() * r;
        let dx = &k * residual;
        self.position += Vector3::new(dx[0], dx[1], dx[2]);
        self.velocity += Vector3::new(dx[3], dx[4], dx[5]);
        self.orientation *= UnitQuaternion::from_scaled_axis(Vector3::new(dx[6], dx[7], dx[8]));
        self.angular_velocity += Vector3::new(dx[9], dx[10], dx[11]);
        self.bias += dx[12];
        true
    }
}

fn inputs() -> (Scene, Vec<Observation>, BToW) {
    let scene = moving_scene();
    let obs = sweep(&scene, &Noise::plain(5), 0, 240);
    let start = scene.path.pose(obs[0].time);
    (scene, obs, start)
}

fn bench(c: &mut Criterion) {
    let (scene, obs, start) = inputs();
    let mut g = c.benchmark_group("track angle");
    g.throughput(Throughput::Elements(obs.len() as u64));
    g.measurement_time(Duration::from_secs(4));
    for (name, model) in [
        ("constant velocity", MotionModel::ConstantVelocity),
        ("constant acceleration", MotionModel::ConstantAcceleration),
    ] {
        let options = EkfOptions {
            model,
            ..EkfOptions::default()
        };
        g.bench_function(BenchmarkId::new("fixed", name), |b| {
            b.iter(|| {
                let mut f = Ekf::new(&scene.object, &scene.stations, options);
                f.initialise(obs[0].time, &start, None);
                for o in &obs {
                    black_box(f.update(black_box(o)));
                }
                f.pose()
            })
        });
    }
    let windows: Vec<&[Observation]> = obs.chunk_by(|a, b| a.window == b.window).collect();
    g.bench_function(
        BenchmarkId::new("fixed, by window", "constant acceleration"),
        |b| {
            b.iter(|| {
                let mut f = Ekf::new(&scene.object, &scene.stations, EkfOptions::default());
                f.initialise(obs[0].time, &start, None);
                for w in &windows {
                    black_box(f.update_window(black_box(w)));
                }
                f.pose()
            })
        },
    );
    g.bench_function(BenchmarkId::new("dynamic", "constant velocity"), |b| {
        b.iter(|| {
            let mut f = Dynamic::new(
                &scene.object,
                &scene.stations,
                EkfOptions::default(),
                obs[0].time,
                &start,
            );
            for o in &obs {
                black_box(f.update(black_box(o)));
            }
            f.position
        })
    });
    let cycles: Vec<&[Observation]> = obs.chunk_by(|a, b| a.window / 4 == b.window / 4).collect();
    g.bench_function("joint pose per cycle", |b| {
        b.iter(|| {
            let mut pose = start;
            for cyc in &cycles {
                if let Ok(s) = joint_pose(
                    &scene.object,
                    &scene.stations,
                    cyc,
                    &pose,
                    &JointOptions::default(),
                ) {
                    pose = s.pose;
                }
            }
            pose
        })
    });
    g.finish();
    // The station survey of a 10 s moving recording: 300 samples (pose, rates and
    // accelerations each), both stations' angles.
    let long = sweep(&scene, &Noise::plain(8), 0, 1200);
    let fcal = [scene.stations[0].fcal, scene.stations[1].fcal];
    let mut g = c.benchmark_group("survey");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    g.bench_function("moving, 10 s, 300 samples", |b| {
        b.iter(|| solve_stations(&scene.object, fcal, black_box(&long), &SurveyOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);

/// `TRACK_PROFILE=N` runs the fixed-size filter (constant acceleration; `TRACK_MODEL=cv`:
/// constant velocity, `TRACK_MODEL=dynamic`: the `DMatrix` baseline) over the recording N
/// times and exits (for instruction counts on a busy
/// machine: `valgrind --tool=callgrind`).
fn main() {
    if let Some(n) = std::env::var("TRACK_PROFILE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let (scene, obs, start) = inputs();
        if std::env::var("TRACK_MODEL").as_deref() == Ok("dynamic") {
            let mut acc = 0.0;
            for _ in 0..n {
                let mut f = Dynamic::new(
                    &scene.object,
                    &scene.stations,
                    EkfOptions::default(),
                    obs[0].time,
                    &start,
                );
                for o in &obs {
                    black_box(f.update(black_box(o)));
                }
                acc += f.position.x;
            }
            println!("{acc:e}");
            return;
        }
        let model = match std::env::var("TRACK_MODEL").as_deref() {
            Ok("cv") => MotionModel::ConstantVelocity,
            _ => MotionModel::ConstantAcceleration,
        };
        let options = EkfOptions {
            model,
            ..EkfOptions::default()
        };
        let mut acc = 0.0;
        for _ in 0..n {
            let mut f = Ekf::new(&scene.object, &scene.stations, options);
            f.initialise(obs[0].time, &start, None);
            for o in &obs {
                black_box(f.update(black_box(o)));
            }
            acc += f.pose().translation.x;
        }
        println!("{acc:e}");
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}

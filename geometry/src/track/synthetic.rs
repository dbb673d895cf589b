//! A deterministic synthetic recording for the tracking tests and benches: a rigid object of
//! eight sensors (normals included) on a smooth path, two base stations with real stations'
//! factory calibrations, and every sweep angle at its own time.
//!
//! The timing is LH1's: windows of 1/120 s in the order A-axis0, A-axis1, B-axis0, B-axis1;
//! a sweep crosses a sensor when the rotor angle `π·(t − t_window)/W − π/2` equals the angle the
//! station measures for where the sensor *is at that moment* (solved by fixed-point iteration:
//! the sensor's angle moves ~10⁻³ as fast as the rotor). Noise: independent Gaussian angle
//! noise, optionally a common-mode error per window (a sync flash detected early or late shifts
//! every angle of its window, `shared/spec/lighthouse-v1.md`), optionally one sensor biased
//! from one station. Everything comes from fixed-seed integer streams ([`Lcg`]).

use super::model::{angle_of_point, facing_cosine};
use super::{Observation, Station};
use crate::bench_inputs::Lcg;
use crate::frames::{BToW, Direction, Point, Pose, Rotation, B, W};
use lighthouse_lh1::{Axis, Fcal, WINDOW_S};
use nalgebra::{Rotation3, Vector3};
use std::f64::consts::PI;

/// The factory calibration of base station 0xF77E21F3 (the real recording's, `lh1` tests).
pub fn fcal_a() -> Fcal {
    Fcal {
        phase: [0.022842, 0.029099],
        tilt: [-0.009453, -0.007851],
        curve: [0.002314, 0.002054],
        gibphase: [1.810547, -1.176758],
        gibmag: [0.020615, -0.012276],
    }
}

/// The factory calibration of base station 0x0AA54F65 (the same recording's other station).
pub fn fcal_b() -> Fcal {
    Fcal {
        phase: [0.058624, 0.062164],
        tilt: [0.001343, 0.000079],
        curve: [-0.001910, -0.003613],
        gibphase: [2.890625, 0.024002],
        gibmag: [0.004730, -0.004017],
    }
}

/// Eight sensors of a tracker-sized object (about 0.12 m across, not coplanar) and their unit
/// normals, in a frame B whose origin is 4 cm off the sensors' centroid.
pub fn object() -> (Vec<Point<B>>, Vec<Direction<B>>) {
    let offset = Vector3::new(0.02, -0.01, 0.03);
    let mut s = Vec::new();
    let mut n = Vec::new();
    let tilt = 40f64.to_radians();
    for k in 0..6 {
        let a = k as f64 * PI / 3.0 + 0.1;
        s.push(
            Point::new(
                0.06 * a.cos(),
                0.06 * a.sin(),
                if k % 2 == 0 { 0.0 } else { 0.02 },
            ) + offset,
        );
        n.push(Direction::new_unchecked(Vector3::new(
            a.cos() * tilt.sin(),
            a.sin() * tilt.sin(),
            tilt.cos(),
        )));
    }
    s.push(Point::new(0.015, 0.01, 0.045) + offset);
    n.push(Direction::z_axis());
    s.push(Point::new(-0.02, -0.015, 0.04) + offset);
    n.push(Direction::z_axis());
    (s, n)
}

/// A station at `origin` looking at `target`, its y axis as close to W's as it can be.
pub fn looking_at(origin: Point<W>, target: Point<W>, fcal: Option<Fcal>) -> Station {
    let z = (target - origin).normalize();
    let x = Vector3::y().cross(&z).normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_basis_unchecked(&[x, y, z]);
    Station::new(Pose::new(r.into(), origin.coords), fcal)
}

/// A smooth path: position and rotation vector as sums of sinusoids about a centre pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Path {
    pub centre: BToW,
    /// Per axis: amplitude (m), angular frequency (rad/s), phase (rad).
    pub position: [[f64; 3]; 3],
    /// Per axis of the body-frame rotation vector: amplitude (rad), angular frequency, phase.
    pub rotation: [[f64; 3]; 3],
}

impl Path {
    /// Standing still at `pose`.
    pub fn still(pose: BToW) -> Self {
        Path {
            centre: pose,
            position: [[0.0; 3]; 3],
            rotation: [[0.0; 3]; 3],
        }
    }

    /// The pose at time `t`: `R = R_centre·exp([θ(t)]×)`, `p = p_centre + x(t)`.
    pub fn pose(&self, t: f64) -> BToW {
        let wave = |c: &[[f64; 3]; 3]| Vector3::from_fn(|i, _| c[i][0] * (c[i][1] * t + c[i][2]).sin());
        let turn: Rotation<B, B> = Rotation3::new(wave(&self.rotation)).into();
        Pose::new(
            self.centre.rotation * turn,
            self.centre.translation + wave(&self.position),
        )
    }

    /// The velocity of frame B's origin and the body-frame angular velocity at `t` (central
    /// differences of [`Path::pose`], 1 µs: exact to ~1e-9 for these paths).
    pub fn rates(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let h = 1e-6;
        let (a, b) = (self.pose(t - h), self.pose(t + h));
        let v = (b.translation - a.translation) / (2.0 * h);
        let w = (a.rotation.inverse() * b.rotation).rotation3().scaled_axis() / (2.0 * h);
        (v, w)
    }
}

/// The scene: the object, its normals, the stations (true poses and calibrations) and a path.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub object: Vec<Point<B>>,
    pub normals: Vec<Direction<B>>,
    pub stations: Vec<Station>,
    pub path: Path,
}

/// The object's centre 2.3 m in front of station 0 (the reference: W = its frame C); station 1
/// 2.4 m from it, to the side and above, 55° apart as seen from the object; the object's +z
/// halfway between them.
pub fn two_stations() -> (Vec<Station>, BToW) {
    let centre = Point::new(0.1, -0.1, 2.3);
    let s0 = Station::reference(Some(fcal_a()));
    let s1 = looking_at(Point::new(1.9, 0.4, 0.9), centre, Some(fcal_b()));
    let to0 = (s0.pose.origin() - centre).normalize();
    let to1 = (s1.pose.origin() - centre).normalize();
    let face = (to0 + to1).normalize();
    let r = Rotation3::rotation_between(&Vector3::z(), &face).unwrap();
    (
        vec![s0, s1],
        Pose::new(r.into(), centre.coords - r * centroid_offset().coords),
    )
}

fn centroid_offset() -> Point<B> {
    super::centroid(&object().0)
}

/// A hand-held motion: about 0.5 m/s RMS speed (peak accelerations 1.2–2.5 m/s²) and about 90°/s
/// RMS angular speed (peak angular accelerations 5–8 rad/s²) about the scene's centre pose.
pub fn hand_held(centre: BToW) -> Path {
    Path {
        centre,
        position: [[0.10, 5.0, 0.3], [0.06, 6.3, 1.9], [0.07, 4.1, 4.0]],
        rotation: [[0.30, 4.5, 0.7], [0.25, 5.5, 2.6], [0.35, 3.7, 5.1]],
    }
}

/// The moving scene the tests use: [`object`], [`two_stations`], [`hand_held`].
pub fn moving_scene() -> Scene {
    let (object, normals) = object();
    let (stations, centre) = two_stations();
    Scene {
        object,
        normals,
        stations,
        path: hand_held(centre),
    }
}

/// The same object standing still at the centre pose.
pub fn static_scene() -> Scene {
    let mut s = moving_scene();
    s.path = Path::still(s.path.centre);
    s
}

/// What goes wrong with the angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Independent Gaussian noise of every angle, radians.
    pub angle_sigma: f64,
    /// Gaussian error common to all angles of one window, radians.
    pub window_sigma: f64,
    /// `(station, sensor, bias)`: this sensor's angles from this station are all `bias` off
    /// (both axes).
    pub biased: Option<(usize, usize, f64)>,
    pub seed: u64,
}

impl Noise {
    /// 30 µrad of independent noise, nothing else.
    pub fn plain(seed: u64) -> Self {
        Noise {
            angle_sigma: 30e-6,
            window_sigma: 0.0,
            biased: None,
            seed,
        }
    }
}

/// Sensors take a station's sweep only when facing it within this cosine (about 80°).
pub const FACING_COSINE: f64 = 0.17;

/// The sweep angles of windows `first..first + count` (window `k` opens at `k·W`, its station
/// `(k / 2) mod 2`, its axis `k mod 2`), in time order. A station index beyond the scene's
/// stations sweeps nothing (its windows stay dark).
pub fn sweep(scene: &Scene, noise: &Noise, first: u64, count: u64) -> Vec<Observation> {
    let mut rng = Lcg(noise.seed ^ 0x9E37_79B9_7F4A_7C15);
    let omega = PI / WINDOW_S;
    let mut out = Vec::new();
    for k in first..first + count {
        let station_index = ((k / 2) % 2) as usize;
        let axis = if k % 2 == 0 { Axis::Theta } else { Axis::Phi };
        let common = noise.window_sigma * rng.normal();
        let Some(station) = scene.stations.get(station_index) else {
            continue;
        };
        let t0 = k as f64 * WINDOW_S;
        let start = out.len();
        let mid = scene.path.pose(t0 + WINDOW_S / 2.0);
        for (j, s) in scene.object.iter().enumerate() {
            if facing_cosine(station, &mid, s, &scene.normals[j]) < FACING_COSINE {
                continue;
            }
            // t = t0 + (m(t) + π/2)/ω, iterated from the window's middle.
            let mut t = t0 + WINDOW_S / 2.0;
            let mut m = 0.0;
            let mut ok = true;
            for _ in 0..4 {
                let p = scene.path.pose(t).transform(s);
                match angle_of_point(station, &p, axis) {
                    Some(a) if a.abs() < lighthouse_lh1::FIELD_OF_VIEW => m = a,
                    _ => {
                        ok = false;
                        break;
                    }
                }
                t = t0 + (m + PI / 2.0) / omega;
            }
            if !ok {
                continue;
            }
            let mut angle = m + noise.angle_sigma * rng.normal() + common;
            if let Some((bs, bj, b)) = noise.biased {
                if bs == station_index && bj == j {
                    angle += b;
                }
            }
            out.push(Observation {
                time: t,
                window: k,
                station: station_index,
                sensor: j,
                axis,
                angle,
            });
        }
        out[start..].sort_by(|a, b| a.time.total_cmp(&b.time));
    }
    out
}

//! A free object carried by hand: a smooth random path of frame B in W, seeded.
//!
//! Why sums of sinusoids: a hand's motion is smooth (no steps in velocity), stays in a region
//! in front of the stations (a random walk would drift out of view), and its speed and turn
//! rate are bounded. Each of the six coordinates — the position of B's origin (x, y, z) and the
//! rotation vector `r` of the attitude, `R_WB = R_rest · Exp(r)` — is a sum of `harmonics`
//! sinusoids with random phases, weights in [0.5, 1] and periods drawn log-uniformly from
//! `periods` (position) or `turn_periods` (attitude). The sums are then scaled so that over
//! the run's own duration the RMS speed of B's origin is exactly `speed` and the RMS angular
//! rate of B exactly `angular_rate_deg` (the angular velocity is `J_r(r)·ṙ`, J_r the right
//! Jacobian of SO(3), so the attitude's scale is found by a few fixed-point steps). Being a
//! finite sum of sinusoids, speed and turn rate are bounded by the sums of the terms' peak
//! rates ([`FreePath::speed_bound`], [`FreePath::rate_bound`]); the position stays within the
//! sum of the amplitudes of `center`, about `speed·P/(2π√3)` per axis for periods P.
//!
//! `R_rest` faces B's +z to the `face` point (default: the stations' mean position), with B's
//! +y as close to W's up as that allows.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

use super::Pose;
use crate::scene::FreeSpec;

/// Samples per second over which the RMS rates are made exact.
const RATE_SAMPLES_PER_S: f64 = 500.0;

/// One coordinate: `Σ a·sin(ω·t + φ)`, as (a, ω, φ).
#[derive(Clone, Debug, Default, PartialEq)]
struct Harmonics(Vec<(f64, f64, f64)>);

impl Harmonics {
    fn draw(n: usize, periods: [f64; 2], rng: &mut ChaCha8Rng) -> Harmonics {
        let (lo, hi) = (periods[0].ln(), periods[1].ln());
        Harmonics(
            (0..n)
                .map(|_| {
                    let weight = rng.gen_range(0.5..=1.0);
                    let p = if hi > lo {
                        rng.gen_range(lo..hi).exp()
                    } else {
                        periods[0]
                    };
                    let w = TAU / p;
                    // Each term contributes a rate ∝ its weight.
                    (weight / w, w, rng.gen_range(0.0..TAU))
                })
                .collect(),
        )
    }
    fn at(&self, t: f64) -> f64 {
        self.0.iter().map(|&(a, w, p)| a * (w * t + p).sin()).sum()
    }
    fn rate(&self, t: f64) -> f64 {
        self.0.iter().map(|&(a, w, p)| a * w * (w * t + p).cos()).sum()
    }
    fn scale(&mut self, s: f64) {
        self.0.iter_mut().for_each(|t| t.0 *= s);
    }
    fn peak_rate(&self) -> f64 {
        self.0.iter().map(|&(a, w, _)| (a * w).abs()).sum()
    }
}

/// A drawn path.
#[derive(Clone, Debug)]
pub struct FreePath {
    pub center: Vector3<f64>,
    /// `R_WB` about which the attitude moves.
    pub rest: Rotation3<f64>,
    /// The run's length, world seconds.
    pub duration: f64,
    position: [Harmonics; 3],
    attitude: [Harmonics; 3],
}

/// `[v]×`.
fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The right Jacobian of SO(3) at `r`: the body angular velocity of `Exp(r(t))` is `J_r(r)·ṙ`.
pub fn right_jacobian(r: &Vector3<f64>) -> Matrix3<f64> {
    let th = r.norm();
    let k = hat(r);
    if th < 1e-6 {
        return Matrix3::identity() - 0.5 * k + k * k / 6.0;
    }
    let th2 = th * th;
    Matrix3::identity() - (1.0 - th.cos()) / th2 * k + (th - th.sin()) / (th2 * th) * k * k
}

/// The attitude facing B's +z to `face` from `center`, B's +y as close to W's up as it allows.
pub fn facing(center: &Vector3<f64>, face: &Vector3<f64>) -> Rotation3<f64> {
    let z = (face - center).normalize();
    let up = if z.z.abs() > 0.999 {
        Vector3::x()
    } else {
        Vector3::z()
    };
    let y = (up - z * z.dot(&up)).normalize();
    let x = y.cross(&z);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]))
}

impl FreePath {
    /// Draws the path of `spec` lasting `duration` seconds; `face` is where B's +z points on
    /// average (the scene's `face`, or the stations' mean).
    pub fn draw(spec: &FreeSpec, duration: f64, face: &Vector3<f64>, rng: &mut ChaCha8Rng) -> FreePath {
        let n = spec.harmonics;
        let position = [0, 1, 2].map(|_| Harmonics::draw(n, spec.periods, rng));
        let attitude = [0, 1, 2].map(|_| Harmonics::draw(n, spec.turn_periods, rng));
        let center = Vector3::from(spec.center);
        let mut path = FreePath {
            center,
            rest: facing(&center, face),
            duration,
            position,
            attitude,
        };
        let samples = ((duration * RATE_SAMPLES_PER_S).ceil() as usize).max(1000);
        let times: Vec<f64> = (0..samples)
            .map(|k| (k as f64 + 0.5) * duration / samples as f64)
            .collect();
        let rms = |f: &dyn Fn(f64) -> f64| {
            (times.iter().map(|&t| f(t).powi(2)).sum::<f64>() / samples as f64).sqrt()
        };
        // Speed is linear in the scale: one step.
        let v = rms(&|t| path.velocity(t).norm());
        let s = if v > 0.0 { spec.speed / v } else { 0.0 };
        path.position.iter_mut().for_each(|h| h.scale(s));
        // The turn rate almost is: a few fixed-point steps.
        let target = spec.angular_rate_deg.to_radians();
        for _ in 0..8 {
            let w = rms(&|t| path.angular_velocity(t).norm());
            if w <= 0.0 || target == 0.0 {
                path.attitude.iter_mut().for_each(|h| h.scale(0.0));
                break;
            }
            let s = target / w;
            path.attitude.iter_mut().for_each(|h| h.scale(s));
            if (s - 1.0).abs() < 1e-12 {
                break;
            }
        }
        path
    }

    fn rotation_vector(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.attitude[0].at(t),
            self.attitude[1].at(t),
            self.attitude[2].at(t),
        )
    }

    /// Frame B in W at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let d = Vector3::new(
            self.position[0].at(t),
            self.position[1].at(t),
            self.position[2].at(t),
        );
        Pose::Free {
            rotation: self.rest * Rotation3::new(self.rotation_vector(t)),
            origin: self.center + d,
        }
    }

    /// Velocity of B's origin in W, m/s.
    pub fn velocity(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.position[0].rate(t),
            self.position[1].rate(t),
            self.position[2].rate(t),
        )
    }

    /// Angular velocity of B in frame B, rad/s.
    pub fn angular_velocity(&self, t: f64) -> Vector3<f64> {
        let r = self.rotation_vector(t);
        let rd = Vector3::new(
            self.attitude[0].rate(t),
            self.attitude[1].rate(t),
            self.attitude[2].rate(t),
        );
        right_jacobian(&r) * rd
    }

    /// No speed exceeds this, m/s.
    pub fn speed_bound(&self) -> f64 {
        self.position
            .iter()
            .map(|h| h.peak_rate().powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// A bound of the rotation vector's rate, rad/s (the angular rate is within a few per
    /// cent of it for attitudes within a radian of rest).
    pub fn rate_bound(&self) -> f64 {
        self.attitude
            .iter()
            .map(|h| h.peak_rate().powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Stream};

    fn path() -> FreePath {
        let spec = FreeSpec::default();
        FreePath::draw(
            &spec,
            30.0,
            &Vector3::new(2.0, 0.0, 2.0),
            &mut stream(5, Stream::Motion, 0),
        )
    }

    #[test]
    fn rms_speed_and_turn_rate_are_as_asked() {
        let p = path();
        let n = 30_000;
        let (mut v2, mut w2) = (0.0, 0.0);
        for k in 0..n {
            let t = (k as f64 + 0.25) * 30.0 / n as f64;
            v2 += p.velocity(t).norm_squared();
            w2 += p.angular_velocity(t).norm_squared();
        }
        let (v, w) = ((v2 / n as f64).sqrt(), (w2 / n as f64).sqrt());
        assert!((v / 0.5 - 1.0).abs() < 1e-3, "speed {v}");
        assert!((w / 90f64.to_radians() - 1.0).abs() < 1e-3, "turn rate {w}");
        assert!(p.speed_bound() > v && p.speed_bound() < 5.0 * v);
    }

    #[test]
    fn poses_are_rotations_and_rates_are_derivatives() {
        let p = path();
        let h = 1e-4;
        for t in [0.5, 3.3, 17.9, 29.0] {
            let (a, b) = (p.pose(t - h), p.pose(t + h));
            let r = p.pose(t).rotation().into_inner();
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
            let v = (b.origin() - a.origin()) / (2.0 * h);
            assert!((v - p.velocity(t)).norm() < 1e-6);
            // Body angular velocity: log(Rᵀ(t − h) R(t + h)) / 2h.
            let d = (a.rotation().inverse() * b.rotation()).scaled_axis() / (2.0 * h);
            let w = p.angular_velocity(t);
            assert!((d - w).norm() < 1e-6, "{d} vs {w}");
        }
    }

    #[test]
    fn the_rest_attitude_faces_the_point_with_y_up() {
        let c = Vector3::new(0.0, 0.0, 1.0);
        let f = Vector3::new(3.0, 1.0, 2.0);
        let r = facing(&c, &f);
        assert!((r * Vector3::z() - (f - c).normalize()).norm() < 1e-12);
        assert!((r * Vector3::x()).z.abs() < 1e-12 && (r * Vector3::y()).z > 0.0);
    }
}

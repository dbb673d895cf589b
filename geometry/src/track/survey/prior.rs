//! The motion prior between consecutive samples of a moving object.
//!
//! Why it is needed: station 0 sweeps a cycle's first half and station 1 its second, so with
//! free rates per sample, moving station 1 by `δ` is explained exactly by giving every sample
//! the extra velocity `δ/(16 ms)` and half the displacement — the station's position would not
//! be determined at all. Tying each sample's rates to its neighbours removes that freedom, and
//! the tighter the tie the better the station is determined.
//!
//! Hence constant acceleration, driven by white jerk (density `q`, W) and white angular jerk
//! (`q_rot`, body frame), between samples `k` and `k + 1`, `Δt` apart:
//!
//! ```text
//! r_p = p₁ − p₀ − v₀Δt − a₀Δt²/2        r_θ = log(R₀ᵀR₁) − ω₀Δt − α₀Δt²/2
//! r_v = v₁ − v₀ − a₀Δt                   r_ω = ω₁ − ω₀ − α₀Δt
//! r_a = a₁ − a₀                          r_α = α₁ − α₀
//! ```
//!
//! with, per axis, the information `Q⁻¹` of each (r_p, r_v, r_a) and (r_θ, r_ω, r_α) triple,
//! `Q = q·[Δt⁵/20, Δt⁴/8, Δt³/6; Δt⁴/8, Δt³/3, Δt²/2; Δt³/6, Δt²/2, Δt]`. A hand-held object
//! (jerks of 5–15 m/s³) changes its acceleration by ~0.4 m/s² over a 33 ms cycle, which a
//! constant-velocity prior could only accept with a position tolerance of millimetres; this one
//! holds the path to ~0.1 mm.
//!
//! The rotation is treated to first order in the body frame over a sample (`log` with its
//! right Jacobian's inverse), exact for the ~0.05 rad a sample turns.

use super::solver::K;
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};

/// A sample's kinematic state: the centroid's position, velocity and acceleration in W,
/// `R_WB`, the angular velocity and acceleration in B. Error-state order (`K` = 18):
/// `δp 0, δθ 3, δv 6, δω 9, δa 12, δα 15`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Kinematic {
    pub rotation: Rotation3<f64>,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
    pub angular_acceleration: Vector3<f64>,
}

/// The prior's residual (ordered as the error state) and its Jacobian by both samples' error
/// states (columns `0..K` sample `k`, `K..2K` sample `k + 1`).
pub(super) fn residual(
    a: &Kinematic,
    b: &Kinematic,
    dt: f64,
) -> (SVector<f64, K>, SMatrix<f64, K, { 2 * K }>) {
    let h = dt * dt / 2.0;
    let phi = crate::so3::log((a.rotation.inverse() * b.rotation).matrix());
    let mut r = SVector::<f64, K>::zeros();
    let mut put = |row: usize, v: Vector3<f64>| r.fixed_rows_mut::<3>(row).copy_from(&v);
    put(0, b.position - a.position - a.velocity * dt - a.acceleration * h);
    put(3, phi - a.angular_velocity * dt - a.angular_acceleration * h);
    put(6, b.velocity - a.velocity - a.acceleration * dt);
    put(
        9,
        b.angular_velocity - a.angular_velocity - a.angular_acceleration * dt,
    );
    put(12, b.acceleration - a.acceleration);
    put(15, b.angular_acceleration - a.angular_acceleration);
    let i = Matrix3::identity();
    let jinv = right_jacobian_inverse(&phi);
    let mut j = SMatrix::<f64, K, { 2 * K }>::zeros();
    let mut set = |row: usize, col: usize, m: Matrix3<f64>| j.fixed_view_mut::<3, 3>(row, col).copy_from(&m);
    // Translation (p 0, v 6, a 12) and rotation (θ 3, ω 9, α 15) alike, but for the log:
    // log(exp(−δ₀)·E) ≈ φ − J_l⁻¹(φ)·δ₀ with J_l⁻¹ = J_r⁻¹ᵀ, log(E·exp(δ₁)) ≈ φ + J_r⁻¹(φ)·δ₁.
    for (x, y, z, d0, d1) in [(0, 6, 12, -i, i), (3, 9, 15, -jinv.transpose(), jinv)] {
        set(x, x, d0);
        set(x, y, -i * dt);
        set(x, z, -i * h);
        set(x, K + x, d1);
        set(y, y, -i);
        set(y, z, -i * dt);
        set(y, K + y, i);
        set(z, z, -i);
        set(z, K + z, i);
    }
    (r, j)
}

/// The information matrix of the residual, for densities `q`, `q_rot`.
pub(super) fn information(dt: f64, q: f64, q_rot: f64) -> SMatrix<f64, K, K> {
    let t = [dt, dt * dt, dt.powi(3), dt.powi(4), dt.powi(5)];
    let cov = Matrix3::new(
        t[4] / 20.0,
        t[3] / 8.0,
        t[2] / 6.0,
        t[3] / 8.0,
        t[2] / 3.0,
        t[1] / 2.0,
        t[2] / 6.0,
        t[1] / 2.0,
        t[0],
    );
    let inv = cov.try_inverse().unwrap_or_else(Matrix3::zeros);
    let mut m = SMatrix::<f64, K, K>::zeros();
    for (idx, q) in [([0, 6, 12], q), ([3, 9, 15], q_rot)] {
        for k in 0..3 {
            for (u, &a) in idx.iter().enumerate() {
                for (v, &b) in idx.iter().enumerate() {
                    m[(a + k, b + k)] = inv[(u, v)] / q;
                }
            }
        }
    }
    m
}

/// `J_r(φ)⁻¹ = I + ½[φ]× + (1/t² − (1 + cos t)/(2t·sin t))·[φ]×²`, the series below 0.1 rad.
pub(super) fn right_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = phi.norm_squared();
    let c = if t2 < 1e-2 {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        let t = t2.sqrt();
        1.0 / t2 - (1.0 + t.cos()) / (2.0 * t * t.sin())
    };
    let k = crate::so3::hat(phi);
    Matrix3::identity() + k * 0.5 + k * k * c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moved(x: &Kinematic, d: &SVector<f64, K>) -> Kinematic {
        Kinematic {
            position: x.position + d.fixed_rows::<3>(0),
            rotation: x.rotation * Rotation3::new(d.fixed_rows::<3>(3).into_owned()),
            velocity: x.velocity + d.fixed_rows::<3>(6),
            angular_velocity: x.angular_velocity + d.fixed_rows::<3>(9),
            acceleration: x.acceleration + d.fixed_rows::<3>(12),
            angular_acceleration: x.angular_acceleration + d.fixed_rows::<3>(15),
        }
    }

    #[test]
    fn jacobian_matches_finite_differences_and_the_inverses_are_inverses() {
        let a = Kinematic {
            rotation: Rotation3::new(Vector3::new(0.3, -0.2, 0.5)),
            position: Vector3::new(0.1, 0.2, 2.0),
            velocity: Vector3::new(0.4, -0.1, 0.2),
            angular_velocity: Vector3::new(1.0, 0.5, -1.2),
            acceleration: Vector3::new(1.5, -2.0, 0.3),
            angular_acceleration: Vector3::new(-4.0, 6.0, 2.0),
        };
        let b = Kinematic {
            rotation: a.rotation * Rotation3::new(Vector3::new(0.03, 0.02, -0.04)),
            position: a.position + Vector3::new(0.012, -0.004, 0.007),
            velocity: a.velocity + Vector3::new(0.05, 0.02, -0.03),
            angular_velocity: a.angular_velocity + Vector3::new(0.1, -0.2, 0.05),
            acceleration: a.acceleration + Vector3::new(0.3, 0.1, -0.2),
            angular_acceleration: a.angular_acceleration + Vector3::new(1.0, -0.5, 0.2),
        };
        let dt = 1.0 / 30.0;
        let (_, j) = residual(&a, &b, dt);
        let h = 1e-6;
        for c in 0..2 * K {
            let mut d = SVector::<f64, K>::zeros();
            d[c % K] = h;
            let f = |s: f64| {
                let d = d * s;
                if c < K {
                    residual(&moved(&a, &d), &b, dt).0
                } else {
                    residual(&a, &moved(&b, &d), dt).0
                }
            };
            let fd = (f(1.0) - f(-1.0)) / (2.0 * h);
            assert!(
                (fd - j.column(c)).norm() < 1e-8,
                "column {c}: {fd} vs {}",
                j.column(c)
            );
        }
        for phi in [Vector3::new(0.01, -0.02, 0.03), Vector3::new(0.4, 0.3, -0.2)] {
            let p = right_jacobian_inverse(&phi) * crate::track::ekf::covariance::right_jacobian(&phi);
            assert!((p - Matrix3::identity()).norm() < 1e-14);
        }
        // The information is the inverse of the integrated white-jerk covariance.
        let info = information(dt, 2.0, 20.0);
        let t = |k: i32| dt.powi(k);
        let q = Matrix3::new(
            t(5) / 20.0,
            t(4) / 8.0,
            t(3) / 6.0,
            t(4) / 8.0,
            t(3) / 3.0,
            t(2) / 2.0,
            t(3) / 6.0,
            t(2) / 2.0,
            t(1),
        );
        for (idx, s) in [([0, 6, 12], 2.0), ([3, 9, 15], 20.0)] {
            let m = Matrix3::from_fn(|u, v| info[(idx[u] + 1, idx[v] + 1)]);
            assert!((m * q * s - Matrix3::identity()).norm() < 1e-6);
        }
    }
}

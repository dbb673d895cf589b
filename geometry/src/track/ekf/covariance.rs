//! The error covariance's arithmetic — propagation under either motion model, the Joseph
//! update — and the small SO(3) helpers the filter needs.
//!
//! Error-state layouts (`N` = 13 or 19), position first:
//!
//! ```text
//! constant velocity      δp 0..3  δv 3..6            δθ 6..9   δω 9..12             δb 12
//! constant acceleration  δp 0..3  δv 3..6  δa 6..9   δθ 9..12  δω 12..15  δα 15..18  δb 18
//! ```
//!
//! Over `dt` the translational error moves as `δp += δv·dt (+ δa·dt²/2)`, `δv += δa·dt`, the
//! rotational one as `δθ ← exp(−[φ]×)·δθ + J_r(φ)·(δω·dt (+ δα·dt²/2))`, `δω += δα·dt`, with
//! `φ` the nominal rotation over `dt` (body frame). The transition is applied by blocks to the
//! rows and then the columns of P, never as dense N×N products: F is the identity but for a
//! few 3×3 blocks.
//!
//! Both loops run on the widest vector unit the processor has (AVX2 when present, as in
//! `conic::fit`): every lane does the same IEEE operations in the same order on every path (Rust
//! never fuses a multiply and an add), so the covariance is bit-for-bit the same either way.

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};

/// Where each block of the error state sits, for a state of `N` entries.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Constant acceleration (19 entries) rather than constant velocity (13).
    pub acc: bool,
    pub p: usize,
    pub v: usize,
    pub a: usize,
    pub r: usize,
    pub w: usize,
    pub al: usize,
    pub b: usize,
}

impl Layout {
    pub const fn of(n: usize) -> Layout {
        let acc = n == 19;
        let r = if acc { 9 } else { 6 };
        Layout {
            acc,
            p: 0,
            v: 3,
            a: 6,
            r,
            w: r + 3,
            al: r + 6,
            b: n - 1,
        }
    }
}

/// The process noise densities in use: `(translational, rotational)` of the highest
/// derivative the model drives (acceleration for constant velocity, jerk for constant
/// acceleration).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Noise {
    pub q: f64,
    pub q_rot: f64,
}

/// `P ← F·P·Fᵀ + Q` over `dt`. `a = exp(−[φ]×)`, `jr = J_r(φ)` for the nominal rotation `φ`.
///
/// On the column arrays of P (`c[j][i]` = `P[i, j]`): first F·P, which changes only the rows of
/// δp, δv and δθ (three-entry combinations within each column), then ·Fᵀ, which changes only
/// those columns (combinations of whole columns). Plain loops over fixed-size arrays, which
/// the compiler unrolls and vectorises, without the temporaries of block views.
pub(crate) fn propagate<const N: usize>(
    p: &mut SMatrix<f64, N, N>,
    dt: f64,
    a: &Matrix3<f64>,
    jr: &Matrix3<f64>,
    noise: Noise,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { propagate_avx2(p, dt, a, jr, noise) };
    }
    propagate_lanes(p, dt, a, jr, noise)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn propagate_avx2<const N: usize>(
    p: &mut SMatrix<f64, N, N>,
    dt: f64,
    a: &Matrix3<f64>,
    jr: &Matrix3<f64>,
    noise: Noise,
) {
    propagate_lanes(p, dt, a, jr, noise)
}

// Transposing copies read clearest with two indices.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn propagate_lanes<const N: usize>(
    p: &mut SMatrix<f64, N, N>,
    dt: f64,
    a: &Matrix3<f64>,
    jr: &Matrix3<f64>,
    noise: Noise,
) {
    let l = Layout::of(N);
    let c = &mut p.data.0;
    let half = dt * dt / 2.0;
    let a: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|m| a[(i, m)]));
    let b: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|m| jr[(i, m)] * dt));
    let e: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|m| jr[(i, m)] * half));
    // F·P, column by column.
    for col in c.iter_mut() {
        for k in 0..3 {
            if l.acc {
                col[l.p + k] += dt * col[l.v + k] + half * col[l.a + k];
                col[l.v + k] += dt * col[l.a + k];
            } else {
                col[l.p + k] += dt * col[l.v + k];
            }
        }
        let r = [col[l.r], col[l.r + 1], col[l.r + 2]];
        let w = [col[l.w], col[l.w + 1], col[l.w + 2]];
        let al = if l.acc {
            [col[l.al], col[l.al + 1], col[l.al + 2]]
        } else {
            [0.0; 3]
        };
        for i in 0..3 {
            let mut x = 0.0;
            for m in 0..3 {
                x += a[i][m] * r[m] + b[i][m] * w[m];
                if l.acc {
                    x += e[i][m] * al[m];
                }
            }
            col[l.r + i] = x;
        }
        if l.acc {
            for k in 0..3 {
                col[l.w + k] += dt * al[k];
            }
        }
    }
    // (F·P)·Fᵀ: whole columns.
    for k in 0..3 {
        let v = c[l.v + k];
        let acc = if l.acc { c[l.a + k] } else { [0.0; N] };
        for i in 0..N {
            c[l.p + k][i] += dt * v[i] + half * acc[i];
        }
        if l.acc {
            for i in 0..N {
                c[l.v + k][i] += dt * acc[i];
            }
        }
    }
    let r = [c[l.r], c[l.r + 1], c[l.r + 2]];
    let w = [c[l.w], c[l.w + 1], c[l.w + 2]];
    for i in 0..3 {
        let mut out = [0.0; N];
        for m in 0..3 {
            for (o, (x, y)) in out.iter_mut().zip(r[m].iter().zip(&w[m])) {
                *o += a[i][m] * x + b[i][m] * y;
            }
        }
        if l.acc {
            for m in 0..3 {
                for (o, x) in out.iter_mut().zip(&c[l.al + m]) {
                    *o += e[i][m] * x;
                }
            }
        }
        c[l.r + i] = out;
    }
    if l.acc {
        for k in 0..3 {
            let al = c[l.al + k];
            for (o, x) in c[l.w + k].iter_mut().zip(&al) {
                *o += dt * x;
            }
        }
    }
    // Mirror the changed columns into their rows: P stays exactly symmetric, which the update
    // relies on.
    let changed = if l.acc {
        [l.p, l.v, l.r, l.w]
    } else {
        [l.p, l.r, l.p, l.r]
    };
    for &j0 in &changed[..if l.acc { 4 } else { 2 }] {
        for j in j0..j0 + 3 {
            for i in 0..N {
                c[i][j] = c[j][i];
            }
        }
    }
    // Q: the integrated white noise of the highest derivative, per axis (symmetric).
    let t = [dt, dt * dt, dt * dt * dt, dt.powi(4), dt.powi(5)];
    for (x, y, z, q) in [(l.p, l.v, l.a, noise.q), (l.r, l.w, l.al, noise.q_rot)] {
        for k in 0..3 {
            if l.acc {
                let idx = [x + k, y + k, z + k];
                let m = [
                    [t[4] / 20.0, t[3] / 8.0, t[2] / 6.0],
                    [t[3] / 8.0, t[2] / 3.0, t[1] / 2.0],
                    [t[2] / 6.0, t[1] / 2.0, t[0]],
                ];
                for i in 0..3 {
                    for j in 0..3 {
                        c[idx[j]][idx[i]] += q * m[i][j];
                    }
                }
            } else {
                c[x + k][x + k] += q * t[2] / 3.0;
                c[y + k][x + k] += q * t[1] / 2.0;
                c[x + k][y + k] += q * t[1] / 2.0;
                c[y + k][y + k] += q * t[0];
            }
        }
    }
}

/// The Joseph form of the scalar update, expanded: with `u = P·Hᵀ`, `S = H·P·Hᵀ + σ²` and the
/// gain `k`, `P' = (I − k·H)·P·(I − k·H)ᵀ + k·σ²·kᵀ = P − k·uᵀ − u·kᵀ + S·k·kᵀ`. It holds for any
/// gain, so an error in `k` changes P' only to second order. P' is exactly symmetric (below).
pub(crate) fn joseph<const N: usize>(p: &mut SMatrix<f64, N, N>, k: &[f64; N], u: &[f64; N], s: f64) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { joseph_avx2(p, k, u, s) };
    }
    joseph_lanes(p, k, u, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn joseph_avx2<const N: usize>(p: &mut SMatrix<f64, N, N>, k: &[f64; N], u: &[f64; N], s: f64) {
    joseph_lanes(p, k, u, s)
}

#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn joseph_lanes<const N: usize>(p: &mut SMatrix<f64, N, N>, k: &[f64; N], u: &[f64; N], s: f64) {
    // Whole columns, not the upper triangle and a mirror: entry (j, i)'s update is entry
    // (i, j)'s with the factors of each product and the two products of the sum swapped, which
    // IEEE arithmetic gives bit for bit, so a symmetric P stays exactly symmetric; and full
    // contiguous columns vectorise where the ragged triangle and the strided mirror did not.
    let c = &mut p.data.0;
    for (jj, col) in c.iter_mut().enumerate() {
        let (kj, uj) = (k[jj], u[jj]);
        for (x, (&ki, &ui)) in col.iter_mut().zip(k.iter().zip(u)) {
            *x += s * (ki * kj) - (ki * uj + ui * kj);
        }
    }
}

/// `exp([w]×)` as a unit quaternion, with the Taylor series below 63 mrad (truncation below
/// 3e-17: the filter's steps are micro-radians, a window's rotation some 10 mrad).
#[inline]
pub(crate) fn quat_exp(w: &Vector3<f64>) -> UnitQuaternion<f64> {
    let t2 = w.norm_squared();
    let (c, s) = if t2 < 4e-3 {
        // cos(t/2) and sin(t/2)/t through t⁶.
        let x = t2 / 4.0;
        (
            1.0 - x / 2.0 * (1.0 - x / 12.0 * (1.0 - x / 30.0)),
            0.5 * (1.0 - x / 6.0 * (1.0 - x / 20.0 * (1.0 - x / 42.0))),
        )
    } else {
        let t = t2.sqrt();
        let (sh, ch) = (t / 2.0).sin_cos();
        (ch, sh / t)
    };
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(c, s * w.x, s * w.y, s * w.z))
}

/// The right Jacobian of SO(3): `exp([w + δ]×) ≈ exp([w]×)·exp([J_r(w)·δ]×)`,
/// `J_r = I − (1 − cos t)/t²·[w]× + (t − sin t)/t³·[w]×²` (Taylor series below 63 mrad,
/// truncation below 1e-16).
#[inline]
pub(crate) fn right_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = w.norm_squared();
    let (a, b) = if t2 < 4e-3 {
        (
            0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0))),
            (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))) / 6.0,
        )
    } else {
        let t = t2.sqrt();
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    let k = crate::so3::hat(w);
    Matrix3::identity() - k * a + k * k * b
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, SMatrix};

    #[test]
    fn helpers_match_their_definitions() {
        for w in [
            Vector3::new(1e-4, -2e-4, 3e-5),
            Vector3::new(0.004, 0.006, -0.005),
            Vector3::new(0.04, 0.03, 0.03),
            Vector3::new(0.05, 0.03, 0.03),
            Vector3::new(0.2, -0.5, 0.9),
        ] {
            let q = quat_exp(&w);
            assert!((q.to_rotation_matrix().into_inner() - Rotation3::new(w).into_inner()).norm() < 1e-15);
            // J_r against finite differences of exp.
            let jr = right_jacobian(&w);
            let h = 1e-6;
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = h;
                // so3::log, not scaled_axis: the latter loses digits near the identity.
                let step = |d: Vector3<f64>| {
                    crate::so3::log(&(Rotation3::new(w).inverse() * Rotation3::new(w + d)).into_inner())
                };
                let fd = (step(d) - step(-d)) / (2.0 * h);
                assert!((fd - jr.column(k)).norm() < 1e-9, "{fd} {}", jr.column(k));
            }
        }
    }

    /// The whole-column Joseph update keeps a symmetric P symmetric bit for bit, and gives the
    /// bits of the upper triangle computed alone and mirrored.
    #[test]
    fn the_joseph_update_is_exactly_symmetric() {
        // The project's generator (the same sequence as written out here before).
        let mut rng = crate::bench_inputs::Lcg(11);
        let mut rand = || rng.uniform() - 0.5;
        let a = SMatrix::<f64, 19, 19>::from_fn(|_, _| rand());
        let mut p = a * a.transpose() + SMatrix::<f64, 19, 19>::identity();
        for _ in 0..50 {
            let h: [f64; 19] = std::array::from_fn(|_| rand());
            let u: [f64; 19] = std::array::from_fn(|i| (0..19).map(|j| p[(i, j)] * h[j]).sum());
            let s = (0..19).map(|i| h[i] * u[i]).sum::<f64>() + 0.3;
            let k: [f64; 19] = std::array::from_fn(|i| u[i] / s);
            let mut mirrored = p;
            for j in 0..19 {
                for i in 0..=j {
                    mirrored[(i, j)] += s * (k[i] * k[j]) - (k[i] * u[j] + u[i] * k[j]);
                    mirrored[(j, i)] = mirrored[(i, j)];
                }
            }
            joseph(&mut p, &k, &u, s);
            for i in 0..19 {
                for j in 0..19 {
                    assert_eq!(p[(i, j)].to_bits(), p[(j, i)].to_bits());
                    assert_eq!(p[(i, j)].to_bits(), mirrored[(i, j)].to_bits());
                }
            }
        }
    }

    /// The block-wise propagation against the dense `F·P·Fᵀ + Q` for both layouts.
    #[test]
    fn blockwise_propagation_is_the_dense_product() {
        fn check<const N: usize>() {
            let l = Layout::of(N);
            let mut m = SMatrix::<f64, N, N>::from_fn(|i, j| {
                ((i * 7 + j * 3) % 11) as f64 * 0.1 + if i == j { 3.0 } else { 0.0 }
            });
            m = m * m.transpose();
            let (dt, phi) = (0.004, Vector3::new(0.003, -0.002, 0.005));
            let a = Rotation3::new(-phi).into_inner();
            let jr = right_jacobian(&phi);
            let noise = Noise { q: 2.0, q_rot: 30.0 };
            let mut f = SMatrix::<f64, N, N>::identity();
            let mut q = SMatrix::<f64, N, N>::zeros();
            for k in 0..3 {
                f[(l.p + k, l.v + k)] = dt;
                if l.acc {
                    f[(l.p + k, l.a + k)] = dt * dt / 2.0;
                    f[(l.v + k, l.a + k)] = dt;
                    f[(l.w + k, l.al + k)] = dt;
                }
            }
            f.fixed_view_mut::<3, 3>(l.r, l.r).copy_from(&a);
            f.fixed_view_mut::<3, 3>(l.r, l.w).copy_from(&(jr * dt));
            if l.acc {
                f.fixed_view_mut::<3, 3>(l.r, l.al)
                    .copy_from(&(jr * dt * dt / 2.0));
            }
            let mut zero = SMatrix::<f64, N, N>::zeros();
            propagate(&mut zero, dt, &a, &jr, noise);
            q += zero;
            let want = f * m * f.transpose() + q;
            let mut got = m;
            propagate(&mut got, dt, &a, &jr, noise);
            assert!(
                (got - want).norm() < 1e-12 * want.norm(),
                "{N}: {}",
                (got - want).norm()
            );
        }
        check::<13>();
        check::<19>();
    }
}

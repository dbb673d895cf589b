//! The P3P solver as it was before the validation pass was made faster (commit 56ed523,
//! `geometry/src/pose/p3p.rs`, tests left out), kept verbatim as the bench's baseline.
//!
//! Pose from three sensors (perspective-three-point), Grunert's formulation.
//!
//! Unknown depths `λᵢ` along the unit rays `yᵢ` must reproduce the triangle's sides:
//! `λᵢ² + λⱼ² − 2 cᵢⱼ λᵢ λⱼ = dᵢⱼ²` with `cᵢⱼ = yᵢ·yⱼ`. With `λ₂ = u λ₁`, `λ₃ = v λ₁` two of the
//! three equations, after eliminating `λ₁`, give `u` as a rational function of `v` and a quartic
//! in `v`. The quartic is assembled by polynomial arithmetic (not hand-expanded coefficients),
//! solved through its companion matrix, polished by Newton, and every admissible root gives a
//! pose by aligning the two triangles. Up to four poses come out; they all image exactly, so
//! choosing among them needs a fourth sensor or a reference pose.

use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::pose::BToC;
use nalgebra::{Matrix3, Vector3};

type Poly = [f64; 5]; // ascending coefficients, degree ≤ 4

fn mul(a: &[f64], b: &[f64]) -> Poly {
    let mut out = [0.0; 5];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            if i + j < 5 {
                out[i + j] += x * y;
            }
        }
    }
    out
}

fn eval(p: &Poly, x: f64) -> (f64, f64) {
    let mut v = 0.0;
    let mut d = 0.0;
    for &c in p.iter().rev() {
        d = d * x + v;
        v = v * x + c;
    }
    (v, d)
}

/// Real roots of a polynomial of degree ≤ 4, ascending order.
///
/// By isolation rather than the companion matrix's eigenvalues (a 4×4 Schur decomposition cost
/// three quarters of a P3P solve): the real roots of the derivative split the line into
/// intervals on which the polynomial is monotone, each holding at most one root, found by
/// bisection safeguarding Newton. The derivative's roots come the same way from its own
/// derivative, down to the closed-form quadratic. A minimum or maximum that touches zero to
/// rounding (within 8 ε of the size of its terms: a double root, which has no sign change)
/// counts as one root, as the companion method's "imaginary part below 1e-6" did; two simple
/// roots closer than ~1e-7 (relative) are taken for such a double root.
fn real_roots(p: &Poly) -> Vec<f64> {
    let scale = p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return Vec::new();
    }
    let p: Poly = p.map(|c| c / scale);
    let deg = (0..5).rev().find(|&i| p[i].abs() > 1e-14).unwrap_or(0);
    let (roots, n) = roots_upto(&p, deg);
    roots[..n].to_vec()
}

/// Real roots of `p` (leading coefficient `p[deg]`, non-zero) in ascending order, and how many.
fn roots_upto(p: &Poly, deg: usize) -> ([f64; 4], usize) {
    let mut out = [0.0; 4];
    let mut n = 0;
    match deg {
        0 => {}
        1 => {
            out[0] = -p[0] / p[1];
            n = 1;
        }
        2 => {
            let (a, b, c) = (p[2], p[1], p[0]);
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                let q = -0.5 * (b + if b < 0.0 { -1.0 } else { 1.0 } * disc.sqrt());
                out[0] = q / a;
                n = 1;
                if q != 0.0 {
                    out[1] = c / q;
                    n = 2;
                }
                if n == 2 && out[1] < out[0] {
                    out.swap(0, 1);
                }
            }
        }
        _ => {
            // Cauchy's bound: every root lies within `bound` of zero.
            let bound = 1.0 + (0..deg).map(|i| (p[i] / p[deg]).abs()).fold(0.0, f64::max);
            let mut dp: Poly = [0.0; 5];
            for i in 1..=deg {
                dp[i - 1] = i as f64 * p[i];
            }
            let (crit, nc) = roots_upto(&dp, deg - 1);
            let mut knots = [0.0; 5];
            knots[0] = -bound;
            let mut nk = 1;
            for &x in &crit[..nc] {
                if x > -bound && x < bound {
                    knots[nk] = x;
                    nk += 1;
                }
            }
            knots[nk] = bound;
            nk += 1;
            // Size of the terms at x: the rounding scale of p(x).
            let size = |x: f64| {
                let mut s = 0.0;
                for &c in p[..=deg].iter().rev() {
                    s = s * x.abs() + c.abs();
                }
                s
            };
            for w in 0..nk - 1 {
                let (lo, hi) = (knots[w], knots[w + 1]);
                let (flo, fhi) = (eval(p, lo).0, eval(p, hi).0);
                if w > 0 && flo.abs() <= 8.0 * f64::EPSILON * size(lo) {
                    // A critical point on the axis: a double root (counted once).
                    if n == 0 || out[n - 1] != lo {
                        out[n] = lo;
                        n += 1;
                    }
                    continue;
                }
                if flo == 0.0 {
                    continue;
                }
                // (An exact zero at `hi` is a critical point: the next interval takes it.)
                if (flo < 0.0) != (fhi < 0.0) && fhi != 0.0 && n < 4 {
                    out[n] = bracketed_root(p, lo, hi, flo);
                    n += 1;
                }
            }
        }
    }
    (out, n)
}

/// The root of `p` in `[lo, hi]`, where `p` is monotone and changes sign (`p(lo) = flo`):
/// Newton's step when it stays inside the bracket, bisection otherwise.
fn bracketed_root(p: &Poly, mut lo: f64, mut hi: f64, flo: f64) -> f64 {
    let lo_negative = flo < 0.0;
    let mut x = 0.5 * (lo + hi);
    for _ in 0..100 {
        let (v, d) = eval(p, x);
        if v == 0.0 {
            return x;
        }
        if (v < 0.0) == lo_negative {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - v / d;
        let next = if d != 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let tight = 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) + f64::MIN_POSITIVE;
        if (next - x).abs() <= tight || hi - lo <= tight {
            return next;
        }
        x = next;
    }
    x
}

/// Gauss–Newton on the three side equations `λᵢ² + λⱼ² − 2cᵢⱼλᵢλⱼ = aᵢⱼ`: the quartic's root
/// carries the rounding of the companion-matrix eigenvalues; two steps restore full precision
/// except at near-double roots, where LM on the image points finishes the job.
fn polish_depths(mut l: [f64; 3], c: [f64; 3], a: [f64; 3]) -> [f64; 3] {
    let pairs = [(0usize, 1usize), (0, 2), (1, 2)];
    for _ in 0..3 {
        let mut j = Matrix3::zeros();
        let mut r = Vector3::zeros();
        for (k, &(p, q)) in pairs.iter().enumerate() {
            r[k] = l[p] * l[p] + l[q] * l[q] - 2.0 * c[k] * l[p] * l[q] - a[k];
            j[(k, p)] = 2.0 * l[p] - 2.0 * c[k] * l[q];
            j[(k, q)] = 2.0 * l[q] - 2.0 * c[k] * l[p];
        }
        let Some(step) = j.lu().solve(&r) else { break };
        let next = [l[0] - step[0], l[1] - step[1], l[2] - step[2]];
        if !next.iter().all(|x| x.is_finite() && *x > 0.0) {
            break;
        }
        l = next;
    }
    l
}

/// The rigid transform taking triangle `b` (in B) onto triangle `c` (in C; exact when they are
/// congruent).
fn align(b: &[Vector3<f64>; 3], c: &[Vector3<f64>; 3]) -> Option<BToC> {
    let frame = |t: &[Vector3<f64>; 3]| -> Option<Matrix3<f64>> {
        let e1 = (t[1] - t[0]).try_normalize(1e-300)?;
        let e3 = e1.cross(&(t[2] - t[0])).try_normalize(1e-300)?;
        let e2 = e3.cross(&e1);
        Some(Matrix3::from_columns(&[e1, e2, e3]))
    };
    let (fb, fc) = (frame(b)?, frame(c)?);
    let r = fc * fb.transpose();
    let cb = (b[0] + b[1] + b[2]) / 3.0;
    let cc = (c[0] + c[1] + c[2]) / 3.0;
    // Two orthonormal frames: a rotation to rounding.
    Some(BToC::from_matrix_unchecked(r, cc - r * cb))
}

/// All poses (up to four) that image the three sensors `object` exactly at `image`, with every
/// sensor in front of the lighthouse.
pub fn solve(object: &[Point<B>; 3], image: &[ImagePoint; 3]) -> Vec<BToC> {
    let y: Vec<Vector3<f64>> = image.iter().map(|m| m.ray().coords).collect();
    let object = object.map(|s| s.coords);
    let d2 = |i: usize, j: usize| (object[i] - object[j]).norm_squared();
    let scale = d2(0, 2);
    if scale <= 0.0 || !scale.is_finite() {
        return Vec::new();
    }
    // Work with d₁₃ = 1 so the quartic's coefficients are O(1).
    let (a12, a13, a23) = (d2(0, 1) / scale, 1.0, d2(1, 2) / scale);
    let (c12, c13, c23) = (y[0].dot(&y[1]), y[0].dot(&y[2]), y[1].dot(&y[2]));
    let g = [1.0, -2.0 * c13, 1.0]; // 1 + v² − 2 c₁₃ v
    let k = a12 - a23;
    let num = [-a13 + k, -2.0 * c13 * k, a13 + k]; // u = num / den
    let den = [-2.0 * a13 * c12, 2.0 * a13 * c23];
    // a₁₃ (u² − 2 c₁₂ u + 1) = a₁₂ g, times den²:
    let nn = mul(&num, &num);
    let nd = mul(&num, &den);
    let dd = mul(&den, &den);
    let gdd = mul(&g, &dd);
    let mut quartic = [0.0; 5];
    for i in 0..5 {
        quartic[i] = a13 * (nn[i] - 2.0 * c12 * nd[i] + dd[i]) - a12 * gdd[i];
    }
    let mut out: Vec<BToC> = Vec::new();
    for v in real_roots(&quartic) {
        let dv = den[0] + den[1] * v;
        if v <= 0.0 || dv.abs() < 1e-14 {
            continue;
        }
        let u = (num[0] + num[1] * v + num[2] * v * v) / dv;
        let gv = 1.0 + v * v - 2.0 * c13 * v;
        if u <= 0.0 || gv <= 0.0 {
            continue;
        }
        let l1 = (a13 / gv).sqrt();
        let lam = polish_depths([l1, u * l1, v * l1], [c12, c13, c23], [a12, a13, a23]);
        let sc = scale.sqrt();
        let pts = [y[0] * (lam[0] * sc), y[1] * (lam[1] * sc), y[2] * (lam[2] * sc)];
        // A spurious root (from the squared elimination) fails the third side.
        let d23 = (pts[1] - pts[2]).norm_squared() / scale;
        if (d23 - a23).abs() > 1e-6 * (1.0 + a23) {
            continue;
        }
        if let Some(p) = align(&object, &pts) {
            if p.matrix().iter().all(|x| x.is_finite()) && !out.iter().any(|q| q.distance_to(&p) < 1e-9) {
                out.push(p);
            }
        }
    }
    out
}

/// Indices of three sensors spanning a large triangle (largest area among the first few
/// candidates), the best-conditioned P3P start.
#[allow(dead_code)]
pub fn spread_triplet(object: &[Point<B>]) -> [usize; 3] {
    let n = object.len().min(8);
    let mut best = ([0, 1, 2], -1.0);
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let area = (object[j] - object[i]).cross(&(object[k] - object[i])).norm();
                if area > best.1 {
                    best = ([i, j, k], area);
                }
            }
        }
    }
    best.0
}

//! Pose from three sensors (perspective-three-point), Grunert's formulation.
//!
//! Unknown depths `λᵢ` along the unit rays `yᵢ` must reproduce the triangle's sides:
//! `λᵢ² + λⱼ² − 2 cᵢⱼ λᵢ λⱼ = dᵢⱼ²` with `cᵢⱼ = yᵢ·yⱼ`. With `λ₂ = u λ₁`, `λ₃ = v λ₁` two of the
//! three equations, after eliminating `λ₁`, give `u` as a rational function of `v` and a quartic
//! in `v`. The quartic is assembled by polynomial arithmetic (not hand-expanded coefficients),
//! solved through its companion matrix, polished by Newton, and every admissible root gives a
//! pose by aligning the two triangles. Up to four poses come out; they all image exactly, so
//! choosing among them needs a fourth sensor or a reference pose.

use super::{fmax, fmin, BToC};
use crate::frames::{Point, B};
use crate::image::ImagePoint;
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
#[cfg(test)]
fn real_roots(p: &Poly) -> Vec<f64> {
    let (roots, n) = roots_above(p, f64::NEG_INFINITY);
    roots[..n].to_vec()
}

/// The real roots of [`real_roots`] that are above `floor` (a P3P depth ratio is positive),
/// without finding the others: each root is bracketed and polished on its own interval, so
/// the ones kept are bit for bit those of [`real_roots`], and the intervals that lie at or
/// below `floor` (a root there would be thrown away) are skipped.
fn roots_above(p: &Poly, floor: f64) -> ([f64; 4], usize) {
    let scale = p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return ([0.0; 4], 0);
    }
    let p: Poly = p.map(|c| c / scale);
    let deg = (0..5).rev().find(|&i| p[i].abs() > 1e-14).unwrap_or(0);
    let (mut roots, n) = roots_upto(&p, deg, floor);
    // Degrees 1 and 2 are closed forms: keep what is above the floor.
    let mut k = 0;
    for i in 0..n {
        if roots[i] > floor {
            roots[k] = roots[i];
            k += 1;
        }
    }
    (roots, k)
}

/// Real roots of `p` (leading coefficient `p[deg]`, non-zero) in ascending order, and how many;
/// for degree 3 and up, the intervals (and double roots) at or below `floor` are skipped (the
/// roots of the derivative, which bound the intervals, are all found).
fn roots_upto(p: &Poly, deg: usize, floor: f64) -> ([f64; 4], usize) {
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
            let (crit, nc) = roots_upto(&dp, deg - 1, f64::NEG_INFINITY);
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
                if hi <= floor {
                    continue;
                }
                let (flo, fhi) = (eval(p, lo).0, eval(p, hi).0);
                if w > 0 && flo.abs() <= 8.0 * f64::EPSILON * size(lo) {
                    if lo <= floor {
                        continue;
                    }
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

/// An orthonormal frame of a triangle (first edge, in-plane normal to it, plane normal) and its
/// centroid: the half of [`align`] that depends on one triangle only, so that a sensor triangle
/// imaged thousands of times has it computed once ([`Triangle`]).
fn triangle_frame(t: &[Vector3<f64>; 3]) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let e1 = (t[1] - t[0]).try_normalize(1e-300)?;
    let e3 = e1.cross(&(t[2] - t[0])).try_normalize(1e-300)?;
    let e2 = e3.cross(&e1);
    Some((Matrix3::from_columns(&[e1, e2, e3]), (t[0] + t[1] + t[2]) / 3.0))
}

/// The rigid transform taking the triangle of frame `fb` (in B) onto triangle `c` (in C; exact
/// when they are congruent).
fn align_from(fb: &(Matrix3<f64>, Vector3<f64>), c: &[Vector3<f64>; 3]) -> Option<BToC> {
    let fc = triangle_frame(c)?;
    let r = fc.0 * fb.0.transpose();
    // Two orthonormal frames: a rotation to rounding.
    Some(BToC::from_matrix_unchecked(r, fc.1 - r * fb.1))
}

/// The rigid transform taking triangle `b` (in B) onto triangle `c` (in C; exact when they are
/// congruent).
fn align(b: &[Vector3<f64>; 3], c: &[Vector3<f64>; 3]) -> Option<BToC> {
    align_from(&triangle_frame(b)?, c)
}

/// The quartic in `v = λ₃/λ₁` of the squared sides over `d₁₃²` (`a`) and the rays' cosines
/// (`c`), with `u = λ₂/λ₁ = num(v) / den(v)`: `(num, den, quartic)`. Apart from [`Setup`] so
/// that [`Triangle::nearest`], which needs these alone, does not copy the rest.
#[inline]
fn quartic_of(a: &[f64; 3], c: &[f64; 3]) -> ([f64; 3], [f64; 2], Poly) {
    let [a12, a13, a23] = *a;
    let [c12, c13, c23] = *c;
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
    (num, den, quartic)
}

/// The quartic of a P3P problem and what turns its roots into poses.
struct Setup {
    y: [Vector3<f64>; 3],
    object: [Vector3<f64>; 3],
    scale: f64,
    a: [f64; 3],
    c: [f64; 3],
    num: [f64; 3],
    den: [f64; 2],
    quartic: Poly,
}

impl Setup {
    fn new(object: &[Point<B>; 3], image: &[ImagePoint; 3]) -> Option<Setup> {
        let y = image.map(|m| m.ray().coords);
        let object = object.map(|s| s.coords);
        let d2 = |i: usize, j: usize| (object[i] - object[j]).norm_squared();
        let scale = d2(0, 2);
        if scale <= 0.0 || !scale.is_finite() {
            return None;
        }
        // Work with d₁₃ = 1 so the quartic's coefficients are O(1).
        let a = [d2(0, 1) / scale, 1.0, d2(1, 2) / scale];
        let c = [y[0].dot(&y[1]), y[0].dot(&y[2]), y[1].dot(&y[2])];
        Some(Setup::from_parts(y, object, scale, a, c))
    }

    /// The quartic from the rays `y`, the sensors, `d₁₃²` (`scale`), the squared sides over it
    /// (`a`) and the rays' cosines (`c`), as [`Setup::new`] computes them.
    fn from_parts(
        y: [Vector3<f64>; 3],
        object: [Vector3<f64>; 3],
        scale: f64,
        a: [f64; 3],
        c: [f64; 3],
    ) -> Setup {
        let (num, den, quartic) = quartic_of(&a, &c);
        Setup {
            y,
            object,
            scale,
            a,
            c,
            num,
            den,
            quartic,
        }
    }

    /// The unpolished depths of root `v`, `None` where the root is inadmissible.
    fn depths(&self, v: f64) -> Option<[f64; 3]> {
        let (num, den) = (&self.num, &self.den);
        let dv = den[0] + den[1] * v;
        if v <= 0.0 || dv.abs() < 1e-14 {
            return None;
        }
        let u = (num[0] + num[1] * v + num[2] * v * v) / dv;
        let gv = 1.0 + v * v - 2.0 * self.c[1] * v;
        if u <= 0.0 || gv <= 0.0 {
            return None;
        }
        let l1 = (self.a[1] / gv).sqrt();
        Some([l1, u * l1, v * l1])
    }

    /// The pose of depths `lam` (polished or not), `None` for a spurious root (one that fails
    /// the third side) or a degenerate triangle.
    fn pose(&self, lam: [f64; 3]) -> Option<BToC> {
        let (y, scale) = (&self.y, self.scale);
        let sc = scale.sqrt();
        let pts = [y[0] * (lam[0] * sc), y[1] * (lam[1] * sc), y[2] * (lam[2] * sc)];
        // A spurious root (from the squared elimination) fails the third side.
        let d23 = (pts[1] - pts[2]).norm_squared() / scale;
        if (d23 - self.a[2]).abs() > 1e-6 * (1.0 + self.a[2]) {
            return None;
        }
        align(&self.object, &pts).filter(|p| p.matrix().iter().all(|x| x.is_finite()))
    }

    fn polished(&self, v: f64) -> Option<BToC> {
        let lam = polish_depths(self.depths(v)?, self.c, self.a);
        self.pose(lam)
    }
}

/// All poses (up to four) that image the three sensors `object` exactly at `image`, with every
/// sensor in front of the lighthouse.
pub fn solve(object: &[Point<B>; 3], image: &[ImagePoint; 3]) -> Vec<BToC> {
    let Some(setup) = Setup::new(object, image) else {
        return Vec::new();
    };
    let mut out: Vec<BToC> = Vec::new();
    // Only positive depth ratios make poses: the roots at or below zero are not looked for.
    let (roots, n) = roots_above(&setup.quartic, 0.0);
    for &v in &roots[..n] {
        if let Some(p) = setup.polished(v) {
            if !out.iter().any(|q| q.distance_to(&p) < 1e-9) {
                out.push(p);
            }
        }
    }
    out
}

/// How much nearer to the reference the nearest unpolished candidate must be than every other
/// one, and how far apart any two must be, for [`solve_nearest`] to polish that one alone.
/// Polishing moves a candidate by the rounding of its root (~1e-12 in [`BToC::distance_to`]'s
/// units) except near a double root, where two candidates come close and the rule does not
/// apply.
pub const NEAREST_MARGIN: f64 = 1e-6;

/// The pose of [`solve`] nearest to `reference` (the first of equal distances), as
/// `solve(..).min_by(distance to reference)` gives it, bit for bit: when the nearest of the
/// unpolished candidates is clearly the nearest and no two candidates are close
/// ([`NEAREST_MARGIN`]), only it is polished (the others' Gauss–Newton steps are most of a
/// P3P solve's time after its roots); otherwise every candidate is polished as in [`solve`].
pub fn solve_nearest(object: &[Point<B>; 3], image: &[ImagePoint; 3], reference: &BToC) -> Option<BToC> {
    let setup = Setup::new(object, image)?;
    let (roots, n) = roots_above(&setup.quartic, 0.0);
    let mut rough: [Option<(f64, BToC)>; 4] = [None; 4];
    let mut clear = true;
    for (k, &v) in roots[..n].iter().enumerate() {
        let Some(lam) = setup.depths(v) else {
            continue;
        };
        // A candidate the third side rejects unpolished may pass polished: no shortcut.
        let Some(p) = setup.pose(lam) else {
            clear = false;
            break;
        };
        rough[k] = Some((p.distance_to(reference), p));
    }
    if clear {
        let mut best: Option<(usize, f64)> = None;
        for (k, r) in rough.iter().enumerate() {
            if let Some((d, _)) = r {
                if best.is_none_or(|(_, b)| *d < b) {
                    best = Some((k, *d));
                }
            }
        }
        let (k, d) = best?;
        let p = rough[k]?.1;
        let separated = rough.iter().enumerate().all(|(j, r)| match r {
            Some((dj, q)) if j != k => {
                *dj > d + NEAREST_MARGIN
                    && rough[..j]
                        .iter()
                        .flatten()
                        .all(|(_, o)| o.distance_to(q) > NEAREST_MARGIN)
                    && p.distance_to(q) > NEAREST_MARGIN
            }
            _ => true,
        });
        if separated {
            if let Some(best) = setup.polished(roots[k]) {
                return Some(best);
            }
        }
    }
    solve(object, image)
        .into_iter()
        .min_by(|a, b| a.distance_to(reference).total_cmp(&b.distance_to(reference)))
}

/// Largest number of Newton steps [`nearest_from`] takes before it gives up (from a start
/// within a degree of the solution it needs three or four).
pub const NEWTON_STEPS: usize = 8;

/// How much nearer to the reference the pose of [`nearest_from`] must be, in
/// [`BToC::distance_to`]'s units, than the bound on every other P3P solution for it to be taken
/// for the nearest: far above the rounding (~1e-15) by which it and the closed form's copy of
/// the same solution differ.
pub const CERTIFY_MARGIN: f64 = 1e-9;

/// Residuals `Fₖ = λₚ² + λ_q² − 2cₖλₚλ_q − aₖ` of the three side equations (pairs (0,1), (0,2),
/// (1,2)), their Jacobian, and a bound on the rounding of each residual.
///
/// Pair `k` involves two depths only, so the Jacobian has two non-zeros per row,
/// `[[A, B, 0], [C, 0, D], [0, E, F]]`, kept as `[A, B, C, D, E, F]`: its inverse ([`inverse3`])
/// then takes a third of the dense adjugate's products (Newton on the triplets' depths inverts
/// three or four of these per triplet, thousands of triplets per swivel run).
#[inline]
fn sides(l: &[f64; 3], c: &[f64; 3], a: &[f64; 3]) -> ([f64; 3], [f64; 6], [f64; 3]) {
    let [l0, l1, l2] = *l;
    let side = |k: usize, lp: f64, lq: f64| {
        let cross = 2.0 * c[k] * lp * lq;
        let f = lp * lp + lq * lq - cross - a[k];
        let round = 8.0 * f64::EPSILON * (lp * lp + lq * lq + cross.abs() + a[k]);
        (f, round, 2.0 * (lp - c[k] * lq), 2.0 * (lq - c[k] * lp))
    };
    let (f0, r0, ja, jb) = side(0, l0, l1);
    let (f1, r1, jc, jd) = side(1, l0, l2);
    let (f2, r2, je, jf) = side(2, l1, l2);
    ([f0, f1, f2], [ja, jb, jc, jd, je, jf], [r0, r1, r2])
}

/// The inverse of the side equations' Jacobian `[[A, B, 0], [C, 0, D], [0, E, F]]` (as
/// [`sides`] gives it) by its adjugate, as rows; `None` when it is singular to rounding (the
/// rule of the dense inverse: `|det| ≤ 1e-12 · max|Jᵢⱼ|³`).
#[inline]
fn inverse3(j: &[f64; 6]) -> Option<[[f64; 3]; 3]> {
    let [a, b, c, d, e, f] = *j;
    let det = -(a * d * e) - b * c * f;
    let size = fmax(
        fmax(fmax(a.abs(), b.abs()), fmax(c.abs(), d.abs())),
        fmax(e.abs(), f.abs()),
    );
    // (NaN compares false: not invertible.)
    let invertible = det.abs() > 1e-12 * size * size * size;
    if !invertible {
        return None;
    }
    // Times the determinant's reciprocal: one division rather than nine.
    let k = 1.0 / det;
    Some([
        [-(d * e) * k, -(b * f) * k, b * d * k],
        [-(c * f) * k, a * f * k, -(a * d) * k],
        [c * e * k, -(a * e) * k, -(b * c) * k],
    ])
}

/// `m v` for a matrix given by rows.
#[inline]
fn apply3(m: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    let row = |r: &[f64; 3]| r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
    [row(&m[0]), row(&m[1]), row(&m[2])]
}

/// Largest absolute row sum: the ∞-norm of a matrix (by rows).
#[inline]
fn norm_inf(m: &[[f64; 3]; 3]) -> f64 {
    let row = |r: &[f64; 3]| r[0].abs() + r[1].abs() + r[2].abs();
    fmax(fmax(row(&m[0]), row(&m[1])), row(&m[2]))
}

/// The P3P solution nearest to `reference`, found without the closed form: Newton's method on
/// the three side equations, started from the depths of the reference pose, and kept only when
/// it is *proven* to be the solution [`solve_nearest`] would pick. `None` when that cannot be
/// shown (no convergence, a depth not positive, a near-double root, or a reference that is not
/// clearly nearer to this solution than to any other): the caller then falls back to
/// [`solve_nearest`].
///
/// Why: the triplet estimate asks for the nearest solution to a reference that is the
/// all-sensor pose of the same sample, a fraction of a degree from it, so finding all four
/// solutions (the quartic's roots, most of the cost) to throw three away is wasted work. Newton
/// from the reference lands on *a* solution, not necessarily the nearest; the certificate makes
/// the answer the same:
///
/// * The side equations `F(λ) = 0` are quadratic, so their Taylor series at a computed root `λ`
///   is exact: `F(λ + e) = r + J e + q(e)` with `r = F(λ)` and
///   `qₖ(e) = eₚ² + e_q² − 2cₖeₚe_q`, `‖q(e)‖∞ ≤ M‖e‖∞²`, `M = 2(1 + maxₖ|cₖ|)`. Another
///   solution `λ + e` therefore has `‖e‖∞ ≤ β(‖r‖ + M‖e‖²)` with `β = ‖J⁻¹‖∞`: either
///   `‖e‖ ≤ e₋` (this solution, to rounding) or `‖e‖ ≥ ρ = (1 + √(1 − 4β²M‖r‖)) / (2βM)`.
/// * Two solutions' sensor `i` lie on the same ray, so one depth differing by `ρ` (in metres
///   `ρ d₁₃`) moves that sensor by as much, and any other solution `Y` puts some sensor at
///   least `G = ρ d₁₃ − maxᵢ‖λᵢ yᵢ d₁₃ − ref(sᵢ)‖` from where the reference puts it.
/// * A sensor moved by `G` bounds [`BToC::distance_to`]: `G ≤ θ‖sᵢ‖ + ‖ΔT‖` gives
///   `distance(ref, Y) ≥ G / max(S, G + ‖T_ref‖)` with `S = maxᵢ‖sᵢ‖` (whatever `‖T_Y‖` is).
///
/// The solution is returned when that bound exceeds its own distance from the reference by
/// [`CERTIFY_MARGIN`]. The bound is loose (a worst case over directions, ~1 cm of depth for a
/// 30 cm triangle at 1 m) and fails when the reference is millimetres off the solution (the
/// triplets of the *design* positions, which the images do not fit). Then the other solutions
/// are bounded one by one instead: the quartic of [`solve`], divided by this solution's root
/// `v = λ₃/λ₁`, leaves a cubic whose roots (closed form) give every other candidate's depths,
/// hence `G` exactly for each, at the cost of the quartic's coefficients and one cubic.
///
/// The pose is exact to rounding (the triangle's sides hold to ~1e-16), so no polish by LM
/// follows; it differs from [`solve_nearest`]'s pose by rounding, not bit for bit. Where the
/// closed form loses a solution (quartic roots clustered to ~1e-6, which its root isolation
/// merges), the two differ: this one is then an exact solution nearer to the reference than
/// any the closed form found (the test counts such cases; none in the paper scene).
pub fn nearest_from(object: &[Point<B>; 3], image: &[ImagePoint; 3], reference: &BToC) -> Option<BToC> {
    let triangle = Triangle::new(object)?;
    let y = image.map(|m| m.ray().coords);
    let c = [y[0].dot(&y[1]), y[0].dot(&y[2]), y[1].dot(&y[2])];
    let at_ref = triangle.s.map(|p| reference.matrix() * p + reference.translation);
    triangle.nearest(&y, &c, &at_ref, reference)
}

/// The sensor side of [`nearest_from`]: what depends on the three sensors alone (their sides,
/// reach and the frame [`align`] maps from), computed once per triangle, because the triplet
/// estimate of a swivel run solves the same few triangles for every sample. [`Triangle::nearest`]
/// takes the sample's side (rays, their cosines, the reference's sensors) from a caller that
/// shares it between the triangles of a sample.
#[derive(Debug, Clone, Copy)]
pub struct Triangle {
    s: [Vector3<f64>; 3],
    /// `d₁₃`: depths are in units of it, as in `Setup`, so that the equations are O(1).
    sc: f64,
    /// The squared sides over `d₁₃²`, pairs (0,1), (0,2), (1,2).
    a: [f64; 3],
    /// `maxᵢ‖sᵢ‖`.
    reach: f64,
    frame: (Matrix3<f64>, Vector3<f64>),
}

impl Triangle {
    /// `None` for a degenerate triangle (coincident or collinear sensors), which has no pose.
    pub fn new(object: &[Point<B>; 3]) -> Option<Triangle> {
        let s = object.map(|p| p.coords);
        let d2 = |i: usize, j: usize| (s[i] - s[j]).norm_squared();
        let scale = d2(0, 2);
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        Some(Triangle {
            s,
            sc: scale.sqrt(),
            a: [d2(0, 1) / scale, 1.0, d2(1, 2) / scale],
            reach: s.iter().map(|p| p.norm()).fold(0.0, f64::max),
            frame: triangle_frame(&s)?,
        })
    }

    /// [`nearest_from`] given the unit rays `y` of the three image points, their cosines `c`
    /// (pairs (0,1), (0,2), (1,2)) and the sensors mapped by the reference (`at_ref`).
    pub fn nearest(
        &self,
        y: &[Vector3<f64>; 3],
        c: &[f64; 3],
        at_ref: &[Vector3<f64>; 3],
        reference: &BToC,
    ) -> Option<BToC> {
        self.nearest_offset(y, c, at_ref, reference, &[0.0; 3])
            .map(|(pose, _)| pose)
    }

    /// [`Triangle::nearest`] with Newton started `offset` (depths over `d₁₃`) from the
    /// reference's depths, and that offset of the solution found, for the next sample's start.
    ///
    /// Why: where the sensor positions do not fit the images (the design positions, millimetres
    /// off), every triplet's exact solution sits about the same way off the all-sensor pose,
    /// sample after sample: started from the reference's depths plus the last sample's offset,
    /// Newton needs a step fewer. The start changes which steps are taken, not the solution or
    /// its certificate (both judged against `reference`): the pose is the same to rounding.
    pub fn nearest_offset(
        &self,
        y: &[Vector3<f64>; 3],
        c: &[f64; 3],
        at_ref: &[Vector3<f64>; 3],
        reference: &BToC,
        offset: &[f64; 3],
    ) -> Option<(BToC, [f64; 3])> {
        let (a, sc) = (&self.a, self.sc);
        let m = 2.0 * (1.0 + fmax(fmax(c[0].abs(), c[1].abs()), c[2].abs()));
        let (r0, t0) = (reference.matrix(), reference.translation);
        // The reference's sensors projected onto the rays: the start. (Arrays written out, not
        // `[0, 1, 2].map(..)`: that was compiled into an out-of-line call per use.)
        let projected = [
            at_ref[0].dot(&y[0]) / sc,
            at_ref[1].dot(&y[1]) / sc,
            at_ref[2].dot(&y[2]) / sc,
        ];
        let mut l = [
            projected[0] + offset[0],
            projected[1] + offset[1],
            projected[2] + offset[2],
        ];
        // Positive and finite: a sum of positive numbers is infinite when one is (and NaN fails
        // `> 0`), so one test covers finiteness; `&`, not `&&`, for no branch per depth.
        let positive =
            |l: &[f64; 3]| (l[0] > 0.0) & (l[1] > 0.0) & (l[2] > 0.0) & (l[0] + l[1] + l[2] < f64::INFINITY);
        let mut converged = false;
        for _ in 0..NEWTON_STEPS {
            if !positive(&l) {
                return None;
            }
            let (f, j, _) = sides(&l, c, a);
            let inv = inverse3(&j)?;
            let step = apply3(&inv, &f);
            l = [l[0] - step[0], l[1] - step[1], l[2] - step[2]];
            // Newton's error after a step `e` is about βM‖e‖²/2: stop when that is at rounding.
            let e = fmax(fmax(step[0].abs(), step[1].abs()), step[2].abs());
            // (The depths are positive: no `abs` for their largest.)
            if norm_inf(&inv) * m * e * e <= 1e-14 * fmax(fmax(l[0], l[1]), l[2]) {
                converged = true;
                break;
            }
        }
        if !converged || !positive(&l) {
            return None;
        }
        let pts = [y[0] * (l[0] * sc), y[1] * (l[1] * sc), y[2] * (l[2] * sc)];
        // Finite when the sum of its entries is (each is at most 1 in size when all are finite).
        let pose = align_from(&self.frame, &pts).filter(|p| p.matrix().sum().is_finite())?;
        let found = |l: &[f64; 3]| [l[0] - projected[0], l[1] - projected[1], l[2] - projected[2]];
        // `pose.distance_to(reference)` without the logarithm of SO(3) it takes the angle from:
        // ‖R − R_ref‖_F = 2√2 sin(θ/2) gives the same angle (to rounding, which the margin covers).
        let half = fmin(0.5 * (pose.matrix() - r0).norm() / std::f64::consts::SQRT_2, 1.0);
        let rotation = 2.0 * asin_above(half);
        let t0_norm = t0.norm();
        let span = fmax(fmax(t0_norm, pose.translation.norm()), 1e-12);
        let near = rotation + (pose.translation - t0).norm() / span + CERTIFY_MARGIN;
        let reach = self.reach;
        let tau = fmax(t0_norm, 1e-12);
        // A solution that puts some sensor `g` from where the reference puts it is at least this
        // far from the reference (see above).
        let far = |g: f64| g / fmax(reach, g + tau);
        // The separation bound at the final depths: cheap, and enough when the reference is near.
        let (f, j, round) = sides(&l, c, a);
        let inv = inverse3(&j)?;
        let beta = norm_inf(&inv);
        let r = fmax(
            fmax(f[0].abs() + round[0], f[1].abs() + round[1]),
            f[2].abs() + round[2],
        );
        let disc = 1.0 - 4.0 * beta * beta * m * r;
        if disc > 0.0 {
            // 1 % below the bound for the rounding of β itself.
            let rho = 0.99 * (1.0 + disc.sqrt()) / (2.0 * beta * m) * sc;
            let moved = fmax(
                fmax((pts[0] - at_ref[0]).norm(), (pts[1] - at_ref[1]).norm()),
                (pts[2] - at_ref[2]).norm(),
            );
            if rho - moved > 0.0 && far(rho - moved) > near {
                return Some((pose, found(&l)));
            }
        }
        // Otherwise the other solutions themselves: the quartic's other roots (the closed form's
        // candidates, and more), from the cubic left by dividing out this one.
        let (num, den, quartic) = quartic_of(a, c);
        let others = other_roots(&quartic, l[2] / l[0])?;
        for &v in others.iter().flatten() {
            if v <= 0.0 {
                continue; // no candidate: a depth ratio is positive
            }
            let dv = den[0] + den[1] * v;
            if dv.abs() < 1e-12 {
                return None;
            }
            let u = (num[0] + num[1] * v + num[2] * v * v) / dv;
            if u <= 0.0 {
                continue;
            }
            let l1 = (1.0 / (1.0 + v * v - 2.0 * c[1] * v)).sqrt();
            let depth = [l1, u * l1, v * l1];
            let g = fmax(
                fmax(
                    (y[0] * (depth[0] * sc) - at_ref[0]).norm(),
                    (y[1] * (depth[1] * sc) - at_ref[1]).norm(),
                ),
                (y[2] * (depth[2] * sc) - at_ref[2]).norm(),
            );
            // 1e-6 relative for the rounding of the cubic's roots.
            let farther = far(g * (1.0 - 1e-6)) > near;
            if !farther {
                return None;
            }
        }
        Some((pose, found(&l)))
    }
}

/// An upper bound of `asin(x)` (to rounding) for `x` in [0, 1], within 2e-4 (relative) of it
/// below 0.5: the angle in [`Triangle::nearest`]'s distance to the reference, where only an
/// upper bound is needed (a larger distance can only refuse a certificate) and `asin` cost more
/// than the rest of that distance. `asin(x)/x = 1 + x²/6 + 3x⁴/40 + …` has positive
/// coefficients, so `(asin(x)/x − 1 − x²/6)/x⁴` grows with `x`; at 0.5 it is 0.0885, below the
/// 0.09 taken here.
#[inline]
fn asin_above(x: f64) -> f64 {
    if x <= 0.5 {
        let x2 = x * x;
        x * (1.0 + x2 * (1.0 / 6.0 + 0.09 * x2))
    } else {
        x.asin()
    }
}

/// The real roots of `quartic / (v − root)` (ascending coefficients), from the cubic's closed
/// form, each polished by Newton on the cubic. A complex pair whose imaginary part is below
/// 1e-6 (relative) is taken for a double real root (a root the quartic might have: taking it
/// can only refuse a certificate, never give a wrong one). `None` when the quartic's degree is
/// in doubt.
fn other_roots(quartic: &Poly, root: f64) -> Option<[Option<f64>; 3]> {
    let scale = quartic.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let quartic_degree = quartic[4].abs() > 1e-9 * scale;
    if !quartic_degree {
        return None;
    }
    // Synthetic division by (v − root), leading coefficient 1.
    let q = quartic.map(|x| x / quartic[4]);
    let c2 = q[3] + root;
    let c1 = q[2] + root * c2;
    let c0 = q[1] + root * c1;
    // v³ + c2 v² + c1 v + c0, depressed by v = t − c2/3: t³ + p t + r.
    let shift = c2 / 3.0;
    let p = c1 - c2 * shift;
    let r = 2.0 * shift * shift * shift - c1 * shift + c0;
    let disc = 0.25 * r * r + p * p * p / 27.0;
    let mut out = [None; 3];
    if disc > 0.0 {
        let a = -(0.5 * r).signum() * (0.5 * r.abs() + disc.sqrt()).cbrt();
        let b = if a != 0.0 { -p / (3.0 * a) } else { 0.0 };
        out[0] = Some(a + b - shift);
        let (re, im) = (-0.5 * (a + b) - shift, 0.75f64.sqrt() * (a - b));
        if im.abs() <= 1e-6 * (1.0 + re.abs()) {
            out[1] = Some(re);
        }
    } else {
        let rad = (-p / 3.0).max(0.0).sqrt();
        let cos3 = if rad > 0.0 {
            (-0.5 * r / (rad * rad * rad)).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let phi = cos3.acos() / 3.0;
        for (k, slot) in out.iter_mut().enumerate() {
            let t = 2.0 * rad * (phi - 2.0 * std::f64::consts::PI * k as f64 / 3.0).cos();
            *slot = Some(t - shift);
        }
    }
    for x in out.iter_mut().flatten() {
        for _ in 0..2 {
            let f = ((*x + c2) * *x + c1) * *x + c0;
            let d = (3.0 * *x + 2.0 * c2) * *x + c1;
            if d != 0.0 && (f / d).is_finite() {
                *x -= f / d;
            }
        }
    }
    Some(out)
}

/// Indices of three sensors spanning a large triangle (largest area among the first few
/// candidates), the best-conditioned P3P start.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;

    /// Three corners of the cube frame and their images at `truth`.
    fn triplet(frame: &[Point<B>], truth: &BToC) -> ([Point<B>; 3], [ImagePoint; 3]) {
        let obj = [frame[0], frame[3], frame[6]];
        (obj, obj.map(|o| truth.project(&o)))
    }

    #[test]
    fn quartic_roots_are_found() {
        // (x − 1)(x − 2)(x + 3)(x − 0.5) has four real roots.
        let p = mul(&mul(&[-1.0, 1.0], &[-2.0, 1.0]), &mul(&[3.0, 1.0], &[-0.5, 1.0]));
        let mut r = real_roots(&p);
        r.sort_by(f64::total_cmp);
        let want = [-3.0, 0.5, 1.0, 2.0];
        assert_eq!(r.len(), 4);
        for (a, b) in r.iter().zip(want) {
            assert!((a - b).abs() < 1e-13);
        }
        // x² + 1 has none.
        assert!(real_roots(&[1.0, 0.0, 1.0, 0.0, 0.0]).is_empty());
        // A double root is found once; (x − 1)² (x² + 1) has no other.
        let p = mul(&mul(&[-1.0, 1.0], &[-1.0, 1.0]), &[1.0, 0.0, 1.0]);
        let r = real_roots(&p);
        assert_eq!(r.len(), 1, "{r:?}");
        assert!((r[0] - 1.0).abs() < 1e-7);
        // Random quartics with four real roots, some close together, and two-real-root ones.
        let mut rng = Lcg(12);
        for k in 0..2000 {
            let mut want: Vec<f64> = (0..4).map(|_| rng.range(-5.0, 5.0)).collect();
            if k % 3 == 0 {
                want[1] = want[0] + 1e-4 * rng.range(0.5, 1.0);
            }
            let complex = k % 2 == 1;
            let q = if complex {
                // (x − r0)(x − r1)((x − a)² + b²), b not tiny.
                let (a, b) = (rng.range(-3.0, 3.0), rng.range(0.1, 2.0));
                want.truncate(2);
                mul(
                    &mul(&[-want[0], 1.0], &[-want[1], 1.0]),
                    &[a * a + b * b, -2.0 * a, 1.0],
                )
            } else {
                mul(
                    &mul(&[-want[0], 1.0], &[-want[1], 1.0]),
                    &mul(&[-want[2], 1.0], &[-want[3], 1.0]),
                )
            };
            let f = rng.range(0.1, 10.0);
            let q = q.map(|c| c * f);
            want.sort_by(f64::total_cmp);
            let got = real_roots(&q);
            assert_eq!(got.len(), want.len(), "{q:?}: {got:?} vs {want:?}");
            // A pair 1e-4 apart is ill-conditioned: rounding the coefficients alone moves it by
            // ~1e-8.
            let tol = if k % 3 == 0 { 1e-7 } else { 1e-9 };
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() < tol * (1.0 + w.abs()),
                    "{q:?}: {got:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn one_solution_is_the_truth_and_all_of_them_image_exactly() {
        let mut rng = Lcg(99);
        let frame = cube_frame();
        let mut worst = 0.0f64;
        for _ in 0..300 {
            let truth = random_pose(&mut rng);
            let (obj, img) = triplet(&frame, &truth);
            let sols = solve(&obj, &img);
            assert!(!sols.is_empty() && sols.len() <= 4);
            let best = sols
                .iter()
                .map(|p| pose_error(p, &truth))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(best);
            for p in &sols {
                for (o, m) in obj.iter().zip(&img) {
                    assert!((p.project(o) - *m).norm() < 1e-8);
                }
            }
        }
        eprintln!("worst P3P pose error {worst:e}");
        assert!(worst < 1e-9, "{worst}");
    }

    /// `solve_nearest` is, bit for bit, the nearest of `solve`'s poses, whether the reference is
    /// near one of them (the shortcut) or halfway between two (the full path); and the roots
    /// above a floor are exactly the roots above it.
    #[test]
    fn the_nearest_pose_is_the_nearest_of_all_bit_for_bit() {
        let mut rng = Lcg(7);
        let frame = cube_frame();
        let mut shortcut = 0;
        for i in 0..400 {
            let truth = random_pose(&mut rng);
            let (obj, img) = triplet(&frame, &truth);
            let all = solve(&obj, &img);
            let reference = match (i % 3, all.len()) {
                (0, _) | (_, 0 | 1) => nudged(
                    &truth,
                    Vector3::new(1e-3, -2e-3, 5e-4),
                    Vector3::new(1e-3, 0.0, -1e-3),
                ),
                // Between two candidates: the shortcut must not decide.
                (1, _) => BToC::from_matrix_unchecked(
                    *all[0].matrix(),
                    (all[0].translation + all[1].translation) / 2.0,
                ),
                _ => all[1],
            };
            let want = all
                .iter()
                .min_by(|a, b| a.distance_to(&reference).total_cmp(&b.distance_to(&reference)))
                .copied();
            let got = solve_nearest(&obj, &img, &reference);
            assert_eq!(got, want, "case {i}");
            let setup = Setup::new(&obj, &img).unwrap();
            let (r, n) = roots_above(&setup.quartic, 0.0);
            let every: Vec<f64> = real_roots(&setup.quartic)
                .into_iter()
                .filter(|&v| v > 0.0)
                .collect();
            assert_eq!(&r[..n], &every[..]);
            shortcut += usize::from(all.len() > 1 && i % 3 == 0);
        }
        assert!(shortcut > 50);
    }

    // What `pose::solve_near` gave for a triplet before `nearest_from`: the closed form's
    // nearest solution, polished by LM.
    use crate::pose::closed_form_near;

    /// The index of the candidate nearest to `p` (the first of equal distances).
    fn nearest_index(all: &[BToC], p: &BToC) -> Option<usize> {
        (0..all.len()).min_by(|&a, &b| all[a].distance_to(p).total_cmp(&all[b].distance_to(p)))
    }

    /// Newton from the reference against the closed form on thousands of triplets, exact and
    /// with 10 µrad of image noise, referenced as the validation references them (by the
    /// all-sensor least-squares pose of the same sample) and from up to a degree and a
    /// centimetre away: whenever it gives a pose, that pose is the closed form's nearest
    /// solution polished by LM to 1e-9 and the same candidate (branch); and it gives one for
    /// nearly every triplet.
    #[test]
    fn newton_from_the_reference_is_the_closed_forms_nearest_solution() {
        let mut rng = Lcg(23);
        // Per kind of reference (the all-sensor pose, up to 3 mrad and 2 mm off the truth, up to
        // 17 mrad and 1 cm off): triplets tried and certified.
        let (mut tried, mut certified, mut worst) = ([0usize; 3], [0usize; 3], 0.0f64);
        let mut lost = 0usize;
        for k in 0..2400 {
            let object = if k % 2 == 0 {
                square_frame()
            } else {
                cube_frame()[..5].to_vec()
            };
            let truth = random_pose(&mut rng);
            let noise = if k % 4 < 2 { 0.0 } else { 1.7e-5 };
            let image = noisy_images(&truth, &object, noise, &mut rng);
            let kind = (k / 4) % 3;
            let reference = if kind == 0 {
                crate::pose::solve(&object, &image).unwrap().pose
            } else {
                let (w, t) = [(0.0, 0.0), (0.003, 0.002), (0.017, 0.01)][kind];
                let axis = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                nudged(
                    &truth,
                    axis.normalize() * w * rng.range(0.0, 1.0),
                    Vector3::new(rng.range(-t, t), rng.range(-t, t), rng.range(-t, t)),
                )
            };
            for t in crate::pose::triplets::combinations(object.len()) {
                let obj = [object[t[0]], object[t[1]], object[t[2]]];
                let img = [image[t[0]], image[t[1]], image[t[2]]];
                tried[kind] += 1;
                let Some(got) = nearest_from(&obj, &img, &reference) else {
                    continue;
                };
                certified[kind] += 1;
                let want = closed_form_near(&obj, &img, &reference).expect("the closed form has a pose");
                let err = pose_error(&got, &want);
                for (o, m) in obj.iter().zip(&img) {
                    assert!((got.project(o) - *m).norm() < 1e-12, "case {k} {t:?}");
                }
                let all = solve(&obj, &img);
                if err > 1e-9 {
                    // The closed form lost this solution (roots of its quartic clustered to
                    // ~1e-6, where root isolation merges or rejects them): Newton's is an exact
                    // solution, nearer to the reference than anything the closed form found.
                    assert!(
                        all.iter().all(|p| p.distance_to(&got) > 1e-6),
                        "case {k} {t:?}: {err:e}"
                    );
                    assert!(got.distance_to(&reference) < want.distance_to(&reference));
                    lost += 1;
                    continue;
                }
                worst = worst.max(err);
                assert_eq!(
                    nearest_index(&all, &got),
                    nearest_index(&all, &reference),
                    "case {k} {t:?}: another branch"
                );
            }
        }
        eprintln!("certified {certified:?} of {tried:?}; worst difference {worst:e}; lost by the closed form {lost}");
        assert!(lost * 1000 <= tried.iter().sum::<usize>(), "{lost}");
        assert!(
            certified[0] as f64 >= 0.99 * tried[0] as f64,
            "{certified:?} of {tried:?}"
        );
    }

    /// Along a swivel-like run with a reference millimetres off (as the design positions'
    /// all-sensor pose is), Newton started from the last sample's offset gives the pose started
    /// from the reference's depths, to rounding, and its offset is the solution's: fed back on
    /// the same sample it starts at the solution.
    #[test]
    fn newton_from_the_last_offset_gives_the_same_pose() {
        let mut rng = Lcg(53);
        let frame = cube_frame();
        let obj = [frame[0], frame[3], frame[6]];
        let tri = Triangle::new(&obj).unwrap();
        let base = random_pose(&mut rng);
        let mut offset = [0.0; 3];
        for k in 0..200 {
            let truth = nudged(&base, Vector3::new(0.0, 0.004 * k as f64, 0.0), Vector3::zeros());
            let img = noisy_images(&truth, &obj, 1.7e-5, &mut rng);
            let img = [img[0], img[1], img[2]];
            let reference = nudged(
                &truth,
                Vector3::new(0.002, -0.001, 0.0),
                Vector3::new(0.001, 0.0, -0.002),
            );
            let y = img.map(|m| m.ray().coords);
            let c = [y[0].dot(&y[1]), y[0].dot(&y[2]), y[1].dot(&y[2])];
            let at_ref = obj.map(|s| reference.transform(&s).coords);
            let Some(want) = tri.nearest(&y, &c, &at_ref, &reference) else {
                continue;
            };
            let (got, next) = tri.nearest_offset(&y, &c, &at_ref, &reference, &offset).unwrap();
            assert!(
                pose_error(&got, &want) < 1e-13,
                "{k}: {:e}",
                pose_error(&got, &want)
            );
            let (again, same) = tri.nearest_offset(&y, &c, &at_ref, &reference, &next).unwrap();
            assert!(pose_error(&again, &want) < 1e-13);
            assert!((0..3).all(|i| (same[i] - next[i]).abs() < 1e-13));
            offset = next;
        }
    }

    /// A reference halfway between two solutions, or at a candidate other than the truth: no
    /// certificate where the nearest is in doubt, and the right one where it is given.
    #[test]
    fn an_ambiguous_reference_is_left_to_the_closed_form() {
        let mut rng = Lcg(41);
        let frame = cube_frame();
        let (mut between, mut refused) = (0, 0);
        for i in 0..400 {
            let truth = random_pose(&mut rng);
            let (obj, img) = triplet(&frame, &truth);
            let all = solve(&obj, &img);
            if all.len() < 2 {
                continue;
            }
            let reference = if i % 2 == 0 {
                between += 1;
                BToC::from_matrix_unchecked(
                    so3_mid(all[0].matrix(), all[1].matrix()),
                    (all[0].translation + all[1].translation) / 2.0,
                )
            } else {
                all[1]
            };
            match nearest_from(&obj, &img, &reference) {
                None => refused += usize::from(i % 2 == 0),
                Some(got) => {
                    let want = closed_form_near(&obj, &img, &reference).unwrap();
                    assert!(pose_error(&got, &want) < 1e-9, "case {i}");
                    assert_eq!(nearest_index(&all, &got), nearest_index(&all, &reference));
                }
            }
        }
        assert!(
            between > 50 && refused * 10 >= between * 9,
            "{refused} of {between}"
        );
    }

    /// The rotation halfway along the geodesic from `a` to `b`.
    fn so3_mid(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
        crate::so3::exp(&(crate::so3::log(&(b * a.transpose())) * 0.5)) * a
    }

    /// The side equations' Jacobian and its sparse inverse against the dense matrix of the
    /// same equations and nalgebra's inverse; `fmax`/`fmin` as `f64::max`/`min` on numbers.
    #[test]
    fn the_sparse_jacobian_inverse_is_the_dense_inverse() {
        let mut rng = Lcg(17);
        for _ in 0..1000 {
            let l = [rng.range(0.5, 3.0), rng.range(0.5, 3.0), rng.range(0.5, 3.0)];
            let c = [rng.range(0.9, 1.0), rng.range(0.9, 1.0), rng.range(0.9, 1.0)];
            let a = [rng.range(0.2, 2.0), 1.0, rng.range(0.2, 2.0)];
            let (f, j, _) = sides(&l, &c, &a);
            let pairs = [(0usize, 1usize), (0, 2), (1, 2)];
            let mut dense = Matrix3::zeros();
            for (k, &(p, q)) in pairs.iter().enumerate() {
                assert_eq!(f[k], l[p] * l[p] + l[q] * l[q] - 2.0 * c[k] * l[p] * l[q] - a[k]);
                dense[(k, p)] = 2.0 * l[p] - 2.0 * c[k] * l[q];
                dense[(k, q)] = 2.0 * l[q] - 2.0 * c[k] * l[p];
            }
            assert_eq!(
                j,
                [
                    dense[(0, 0)],
                    dense[(0, 1)],
                    dense[(1, 0)],
                    dense[(1, 2)],
                    dense[(2, 1)],
                    dense[(2, 2)]
                ]
            );
            let want = dense.try_inverse().unwrap();
            let got = inverse3(&j).unwrap();
            let size = want.amax();
            for (r, row) in got.iter().enumerate() {
                for (k, x) in row.iter().enumerate() {
                    assert!((x - want[(r, k)]).abs() <= 1e-12 * size, "{got:?} vs {want}");
                }
            }
            let dense_norm = (0..3).map(|i| want.row(i).abs().sum()).fold(0.0, f64::max);
            assert!((norm_inf(&got) - dense_norm).abs() <= 1e-12 * dense_norm);
            let step = apply3(&got, &f);
            let dense_step = want * Vector3::from(f);
            assert!((Vector3::from(step) - dense_step).amax() <= 1e-12 * (1.0 + dense_step.amax()));
            assert_eq!(fmax(l[0], l[1]), l[0].max(l[1]));
            assert_eq!(fmin(l[0], l[1]), l[0].min(l[1]));
        }
        // Singular (two equal rows' worth: all depths equal and cosines one) and NaN: no inverse.
        let (_, j, _) = sides(&[1.0, 1.0, 1.0], &[1.0, 1.0, 1.0], &[0.0, 1.0, 0.0]);
        assert!(inverse3(&j).is_none());
        assert!(inverse3(&[f64::NAN, 1.0, 1.0, 1.0, 1.0, 1.0]).is_none());
    }

    #[test]
    fn asin_above_is_an_upper_bound_close_to_asin() {
        for i in 0..=10000 {
            let x = i as f64 / 10000.0;
            let (b, a) = (asin_above(x), x.asin());
            assert!(b >= a * (1.0 - 2e-16) && b <= a * (1.0 + 2e-4), "{x}: {b} {a}");
        }
    }

    #[test]
    fn degenerate_triangles_give_no_pose() {
        let obj = [
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(2.0, 0.0, 0.0),
        ];
        let img = [
            ImagePoint::new(0.0, 0.0),
            ImagePoint::new(0.1, 0.0),
            ImagePoint::new(0.2, 0.0),
        ];
        for p in solve(&obj, &img) {
            assert!(p.matrix().iter().all(|x| x.is_finite()));
        }
        let same = [Point::origin(); 3];
        assert!(solve(&same, &img).is_empty());
    }
}

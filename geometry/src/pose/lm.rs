//! Levenberg–Marquardt refinement of a pose on SO(3) × R³.
//!
//! Hand-written rather than the `levenberg-marquardt` crate because the problem is tiny and
//! fixed-size (6 unknowns): accumulating the 6×6 normal equations point by point keeps one pose
//! well under a microsecond, which a general dynamic-size solver cannot.
//!
//! Parametrisation: the sensors are centred on their centroid `c` (better conditioning: the
//! rotation and translation steps decouple), the unknowns are `R` and the centroid's position
//! `T_c = T + R c`, and a step `(δ, t)` updates `R ← exp([δ]×) R`, `T_c ← T_c + t`.

use super::{fmax, BToC};
use crate::frames::{Point, B};
use crate::image::ImagePoint;
use nalgebra::{Matrix2x3, Matrix3, Vector2, Vector3};

/// Stopping rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    pub max_iterations: usize,
    /// Stop once the next step would be smaller than this (radians plus translation relative
    /// to the distance), judged from the step just taken: a step below it is the last, and so
    /// is a step `s_k` whose predicted successor `s_k² / s_(k−1)` (the convergence factor
    /// `s_k / s_(k−1)` kept) is below it with a margin of [`RATE_MARGIN`]. On exact data
    /// Gauss–Newton is quadratic and does better than that prediction; on noisy data it is
    /// linear, and the factor of a small frame's poorly determined tilt, which the first steps
    /// hide, can be ~0.1: hence the margin. `0.0` iterates until the cost stops falling.
    pub step_tolerance: f64,
}

/// Safety factor on the predicted next step (see [`LmOptions::step_tolerance`]): without it,
/// 10 µrad of image noise left poses 1e-9 from the least-squares one in tests.
pub const RATE_MARGIN: f64 = 100.0;

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 50,
            step_tolerance: 1e-10,
        }
    }
}

/// Sum of squared image-point residuals; infinite when a sensor is not in front (z ≤ 0).
#[inline]
pub fn cost(pose: &BToC, object: &[Point<B>], image: &[ImagePoint]) -> f64 {
    let mut c = 0.0;
    for (s, m) in object.iter().zip(image) {
        let p = pose.transform(s).coords;
        if !(p.z > 0.0 && p.z < f64::INFINITY) {
            return f64::INFINITY;
        }
        c += (Vector2::new(p.x / p.z, p.y / p.z) - m.vector()).norm_squared();
    }
    c
}

/// Derivative of the image point `(x/z, y/z)` with respect to the point in frame C.
#[inline]
pub fn projection_jacobian(p: &Vector3<f64>) -> Matrix2x3<f64> {
    let iz = 1.0 / p.z;
    Matrix2x3::new(iz, 0.0, -p.x * iz * iz, 0.0, iz, -p.y * iz * iz)
}

/// Residual `(x/z − u, y/z − v)` and its 2×6 Jacobian with respect to the step `(δ, t)`, for a
/// sensor at `q = R s` relative to the centroid and `p = q + T_c`.
#[inline]
pub fn residual_and_jacobian(
    q: &Vector3<f64>,
    p: &Vector3<f64>,
    m: &ImagePoint,
) -> (Vector2<f64>, [[f64; 6]; 2]) {
    let iz = 1.0 / p.z;
    let (u, v) = (p.x * iz, p.y * iz);
    let r = Vector2::new(u - m.x, v - m.y);
    // dr/dp = [[1/z, 0, −u/z], [0, 1/z, −v/z]]; dp/dδ = −[q]×; dp/dt = I.
    let a = [iz, 0.0, -u * iz];
    let b = [0.0, iz, -v * iz];
    let row = |d: [f64; 3]| -> [f64; 6] {
        // dᵀ(−[q]×)δ = −d·(q × δ) = (q × d)·δ: the rotation part of the row is q × d.
        let c = [
            q.y * d[2] - q.z * d[1],
            q.z * d[0] - q.x * d[2],
            q.x * d[1] - q.y * d[0],
        ];
        [c[0], c[1], c[2], d[0], d[1], d[2]]
    };
    (r, [row(a), row(b)])
}

/// The Gauss–Newton normal equations at one pose: cost `Σ‖r‖²`, `JᵀJ` (upper triangle only) and
/// `Jᵀr`, with respect to the step `(δ, t)`.
struct Normal {
    cost: f64,
    jtj: [[f64; 6]; 6],
    jtr: [f64; 6],
}

/// One pass over the sensors at the pose `(r, tc)` (sensors centred on `c`). `None` when a sensor
/// is not in front of the lighthouse.
///
/// The two Jacobian rows of a sensor ([`residual_and_jacobian`]) are `[q × dₖ, dₖ]` with
/// `d₁ = (1, 0, −u)/z` and `d₂ = (0, 1, −v)/z`; their zeros and shared factors are used below
/// so that a sensor costs about 60 multiplications instead of the 110 of the dense 2×6 product
/// (the test checks the result against that product).
#[inline]
fn normal_equations(
    object: &[Point<B>],
    image: &[ImagePoint],
    c: &Vector3<f64>,
    r: &Matrix3<f64>,
    tc: &Vector3<f64>,
) -> Option<Normal> {
    let mut cost = 0.0;
    // Rotation block (upper triangle), rotation–translation block, and the four distinct
    // entries of the translation block: Σ 1/z², Σ −u/z², Σ −v/z², Σ (u² + v²)/z².
    let mut rr = [0.0f64; 6];
    let mut rt = [[0.0f64; 3]; 3];
    let mut tt = [0.0f64; 4];
    let mut g = [0.0f64; 6];
    for (s, m) in object.iter().zip(image) {
        let q = r * (s.coords - c);
        let p = q + tc;
        if !(p.z > 0.0 && p.z < f64::INFINITY) {
            return None;
        }
        let iz = 1.0 / p.z;
        let (u, v) = (p.x * iz, p.y * iz);
        let (ru, rv) = (u - m.x, v - m.y);
        cost += ru * ru + rv * rv;
        // q × d₁ and q × d₂.
        let a = [-u * q.y * iz, (q.z + u * q.x) * iz, -q.y * iz];
        let b = [-(v * q.y + q.z) * iz, v * q.x * iz, q.x * iz];
        rr[0] += a[0] * a[0] + b[0] * b[0];
        rr[1] += a[0] * a[1] + b[0] * b[1];
        rr[2] += a[0] * a[2] + b[0] * b[2];
        rr[3] += a[1] * a[1] + b[1] * b[1];
        rr[4] += a[1] * a[2] + b[1] * b[2];
        rr[5] += a[2] * a[2] + b[2] * b[2];
        for i in 0..3 {
            rt[i][0] += a[i] * iz;
            rt[i][1] += b[i] * iz;
            rt[i][2] -= (u * a[i] + v * b[i]) * iz;
            g[i] += a[i] * ru + b[i] * rv;
        }
        let iz2 = iz * iz;
        tt[0] += iz2;
        tt[1] -= u * iz2;
        tt[2] -= v * iz2;
        tt[3] += (u * u + v * v) * iz2;
        g[3] += ru * iz;
        g[4] += rv * iz;
        g[5] -= (u * ru + v * rv) * iz;
    }
    // Symmetric (the lower triangle is never read): not zeros below the diagonal, which the
    // compiler wrote with a `memset` call per pass.
    let jtj = [
        [rr[0], rr[1], rr[2], rt[0][0], rt[0][1], rt[0][2]],
        [rr[1], rr[3], rr[4], rt[1][0], rt[1][1], rt[1][2]],
        [rr[2], rr[4], rr[5], rt[2][0], rt[2][1], rt[2][2]],
        [rt[0][0], rt[1][0], rt[2][0], tt[0], 0.0, tt[1]],
        [rt[0][1], rt[1][1], rt[2][1], 0.0, tt[0], tt[2]],
        [rt[0][2], rt[1][2], rt[2][2], tt[1], tt[2], tt[3]],
    ];
    Some(Normal { cost, jtj, jtr: g })
}

/// The cost alone at `(r, tc)`: for the last step, whose Jacobian nobody needs.
#[inline]
fn cost_centred(
    object: &[Point<B>],
    image: &[ImagePoint],
    c: &Vector3<f64>,
    r: &Matrix3<f64>,
    tc: &Vector3<f64>,
) -> f64 {
    let mut cost = 0.0;
    for (s, m) in object.iter().zip(image) {
        let p = r * (s.coords - c) + tc;
        if !(p.z > 0.0 && p.z < f64::INFINITY) {
            return f64::INFINITY;
        }
        let iz = 1.0 / p.z;
        let (du, dv) = (p.x * iz - m.x, p.y * iz - m.y);
        cost += du * du + dv * dv;
    }
    cost
}

/// `exp([δ]×) R`. LM steps after the first are tiny, so below 10 mrad the exponential comes
/// from its Taylor series (error below 1e-27 there) instead of `sin` and `cos`.
#[inline]
fn rotate_left(d: &Vector3<f64>, r: &Matrix3<f64>) -> Matrix3<f64> {
    let t2 = d.norm_squared();
    let (a, b) = if t2 < 1e-4 {
        // sin t / t and (1 − cos t) / t², through t⁸.
        (
            1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))),
            0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0)))),
        )
    } else {
        let t = t2.sqrt();
        let (s, c) = t.sin_cos();
        (s / t, (1.0 - c) / t2)
    };
    // Rodrigues: I + a [δ]× + b [δ]×², with [δ]×² = δδᵀ − t² I.
    let (x, y, z) = (d.x, d.y, d.z);
    let e = Matrix3::new(
        1.0 - b * (y * y + z * z),
        b * x * y - a * z,
        b * x * z + a * y,
        b * x * y + a * z,
        1.0 - b * (x * x + z * z),
        b * y * z - a * x,
        b * x * z - a * y,
        b * y * z + a * x,
        1.0 - b * (x * x + y * y),
    );
    e * r
}

/// Refines `start` to the least-squares pose. Never fails: a hopeless start comes back with a
/// large or infinite `rms` for the caller to judge.
///
/// The last step (see [`LmOptions::step_tolerance`]) is applied if it does not raise the cost,
/// and only the cost is evaluated there: its Jacobian would serve no further step. A start that is already at the noise floor (the planar
/// closed form on exact data, a warm start from the previous sample) thus costs one pass with
/// the Jacobian, one 6×6 solve and one pass without.
pub fn refine(
    object: &[Point<B>],
    image: &[ImagePoint],
    start: &BToC,
    opts: &LmOptions,
) -> super::PoseSolution {
    let n = object.len().max(1);
    let c = object.iter().map(|s| s.coords).sum::<Vector3<f64>>() / n as f64;
    let mut r = *start.matrix();
    let mut tc = start.translation + r * c;
    let mut lambda = 1e-6;
    let mut iterations = 0;
    // One pass gives the cost and the normal equations at a trial pose, so an accepted step
    // already holds what the next iteration needs (near convergence nothing is rejected).
    let Some(mut cur) = normal_equations(object, image, &c, &r, &tc) else {
        return super::PoseSolution {
            pose: *start,
            rms: f64::INFINITY,
            iterations,
        };
    };
    let mut previous_step = f64::INFINITY;
    'outer: while iterations < opts.max_iterations && cur.cost > 0.0 && cur.cost < f64::INFINITY {
        iterations += 1;
        let mut accepted = false;
        for tries in 0..12 {
            let mut a = cur.jtj;
            for (i, row) in a.iter_mut().enumerate() {
                row[i] += lambda * fmax(cur.jtj[i][i], 1e-12);
            }
            let Some(step) = super::spd::solve_upper(a, &cur.jtr) else {
                lambda *= 10.0;
                continue;
            };
            let d = -Vector3::new(step[0], step[1], step[2]);
            let t = -Vector3::new(step[3], step[4], step[5]);
            let r_new = rotate_left(&d, &r);
            let tc_new = tc + t;
            let step_norm = d.norm() + t.norm() / fmax(tc.norm(), 1e-12);
            // The factor is only meaningful for an undamped step (damping after a rejection
            // shrinks the step without the pose being any closer).
            let last = step_norm < opts.step_tolerance
                || (tries == 0
                    && previous_step < f64::INFINITY
                    && RATE_MARGIN * step_norm * step_norm < opts.step_tolerance * previous_step);
            if last {
                let new = cost_centred(object, image, &c, &r_new, &tc_new);
                if new <= cur.cost {
                    r = r_new;
                    tc = tc_new;
                    cur.cost = new;
                }
                break 'outer;
            }
            match normal_equations(object, image, &c, &r_new, &tc_new) {
                Some(next) if next.cost <= cur.cost => {
                    let stalled = next.cost == cur.cost; // no progress left to make
                    r = r_new;
                    tc = tc_new;
                    cur = next;
                    lambda = fmax(lambda * 0.1, 1e-12);
                    if stalled {
                        break 'outer;
                    }
                    previous_step = step_norm;
                    accepted = true;
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !accepted {
            break;
        }
    }
    // `r` is exp([δ]×) applied to a rotation at every step: a rotation to rounding.
    let pose = BToC::from_matrix_unchecked(r, tc - r * c);
    super::PoseSolution {
        pose,
        rms: (cur.cost / n as f64).sqrt(),
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;
    use crate::so3;
    use nalgebra::Vector6;

    /// The structured normal equations against the dense product of the Jacobian rows (which
    /// the next test checks against finite differences).
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn normal_equations_match_the_dense_jacobian_product() {
        let mut rng = Lcg(4);
        let object = cube_frame();
        for _ in 0..20 {
            let pose = random_pose(&mut rng);
            let image: Vec<_> = images(&pose, &object)
                .iter()
                .map(|m| *m + Vector2::new(0.003, -0.002))
                .collect();
            let c = object.iter().map(|s| s.coords).sum::<Vector3<f64>>() / object.len() as f64;
            let tc = pose.translation + pose.matrix() * c;
            let ne = normal_equations(&object, &image, &c, pose.matrix(), &tc).unwrap();
            let (mut jtj, mut jtr, mut cost) = ([[0.0f64; 6]; 6], [0.0f64; 6], 0.0);
            for (s, m) in object.iter().zip(&image) {
                let q = pose.matrix() * (s.coords - c);
                let (res, rows) = residual_and_jacobian(&q, &(q + tc), m);
                cost += res.norm_squared();
                for k in 0..2 {
                    for i in 0..6 {
                        for j in 0..6 {
                            jtj[i][j] += rows[k][i] * rows[k][j];
                        }
                        jtr[i] += rows[k][i] * res[k];
                    }
                }
            }
            let scale = jtj.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
            for i in 0..6 {
                for j in i..6 {
                    assert!((ne.jtj[i][j] - jtj[i][j]).abs() < 1e-13 * scale, "({i},{j})");
                }
                assert!((ne.jtr[i] - jtr[i]).abs() < 1e-15, "{i}");
            }
            assert!((ne.cost - cost).abs() < 1e-15 * cost);
        }
    }

    /// The Taylor branch and the `sin`/`cos` branch of the step's exponential against
    /// [`so3::exp`], on both sides of the switch.
    #[test]
    fn rotate_left_is_exp_times_r() {
        let mut rng = Lcg(8);
        for k in 0..200 {
            let r = *random_pose(&mut rng).matrix();
            let axis = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let angle = 10f64.powf(rng.range(-9.0, 0.0)) * if k % 2 == 0 { 1.0 } else { 3.0 };
            let d = axis.normalize() * angle;
            let want = so3::exp(&d) * r;
            let got = rotate_left(&d, &r);
            assert!((got - want).norm() < 4e-16, "{angle}: {}", (got - want).norm());
        }
    }

    /// The analytic Jacobian of the step against central finite differences.
    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let mut rng = Lcg(21);
        for _ in 0..20 {
            let pose = random_pose(&mut rng);
            let s = Point::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), rng.range(-0.05, 0.05));
            let m = ImagePoint::new(0.01, -0.02);
            let q = pose.matrix() * s.coords;
            let p = q + pose.translation;
            let (r0, rows) = residual_and_jacobian(&q, &p, &m);
            assert!((r0 - (pose.project(&s) - m)).norm() < 1e-15);
            let h = 1e-6;
            for j in 0..6 {
                let mut e = Vector6::zeros();
                e[j] = h;
                let moved = |e: &Vector6<f64>| {
                    let d = Vector3::new(e[0], e[1], e[2]);
                    let t = Vector3::new(e[3], e[4], e[5]);
                    let pp = so3::exp(&d) * q + pose.translation + t;
                    Vector2::new(pp.x / pp.z, pp.y / pp.z) - m.vector()
                };
                let fd = (moved(&e) - moved(&(-e))) / (2.0 * h);
                for k in 0..2 {
                    let err = (fd[k] - rows[k][j]).abs();
                    assert!(
                        err < 1e-8 * (1.0 + fd[k].abs()),
                        "row {k} col {j}: {} vs {}",
                        fd[k],
                        rows[k][j]
                    );
                }
            }
        }
    }

    #[test]
    fn refine_is_a_fixed_point_at_the_truth_and_reports_a_bad_start() {
        let mut rng = Lcg(2);
        let object = square_frame();
        let truth = random_pose(&mut rng);
        let image = images(&truth, &object);
        let sol = refine(&object, &image, &truth, &LmOptions::default());
        assert!(pose_error(&sol.pose, &truth) < 1e-14);
        // A start with the frame behind the lighthouse cannot be evaluated.
        let behind = BToC::new(truth.rotation, -truth.translation);
        assert!(refine(&object, &image, &behind, &LmOptions::default())
            .rms
            .is_infinite());
    }
}

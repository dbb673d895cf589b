//! Deterministic inputs of the pose and conic benchmarks, with their truth.
//!
//! One place makes them so that the criterion benches (`geometry/benches/{pose,conic}.rs`), the
//! exporter (`examples/export_bench_inputs.rs`) and the OpenCV comparison
//! (`bench/compare_opencv.py`) time and score exactly the same numbers. The single-scene inputs
//! are generated exactly as the benches made them before this module existed (same constants,
//! same xorshift stream), so switching the benches over changes no figure.
//!
//! Nothing here is random at run time: every generator is a fixed-seed integer stream, so the
//! same inputs come out on every machine.

use crate::frames::{Point, B};
use crate::image::ImagePoint;
use crate::pose::BToC;
use crate::so3;
use nalgebra::{Matrix2, Vector2, Vector3};

/// The seed paper's frame: four coplanar sensors on a square at z = 0.035 m.
pub fn square() -> Vec<Point<B>> {
    vec![
        Point::new(0.0415, 0.0415, 0.035),
        Point::new(0.0415, 0.2725, 0.035),
        Point::new(0.2725, 0.2725, 0.035),
        Point::new(0.2725, 0.0415, 0.035),
    ]
}

/// Eight non-coplanar sensors on the corners of a box (no symmetry about the origin).
pub fn cube() -> Vec<Point<B>> {
    let mut v = Vec::new();
    for &x in &[-0.1, 0.12] {
        for &y in &[-0.11, 0.09] {
            for &z in &[-0.05, 0.1] {
                v.push(Point::new(x, y, z));
            }
        }
    }
    v
}

/// The two sensor layouts of the pose bench, by the name the bench prints.
pub fn pose_objects() -> [(&'static str, Vec<Point<B>>); 2] {
    [("4 coplanar", square()), ("8 non-coplanar", cube())]
}

/// One pose problem: the images of `object` under `truth`, and a warm start `previous`.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseCase {
    pub truth: BToC,
    /// The pose one sample earlier, as a tracker would start from it.
    pub previous: BToC,
    pub image: Vec<ImagePoint>,
}

/// Frame B's +z towards the lighthouse (the −z of frame C).
fn facing() -> nalgebra::Matrix3<f64> {
    so3::exp(&Vector3::new(std::f64::consts::PI, 0.0, 0.0))
}

/// The warm start the pose bench uses: one sample earlier at one turn per 10 s and 120 Hz is
/// 5 mrad and a few mm away.
fn one_sample_earlier(truth: &BToC) -> BToC {
    BToC::from_matrix_unchecked(
        so3::exp(&Vector3::new(0.0, 0.005, 0.0)) * truth.matrix(),
        truth.translation + Vector3::new(0.001, 0.0, -0.001),
    )
}

/// The single noise-free scene of the pose bench.
pub fn pose_scene(object: &[Point<B>]) -> PoseCase {
    let truth = BToC::from_matrix_unchecked(
        so3::exp(&Vector3::new(0.3, -0.2, 0.4)) * facing(),
        Vector3::new(0.1, -0.3, 1.1),
    );
    let previous = one_sample_earlier(&truth);
    let image = object.iter().map(|s| truth.project(s)).collect();
    PoseCase {
        truth,
        previous,
        image,
    }
}

/// Standard deviation of the image noise of [`pose_samples`], tangent units (≈ rad): the
/// decoded-angle noise on the noisy shared vectors (21 µrad RMS).
pub const POSE_NOISE: f64 = 20e-6;

/// Number of samples [`pose_samples`] makes for the comparison.
pub const POSE_SAMPLES: usize = 1000;

/// A 64-bit LCG (Knuth's MMIX constants): the same stream as the pose tests' generator.
#[derive(Debug, Clone)]
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }

    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// Standard normal (Box–Muller, one of the pair).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: ln is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// A random pose 0.7–2 m in front of the lighthouse, the frame facing it within 1 rad.
pub fn random_pose(rng: &mut Lcg) -> BToC {
    let w = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
    let r = so3::exp(&(w.normalize() * rng.range(0.0, 1.0))) * facing();
    let t = Vector3::new(rng.range(-0.4, 0.4), rng.range(-0.4, 0.4), rng.range(0.7, 2.0));
    BToC::from_matrix_unchecked(r, t)
}

/// `n` pose problems with known truth: random poses (see [`random_pose`]), the images with
/// independent Gaussian noise of `sigma` on each coordinate, the warm start one sample earlier.
/// The accuracy half of the comparison: the single bench scene is noise-free and says nothing
/// about how a solver copes with real data.
pub fn pose_samples(object: &[Point<B>], n: usize, sigma: f64, seed: u64) -> Vec<PoseCase> {
    let mut rng = Lcg(seed);
    (0..n)
        .map(|_| {
            let truth = random_pose(&mut rng);
            let image = object
                .iter()
                .map(|s| truth.project(s) + Vector2::new(sigma * rng.normal(), sigma * rng.normal()))
                .collect();
            PoseCase {
                previous: one_sample_earlier(&truth),
                truth,
                image,
            }
        })
        .collect()
}

/// The seed of [`pose_samples`] for each layout in [`pose_objects`] order.
pub const POSE_SEEDS: [u64; 2] = [7, 11];

/// The ellipse the conic bench samples: `p(t) = centre + A (cos t, sin t)`.
pub const CONIC_CENTRE: [f64; 2] = [-0.03, -0.3];
/// Rows of `A` in [`CONIC_CENTRE`]'s parametrisation (`A[0][1]` is zero: [`conic_points`]
/// relies on it).
pub const CONIC_A: [[f64; 2]; 2] = [[0.2, 0.0], [0.01, 0.08]];
/// Each coordinate gets uniform noise of this full width (±2e-5, σ = 4e-5/√12 ≈ 11.5 µrad).
pub const CONIC_NOISE_WIDTH: f64 = 4e-5;
/// Points of the conic bench: one swivel run of the seed paper.
pub const CONIC_POINTS: usize = 10_000;

/// `n` points on the [`CONIC_CENTRE`]/[`CONIC_A`] ellipse, 1,000 per turn, with xorshift noise:
/// the conic bench's input, and what `examples/export_bench_inputs.rs` hands to OpenCV.
pub fn conic_points(n: usize) -> Vec<ImagePoint> {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut noise = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let [c0, c1] = CONIC_CENTRE;
    let a = CONIC_A;
    let w = CONIC_NOISE_WIDTH;
    (0..n)
        .map(|k| {
            let t = k as f64 * 2.0 * std::f64::consts::PI / 1000.0;
            let (s, c) = t.sin_cos();
            // Two statements: the noise stream's order (x before y) is part of the input.
            let x = c0 + a[0][0] * c + w * noise();
            let y = c1 + a[1][1] * s + a[1][0] * c + w * noise();
            ImagePoint::new(x, y)
        })
        .collect()
}

/// The true ellipse of [`conic_points`]: centre, semi-axes (major first) and the major axis'
/// angle from x in (−π/2, π/2], from the singular values of `A`.
pub fn conic_truth() -> crate::conic::Ellipse {
    let a = Matrix2::new(CONIC_A[0][0], CONIC_A[0][1], CONIC_A[1][0], CONIC_A[1][1]);
    // Points satisfy (p − c)ᵀ (A Aᵀ)⁻¹ (p − c) = 1: the axes are the eigenvectors of A Aᵀ and the
    // semi-axes the square roots of its eigenvalues.
    let eig = nalgebra::SymmetricEigen::new(a * a.transpose());
    let (major, minor) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let v = eig.eigenvectors.column(major);
    let mut angle = v[1].atan2(v[0]);
    if angle > std::f64::consts::FRAC_PI_2 {
        angle -= std::f64::consts::PI;
    } else if angle <= -std::f64::consts::FRAC_PI_2 {
        angle += std::f64::consts::PI;
    }
    crate::conic::Ellipse {
        centre: CONIC_CENTRE.into(),
        semi_axes: [eig.eigenvalues[major].sqrt(), eig.eigenvalues[minor].sqrt()],
        angle,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::fit_scatter;
    use crate::pose;

    #[test]
    fn the_bench_scene_images_are_exact_and_the_warm_start_is_close() {
        for (_, object) in pose_objects() {
            let case = pose_scene(&object);
            assert_eq!(pose::reprojection_rms(&case.truth, &object, &case.image), 0.0);
            let d = case.previous.distance_to(&case.truth);
            assert!(d > 1e-3 && d < 1e-2, "warm start {d}");
        }
    }

    #[test]
    fn noisy_samples_carry_the_stated_noise() {
        let object = square();
        let cases = pose_samples(&object, 500, POSE_NOISE, POSE_SEEDS[0]);
        let (mut ss, mut n) = (0.0, 0);
        for c in &cases {
            assert!(c.truth.translation.z >= 0.7);
            for (s, m) in object.iter().zip(&c.image) {
                ss += (*m - c.truth.project(s)).norm_squared();
                n += 2;
            }
        }
        let rms = (ss / n as f64).sqrt();
        assert!((rms / POSE_NOISE - 1.0).abs() < 0.05, "image noise RMS {rms:e}");
        // Deterministic: the same seed gives the same inputs.
        assert_eq!(cases[3], pose_samples(&object, 4, POSE_NOISE, POSE_SEEDS[0])[3]);
    }

    #[test]
    fn conic_points_lie_on_the_stated_ellipse() {
        let p = conic_points(CONIC_POINTS);
        let truth = conic_truth();
        let fit = fit_scatter(&p).unwrap().original().ellipse().unwrap();
        for k in 0..2 {
            assert!(
                (fit.centre.vector()[k] - truth.centre.vector()[k]).abs() < 1e-6,
                "{fit:?} vs {truth:?}"
            );
            assert!(
                (fit.semi_axes[k] - truth.semi_axes[k]).abs() < 1e-5,
                "{fit:?} vs {truth:?}"
            );
        }
        assert!((fit.angle - truth.angle).abs() < 1e-3);
        // Noise-free points satisfy the truth exactly.
        let a = Matrix2::new(CONIC_A[0][0], CONIC_A[0][1], CONIC_A[1][0], CONIC_A[1][1]);
        let q = (a * a.transpose()).try_inverse().unwrap();
        for k in 0..100 {
            let t = k as f64 * 0.0628;
            let d = Vector2::new(a[(0, 0)] * t.cos(), a[(1, 0)] * t.cos() + a[(1, 1)] * t.sin());
            assert!(((d.transpose() * q * d)[0] - 1.0).abs() < 1e-12);
        }
    }
}

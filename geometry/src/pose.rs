//! Pose of the mobile frame B in the lighthouse frame C from the sensors' image points (the seed
//! paper, section 4).
//!
//! The lighthouse is a pinhole camera with identity intrinsics: a sensor at `s_C = R s_B + T`
//! images at `(tan θ, tan φ) = (x/z, y/z)`. A closed-form start ([`ippe`] for coplanar sensors,
//! [`p3p`] otherwise) is refined by Levenberg–Marquardt on SO(3) ([`lm`]). [`triplets`] holds the
//! paper's per-triplet poses and their trimmed mean (section 7).
//!
//! Every solver takes the sensors as [`Point<B>`]s and their images as [`ImagePoint`]s and gives
//! a [`BToC`] (`crate::frames`): which way the pose maps is in its type.

pub mod homography;
pub mod ippe;
pub mod lm;
pub mod p3p;
mod spd;
pub mod triplets;

use crate::frames::{Point, B};
use crate::image::ImagePoint;
use nalgebra::{Matrix3, Vector3};

pub use crate::frames::{BToC, Pose};
pub use lm::{refine, LmOptions};

/// A solved pose and how well it explains the image points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSolution {
    pub pose: BToC,
    /// RMS of the image-point residual vectors (tangent units, ≈ radians near the axis).
    pub rms: f64,
    /// LM iterations used.
    pub iterations: usize,
}

/// Why no pose could be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("{0} sensors; at least 3 are needed for a pose")]
    TooFewPoints(usize),
    #[error("{0} sensor positions but {1} image points")]
    LengthMismatch(usize, usize),
    #[error("a sensor position or image point is not finite")]
    NotFinite,
    #[error("the sensors are degenerate (coincident or collinear)")]
    Degenerate,
    #[error("no pose puts the sensors in front of the lighthouse")]
    NoSolution,
    #[error("three sensors give up to four poses; a reference pose is needed to choose one")]
    Ambiguous,
}

/// Thickness (smallest over largest RMS extent) below which the sensors count as coplanar and
/// the planar start is used. Calibrated positions of a flat frame scatter by well under 1 %.
pub const PLANAR_THICKNESS: f64 = 0.02;

/// Both IPPE starts (or the two best P3P starts) are refined when the worse one's image error is
/// within this factor of the better one's (before refinement).
pub const AMBIGUITY_RATIO: f64 = 100.0;

pub(crate) fn check_inputs(object: &[Point<B>], image: &[ImagePoint]) -> Result<(), PoseError> {
    if object.len() != image.len() {
        return Err(PoseError::LengthMismatch(object.len(), image.len()));
    }
    if object.len() < 3 {
        return Err(PoseError::TooFewPoints(object.len()));
    }
    // `x · 0` is ±0 for every finite `x` and NaN otherwise, so one comparison checks every
    // coordinate, with no branch per sensor (this runs once per sample).
    let mut probe = 0.0;
    for s in object {
        probe += s.coords.x * 0.0 + s.coords.y * 0.0 + s.coords.z * 0.0;
    }
    for m in image {
        probe += m.x * 0.0 + m.y * 0.0;
    }
    if probe != 0.0 {
        return Err(PoseError::NotFinite);
    }
    Ok(())
}

/// Centroid and principal axes (columns, by decreasing extent, right-handed) of the sensors,
/// with the RMS extent along each.
pub(crate) fn principal_frame(object: &[Point<B>]) -> (Vector3<f64>, Matrix3<f64>, Vector3<f64>) {
    let n = object.len() as f64;
    let mut c = Vector3::zeros();
    for s in object {
        c += s.coords;
    }
    c /= n;
    let mut cov = Matrix3::zeros();
    for s in object {
        let d = s.coords - c;
        cov += d * d.transpose();
    }
    cov /= n;
    let eig = cov.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut e = Matrix3::zeros();
    let mut ext = Vector3::zeros();
    for (k, &i) in order.iter().enumerate() {
        e.set_column(k, &eig.eigenvectors.column(i));
        ext[k] = eig.eigenvalues[i].max(0.0).sqrt();
    }
    if e.determinant() < 0.0 {
        let c2 = -e.column(2);
        e.set_column(2, &c2);
    }
    (c, e, ext)
}

/// All-sensor pose from scratch: a closed-form start refined by LM. Coplanar sensors (four or
/// more) start from both IPPE solutions and keep the one with the smaller reprojection error;
/// otherwise P3P on a well-spread triplet, candidates ranked by the reprojection error of all
/// sensors. Exactly three sensors are ambiguous: use [`solve_near`].
pub fn solve(object: &[Point<B>], image: &[ImagePoint]) -> Result<PoseSolution, PoseError> {
    check_inputs(object, image)?;
    if object.len() == 3 {
        return Err(PoseError::Ambiguous);
    }
    let frame = principal_frame(object);
    let ext = frame.2;
    if ext[1] <= 1e-9 * ext[0].max(1e-300) {
        return Err(PoseError::Degenerate);
    }
    // At most two starts, kept on the stack (no allocation per sample on the planar path).
    let mut starts = [Pose::identity(); 2];
    let count = if ext[2] <= PLANAR_THICKNESS * ext[0] {
        let c = ippe::candidates_in(object, image, &frame)?;
        let costs = [lm::cost(&c[0], object, image), lm::cost(&c[1], object, image)];
        let (best, other) = if costs[0] <= costs[1] { (0, 1) } else { (1, 0) };
        starts = [c[best], c[other]];
        // The flipped solution is only a contender when it explains the images about as well;
        // refining a clearly worse start costs a dozen iterations for nothing.
        if costs[other] <= AMBIGUITY_RATIO * costs[best] + 1e-24 * object.len() as f64 {
            2
        } else {
            1
        }
    } else {
        let tri = p3p::spread_triplet(object);
        let o = [object[tri[0]], object[tri[1]], object[tri[2]]];
        let m = [image[tri[0]], image[tri[1]], image[tri[2]]];
        let mut c: Vec<(f64, BToC)> = p3p::solve(&o, &m)
            .into_iter()
            .map(|p| (lm::cost(&p, object, image), p))
            .collect();
        c.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (slot, (_, p)) in starts.iter_mut().zip(&c) {
            *slot = *p;
        }
        // The same rule as for the planar flip: the triplet's other exact poses misplace the
        // remaining sensors, and refining one that explains them far worse (most of a cold
        // solve's time with 8 sensors) cannot win.
        match c.len() {
            0 => 0,
            1 => 1,
            _ if c[1].0 <= AMBIGUITY_RATIO * c[0].0 + 1e-24 * object.len() as f64 => 2,
            _ => 1,
        }
    };
    best_refined(object, image, &starts[..count], &LmOptions::default())
}

/// All-sensor pose by LM from `start` alone (warm start from the previous sample).
pub fn solve_from(
    object: &[Point<B>],
    image: &[ImagePoint],
    start: &BToC,
) -> Result<PoseSolution, PoseError> {
    check_inputs(object, image)?;
    Ok(refine(object, image, start, &LmOptions::default()))
}

/// The pose nearest to `reference` among the closed-form solutions (P3P for three sensors, the
/// [`solve`] candidates otherwise), refined by LM. This is how a triplet, whose up to four
/// exact poses cannot be told apart by their images, is resolved.
///
/// For three sensors the solution is first sought by Newton from the reference
/// ([`p3p::nearest_from`], which proves it is the nearest), and by the closed form
/// ([`p3p::solve_nearest`]) only when that proof fails: the same solution either way, to
/// rounding.
pub fn solve_near(
    object: &[Point<B>],
    image: &[ImagePoint],
    reference: &BToC,
) -> Result<PoseSolution, PoseError> {
    check_inputs(object, image)?;
    if object.len() > 3 {
        return solve(object, image);
    }
    let o = [object[0], object[1], object[2]];
    let m = [image[0], image[1], image[2]];
    let best = p3p::nearest_from(&o, &m, reference)
        .or_else(|| p3p::solve_nearest(&o, &m, reference))
        .ok_or(PoseError::NoSolution)?;
    Ok(refine(object, image, &best, &LmOptions::default()))
}

/// The triplet's pose nearest to `reference`, as [`solve_near`] gives it but without its LM
/// polish when [`p3p::nearest_from`] succeeds: that pose images the three sensors exactly to
/// rounding already (its side equations hold to ~1e-16), and LM on a square system whose
/// residual is zero only costs a pass with the Jacobian, a 6×6 solve and a pass without. With
/// the closed-form fallback the polish is kept, as before. `None` where [`solve_near`] gives no
/// pose with a finite residual.
pub(crate) fn triplet_near(o: &[Point<B>; 3], m: &[ImagePoint; 3], reference: &BToC) -> Option<BToC> {
    if let Some(p) = p3p::nearest_from(o, m, reference) {
        return Some(p);
    }
    let best = p3p::solve_nearest(o, m, reference)?;
    let sol = refine(o, m, &best, &LmOptions::default());
    sol.rms.is_finite().then_some(sol.pose)
}

fn best_refined(
    object: &[Point<B>],
    image: &[ImagePoint],
    starts: &[BToC],
    opts: &LmOptions,
) -> Result<PoseSolution, PoseError> {
    // A plain loop (the first of equal minima wins, as `min_by` would have it): the iterator
    // chain was compiled into out-of-line adaptor calls that cost the cold solve ~1 %.
    let mut best: Option<PoseSolution> = None;
    for p in starts {
        let s = refine(object, image, p, opts);
        if s.rms.is_finite() && best.is_none_or(|b| s.rms.total_cmp(&b.rms).is_lt()) {
            best = Some(s);
        }
    }
    best.ok_or(PoseError::NoSolution)
}

/// RMS image-point residual of `pose` (infinite if a sensor is not in front of the lighthouse).
pub fn reprojection_rms(pose: &BToC, object: &[Point<B>], image: &[ImagePoint]) -> f64 {
    (lm::cost(pose, object, image) / object.len().max(1) as f64).sqrt()
}

#[cfg(test)]
pub(crate) mod testdata {
    use super::*;
    use crate::so3;

    /// The bench's layouts and generator, so tests and benches share one definition.
    pub use crate::bench_inputs::{cube as cube_frame, random_pose, square as square_frame, Lcg};

    pub fn images(pose: &BToC, object: &[Point<B>]) -> Vec<ImagePoint> {
        object.iter().map(|s| pose.project(s)).collect()
    }

    pub fn pose_error(a: &BToC, b: &BToC) -> f64 {
        so3::angle_between(a.matrix(), b.matrix()) + (a.translation - b.translation).norm()
    }

    /// `pose` turned by `exp([w]×)` on the left and shifted by `t`.
    pub fn nudged(pose: &BToC, w: Vector3<f64>, t: Vector3<f64>) -> BToC {
        Pose::from_matrix_unchecked(so3::exp(&w) * pose.matrix(), pose.translation + t)
    }
}

#[cfg(test)]
mod tests {
    use super::testdata::*;
    use super::*;

    #[test]
    fn coplanar_poses_from_exact_images_to_1e_12() {
        let mut rng = Lcg(7);
        let object = square_frame();
        for _ in 0..200 {
            let truth = random_pose(&mut rng);
            let image = images(&truth, &object);
            let sol = solve(&object, &image).unwrap();
            assert!(
                pose_error(&sol.pose, &truth) < 1e-12,
                "{:?} vs {truth:?}",
                sol.pose
            );
            assert!(sol.rms < 1e-13);
        }
    }

    /// Calibrated positions of a flat frame are not exactly coplanar: the planar start is still
    /// used (on the projected points) and LM finishes on the true 3-D positions.
    #[test]
    fn nearly_coplanar_poses_from_exact_images_to_1e_12() {
        let mut rng = Lcg(13);
        let mut object = square_frame();
        for (k, s) in object.iter_mut().enumerate() {
            s.coords.z += [0.0008, -0.0005, 0.0011, -0.0009][k];
        }
        for _ in 0..100 {
            let truth = random_pose(&mut rng);
            let image = images(&truth, &object);
            let sol = solve(&object, &image).unwrap();
            assert!(
                pose_error(&sol.pose, &truth) < 1e-12,
                "{:?} vs {truth:?}",
                sol.pose
            );
        }
    }

    #[test]
    fn non_coplanar_poses_from_exact_images_to_1e_12() {
        let mut rng = Lcg(11);
        let object = cube_frame();
        for _ in 0..200 {
            let truth = random_pose(&mut rng);
            let image = images(&truth, &object);
            let sol = solve(&object, &image).unwrap();
            assert!(
                pose_error(&sol.pose, &truth) < 1e-12,
                "{:?} vs {truth:?}",
                sol.pose
            );
        }
    }

    /// With 10 µrad of image noise the cold solve must find the least-squares pose next to the
    /// truth (not the flipped one): the same pose LM reaches when started at the truth.
    #[test]
    fn noisy_images_give_the_least_squares_pose_near_the_truth() {
        let mut rng = Lcg(19);
        // Coplanar (IPPE start) and non-coplanar (P3P start) sensors.
        for object in (0..400).map(|k| if k < 200 { square_frame() } else { cube_frame() }) {
            let truth = random_pose(&mut rng);
            let image: Vec<_> = images(&truth, &object)
                .into_iter()
                .map(|m| m + nalgebra::Vector2::new(rng.range(-1.7e-5, 1.7e-5), rng.range(-1.7e-5, 1.7e-5)))
                .collect();
            let sol = solve(&object, &image).unwrap();
            let reference = refine(&object, &image, &truth, &LmOptions::default());
            assert!(
                pose_error(&sol.pose, &reference.pose) < 1e-9,
                "{}",
                pose_error(&sol.pose, &reference.pose)
            );
            assert!(sol.rms <= reference.rms * (1.0 + 1e-9));
        }
    }

    #[test]
    fn warm_start_converges_from_the_previous_sample() {
        let mut rng = Lcg(5);
        let object = square_frame();
        let truth = random_pose(&mut rng);
        let image = images(&truth, &object);
        let previous = nudged(
            &truth,
            Vector3::new(0.01, -0.02, 0.015),
            Vector3::new(0.005, -0.003, 0.01),
        );
        let sol = solve_from(&object, &image, &previous).unwrap();
        assert!(pose_error(&sol.pose, &truth) < 1e-12);
        assert!(sol.iterations <= 6, "{}", sol.iterations);
    }

    #[test]
    fn triplet_resolved_by_reference_pose() {
        let mut rng = Lcg(3);
        let object = square_frame();
        for _ in 0..50 {
            let truth = random_pose(&mut rng);
            let image = images(&truth, &object);
            let near = Pose::from_matrix_unchecked(
                crate::so3::exp(&Vector3::new(0.02, 0.01, -0.01)) * truth.matrix(),
                truth.translation * 1.01,
            );
            let sol = solve_near(&object[..3], &image[..3], &near).unwrap();
            assert!(pose_error(&sol.pose, &truth) < 1e-11);
        }
        assert_eq!(
            solve(&object[..3], &images(&Pose::identity(), &object[..3])),
            Err(PoseError::Ambiguous)
        );
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let object = square_frame();
        let image = vec![ImagePoint::new(0.0, 0.0); 4];
        assert_eq!(solve(&object[..2], &image[..2]), Err(PoseError::TooFewPoints(2)));
        assert_eq!(solve(&object, &image[..3]), Err(PoseError::LengthMismatch(4, 3)));
        let mut bad = image.clone();
        bad[1].x = f64::NAN;
        assert_eq!(solve(&object, &bad), Err(PoseError::NotFinite));
        let line: Vec<_> = (0..4).map(|i| Point::new(i as f64 * 0.1, 0.0, 0.0)).collect();
        assert_eq!(solve(&line, &image), Err(PoseError::Degenerate));
        // All image points equal: whatever comes out must not be a panic.
        let _ = solve(&object, &image);
    }
}

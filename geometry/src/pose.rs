//! Pose of the mobile frame B in the lighthouse frame C from the sensors' image points (the seed
//! paper, section 4).
//!
//! The lighthouse is a pinhole camera with identity intrinsics: a sensor at `s_C = R s_B + T`
//! images at `(tan θ, tan φ) = (x/z, y/z)`. A closed-form start ([`ippe`] for coplanar sensors,
//! [`p3p`] otherwise) is refined by Levenberg–Marquardt on SO(3) ([`lm`]). [`triplets`] holds the
//! paper's per-triplet poses and their trimmed mean (section 7).

pub mod homography;
pub mod ippe;
pub mod lm;
pub mod p3p;
mod spd;
pub mod triplets;

use nalgebra::{Matrix3, Vector2, Vector3};

pub use lm::{refine, LmOptions};

/// A rigid transform from frame B to frame C: `s_C = rotation · s_B + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation taking B-coordinates to C-coordinates (always a proper rotation).
    pub rotation: Matrix3<f64>,
    /// The origin of frame B in frame C.
    pub translation: Vector3<f64>,
}

impl Pose {
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Pose {
            rotation,
            translation,
        }
    }

    pub fn identity() -> Self {
        Pose {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// A point of frame B expressed in frame C.
    pub fn transform(&self, s: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * s + self.translation
    }

    /// The image point `(x/z, y/z)` of a point of frame B.
    pub fn project(&self, s: &Vector3<f64>) -> Vector2<f64> {
        let p = self.transform(s);
        Vector2::new(p.x / p.z, p.y / p.z)
    }

    /// A combined distance for choosing between candidate poses: rotation angle (rad) plus
    /// translation difference relative to the distance from the lighthouse.
    pub fn distance_to(&self, other: &Pose) -> f64 {
        let scale = self.translation.norm().max(other.translation.norm()).max(1e-12);
        crate::so3::angle_between(&self.rotation, &other.rotation)
            + (self.translation - other.translation).norm() / scale
    }
}

/// A solved pose and how well it explains the image points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSolution {
    pub pose: Pose,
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

pub(crate) fn check_inputs(object: &[Vector3<f64>], image: &[Vector2<f64>]) -> Result<(), PoseError> {
    if object.len() != image.len() {
        return Err(PoseError::LengthMismatch(object.len(), image.len()));
    }
    if object.len() < 3 {
        return Err(PoseError::TooFewPoints(object.len()));
    }
    if object.iter().any(|s| !s.iter().all(|x| x.is_finite()))
        || image.iter().any(|m| !m.iter().all(|x| x.is_finite()))
    {
        return Err(PoseError::NotFinite);
    }
    Ok(())
}

/// Centroid and principal axes (columns, by decreasing extent, right-handed) of the sensors,
/// with the RMS extent along each.
pub(crate) fn principal_frame(object: &[Vector3<f64>]) -> (Vector3<f64>, Matrix3<f64>, Vector3<f64>) {
    let n = object.len() as f64;
    let c = object.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for s in object {
        let d = s - c;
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
pub fn solve(object: &[Vector3<f64>], image: &[Vector2<f64>]) -> Result<PoseSolution, PoseError> {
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
        let mut c: Vec<(f64, Pose)> = p3p::solve(&o, &m)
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
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    start: &Pose,
) -> Result<PoseSolution, PoseError> {
    check_inputs(object, image)?;
    Ok(refine(object, image, start, &LmOptions::default()))
}

/// The pose nearest to `reference` among the closed-form solutions (P3P for three sensors, the
/// [`solve`] candidates otherwise), refined by LM. This is how a triplet, whose up to four
/// exact poses cannot be told apart by their images, is resolved.
pub fn solve_near(
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    reference: &Pose,
) -> Result<PoseSolution, PoseError> {
    check_inputs(object, image)?;
    if object.len() > 3 {
        return solve(object, image);
    }
    let o = [object[0], object[1], object[2]];
    let m = [image[0], image[1], image[2]];
    let cands = p3p::solve(&o, &m);
    let best = cands
        .iter()
        .min_by(|a, b| a.distance_to(reference).total_cmp(&b.distance_to(reference)))
        .ok_or(PoseError::NoSolution)?;
    Ok(refine(object, image, best, &LmOptions::default()))
}

fn best_refined(
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    starts: &[Pose],
    opts: &LmOptions,
) -> Result<PoseSolution, PoseError> {
    starts
        .iter()
        .map(|p| refine(object, image, p, opts))
        .filter(|s| s.rms.is_finite())
        .min_by(|a, b| a.rms.total_cmp(&b.rms))
        .ok_or(PoseError::NoSolution)
}

/// RMS image-point residual of `pose` (infinite if a sensor is not in front of the lighthouse).
pub fn reprojection_rms(pose: &Pose, object: &[Vector3<f64>], image: &[Vector2<f64>]) -> f64 {
    (lm::cost(pose, object, image) / object.len().max(1) as f64).sqrt()
}

#[cfg(test)]
pub(crate) mod testdata {
    use super::*;
    use crate::so3;

    /// The bench's layouts and generator, so tests and benches share one definition.
    pub use crate::bench_inputs::{cube as cube_frame, random_pose, square as square_frame, Lcg};

    pub fn images(pose: &Pose, object: &[Vector3<f64>]) -> Vec<Vector2<f64>> {
        object.iter().map(|s| pose.project(s)).collect()
    }

    pub fn pose_error(a: &Pose, b: &Pose) -> f64 {
        so3::angle_between(&a.rotation, &b.rotation) + (a.translation - b.translation).norm()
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
            s.z += [0.0008, -0.0005, 0.0011, -0.0009][k];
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
                .map(|m| m + Vector2::new(rng.range(-1.7e-5, 1.7e-5), rng.range(-1.7e-5, 1.7e-5)))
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
        let previous = Pose::new(
            crate::so3::exp(&Vector3::new(0.01, -0.02, 0.015)) * truth.rotation,
            truth.translation + Vector3::new(0.005, -0.003, 0.01),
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
            let near = Pose::new(
                crate::so3::exp(&Vector3::new(0.02, 0.01, -0.01)) * truth.rotation,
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
        let image = vec![Vector2::new(0.0, 0.0); 4];
        assert_eq!(solve(&object[..2], &image[..2]), Err(PoseError::TooFewPoints(2)));
        assert_eq!(solve(&object, &image[..3]), Err(PoseError::LengthMismatch(4, 3)));
        let mut bad = image.clone();
        bad[1].x = f64::NAN;
        assert_eq!(solve(&object, &bad), Err(PoseError::NotFinite));
        let line: Vec<_> = (0..4).map(|i| Vector3::new(i as f64 * 0.1, 0.0, 0.0)).collect();
        assert_eq!(solve(&line, &image), Err(PoseError::Degenerate));
        // All image points equal: whatever comes out must not be a panic.
        let _ = solve(&object, &image);
    }
}

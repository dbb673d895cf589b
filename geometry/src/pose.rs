//! Pose of the mobile frame B in the lighthouse frame C from the sensors' image points (the seed
//! paper, section 4).
//!
//! The lighthouse is a pinhole camera with identity intrinsics: a sensor at `s_C = R s_B + T`
//! images at `(tan θ, tan φ) = (x/z, y/z)`. A closed-form start ([`ippe`] for coplanar sensors,
//! [`p3p`] otherwise) is refined by Levenberg–Marquardt on SO(3) ([`lm`]). [`triplets`] holds the
//! paper's per-triplet poses and their trimmed mean (section 7); [`sequence`] poses a run's samples in
//! time order, each started from the two before it.
//!
//! Every solver takes the sensors as [`Point<B>`]s and their images as [`ImagePoint`]s and gives
//! a [`BToC`] (`crate::frames`): which way the pose maps is in its type.

pub mod homography;
pub mod ippe;
pub mod lm;
pub mod p3p;
pub mod sequence;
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

/// The larger of `a` and `b`, `b` when either is NaN: one `maxsd`, where `f64::max` (NaN
/// ignored) takes five instructions; [`p3p::Triangle::nearest`] takes some sixty
/// maxima per triplet. With a constant `b` it is `a.max(b)` exactly; elsewhere each use feeds a
/// comparison that a NaN fails (refusing a certificate) or follows a test that the values are
/// finite.
#[inline(always)]
pub(crate) fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// The smaller of `a` and `b`, `b` when either is NaN (as [`fmax`]).
#[inline(always)]
pub(crate) fn fmin(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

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
    solve_in(object, image, &principal_frame(object))
}

/// Whether a start (or solution) of cost `other` is a contender next to one of cost `best`: the
/// rule by which [`solve`] refines a second start, and by which [`SensorSet::solve_warm`]
/// leaves a warm pose whose flip is a contender to it.
fn contender(other: f64, best: f64, sensors: usize) -> bool {
    other <= AMBIGUITY_RATIO * best + 1e-24 * sensors as f64
}

/// [`solve`] after its input checks, with the sensors' principal frame known.
fn solve_in(
    object: &[Point<B>],
    image: &[ImagePoint],
    frame: &(Vector3<f64>, Matrix3<f64>, Vector3<f64>),
) -> Result<PoseSolution, PoseError> {
    let ext = frame.2;
    if ext[1] <= 1e-9 * ext[0].max(1e-300) {
        return Err(PoseError::Degenerate);
    }
    // At most two starts, kept on the stack (no allocation per sample on the planar path).
    let mut starts = [Pose::identity(); 2];
    let count = if ext[2] <= PLANAR_THICKNESS * ext[0] {
        let c = ippe::candidates_in(object, image, frame)?;
        let costs = [lm::cost(&c[0], object, image), lm::cost(&c[1], object, image)];
        let (best, other) = if costs[0] <= costs[1] { (0, 1) } else { (1, 0) };
        starts = [c[best], c[other]];
        // The flipped solution is only a contender when it explains the images about as well;
        // refining a clearly worse start costs a dozen iterations for nothing.
        if contender(costs[other], costs[best], object.len()) {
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
            _ if contender(c[1].0, c[0].0, object.len()) => 2,
            _ => 1,
        }
    };
    best_refined(object, image, &starts[..count], &LmOptions::default())
}

/// Largest [`BToC::distance_to`] by which a warm-started LM may move from its start and still
/// be taken ([`SensorSet::solve_warm`]): ~3° plus 5 % of the distance. The paper scene's poses
/// move at most 0.015 from one sample to the next, and a start predicted from the two before is
/// far nearer; a longer way means the frame jumped, and a pose found that far from the start
/// may sit in another basin of the cost than the one the cold solve's start would reach.
pub const WARM_REACH: f64 = 0.05;

/// One set of sensors (frame B) and what the pose solve derives from it alone: its principal
/// frame (centroid, axes, extents), which decides between the planar and the general start and
/// gives the plane's normal. A swivel run solves thousands of samples of the same set; the
/// eigen-decomposition behind the frame was a seventh of a cold solve.
#[derive(Debug, Clone)]
pub struct SensorSet {
    object: Vec<Point<B>>,
    /// `None` when a position is not finite (every solve then fails its input check).
    frame: Option<(Vector3<f64>, Matrix3<f64>, Vector3<f64>)>,
}

impl SensorSet {
    pub fn new(object: &[Point<B>]) -> SensorSet {
        let finite = object.iter().all(|s| s.is_finite());
        SensorSet {
            object: object.to_vec(),
            frame: (finite && !object.is_empty()).then(|| principal_frame(object)),
        }
    }

    /// The sensors, in the order the image points must come in.
    pub fn object(&self) -> &[Point<B>] {
        &self.object
    }

    /// Whether the sensors lie in a plane ([`PLANAR_THICKNESS`]): the planar start, and the flip
    /// ambiguity that [`SensorSet::solve_warm`] checks.
    pub fn is_planar(&self) -> bool {
        self.frame
            .is_some_and(|(_, _, ext)| ext[2] <= PLANAR_THICKNESS * ext[0])
    }

    /// [`solve`] of these sensors, bit for bit.
    pub fn solve(&self, image: &[ImagePoint]) -> Result<PoseSolution, PoseError> {
        let object = &self.object[..];
        check_inputs(object, image)?;
        if object.len() == 3 {
            return Err(PoseError::Ambiguous);
        }
        solve_in(object, image, self.frame.as_ref().ok_or(PoseError::NotFinite)?)
    }

    /// The pose by LM from `start` alone (a prediction from the previous samples), or `None`
    /// when it cannot be taken for the pose [`SensorSet::solve`] finds: the caller then solves
    /// from scratch.
    ///
    /// Why: a cold solve spends about half its time on the closed-form start (homography, IPPE,
    /// both candidates' costs); from a good prediction LM needs no more iterations than from
    /// IPPE. Both runs of LM end at the same least-squares minimum, each within its stopping
    /// tolerance: not the same bits (on the paper scene the swivel points differ by up to
    /// 1.1e-9 m, as much as two runs of LM iterated until the cost stops falling, from the two,
    /// differ from each other: the cost is flat to rounding over that much in the frame's
    /// weakest direction).
    ///
    /// What could make them different minima is refused:
    ///
    /// * sensors not in a plane: the general start picks among P3P candidates by the cost of all
    ///   sensors, and nothing as cheap tells which one it would have taken (left to the cold
    ///   solve);
    /// * LM not converged (infinite residual, iteration limit), or moved farther than
    ///   [`WARM_REACH`] from the start (a jump: another basin may be nearer);
    /// * the flip: a planar pose has a mirror image that images the plane the same to first
    ///   order (IPPE's second solution). The cold solve refines that one too when its cost is
    ///   within [`AMBIGUITY_RATIO`] of the better start's; here the mirror image of the warm
    ///   pose is costed by the same rule, and a contender leaves the choice to the cold solve.
    ///   On the paper scene that sends 1.9 % of samples to the cold solve. The rule is not the
    ///   cold solve's own (that one compares two unrefined starts): of the paper scene's warm
    ///   poses taken, 0.6 % are of samples where the cold solve refines both starts, and in
    ///   none of them does the other branch's refined pose beat the warm one.
    pub fn solve_warm(&self, image: &[ImagePoint], start: &BToC) -> Option<PoseSolution> {
        let object = &self.object[..];
        check_inputs(object, image).ok()?;
        if object.len() < 4 || !self.is_planar() {
            return None;
        }
        let opts = LmOptions::default();
        let sol = refine(object, image, start, &opts);
        if !sol.rms.is_finite() || sol.iterations >= opts.max_iterations {
            return None;
        }
        // `distance_to` with the angle from the chord, ‖R − R'‖_F = 2√2 sin(θ/2) ≈ √2 θ (within
        // 1e-4 of θ at the reach), not the logarithm of SO(3): that was 8 % of a warm solve.
        let turn = (sol.pose.matrix() - start.matrix()).norm() / std::f64::consts::SQRT_2;
        let scale = fmax(fmax(sol.pose.translation.norm(), start.translation.norm()), 1e-12);
        if turn + (sol.pose.translation - start.translation).norm() / scale > WARM_REACH {
            return None;
        }
        let (c, e, _) = self.frame?;
        let mirror = flipped(&sol.pose, &c, &e.column(2).into_owned(), object, image)?;
        let n = object.len();
        let cost = sol.rms * sol.rms * n as f64;
        (!contender(lm::cost(&mirror, object, image), cost, n)).then_some(sol)
    }
}

/// The planar pose's mirror image: the pose imaging the sensors' plane (centroid `c`, unit
/// normal `normal`, both in B) as `pose` does to first order, IPPE's second solution. Seen along
/// the ray `v` to the centroid, the two solutions differ by the sign of the plane axes'
/// components along `v`, so `R' = (I − 2vvᵀ) R (I − 2nnᵀ)`; the translation is then the
/// least-squares one for `R'`, as IPPE makes its candidates' (keeping the centroid in place
/// instead left the mirror image twice as costly as IPPE's candidate).
fn flipped(
    pose: &BToC,
    c: &Vector3<f64>,
    normal: &Vector3<f64>,
    object: &[Point<B>],
    image: &[ImagePoint],
) -> Option<BToC> {
    let r = pose.matrix();
    let v = (r * c + pose.translation).normalize();
    // (I − 2vvᵀ) R (I − 2nnᵀ) as two rank-one updates, `M = R − 2v(Rᵀv)ᵀ` then
    // `M − 2(Mn)nᵀ`: half the products of the two 3×3 matrix products (this runs once per
    // warm-started sample).
    let m = r - (2.0 * v) * (r.transpose() * v).transpose();
    let rf = m - (2.0 * (m * normal)) * normal.transpose();
    // Two reflections: a rotation to rounding.
    Some(BToC::from_matrix_unchecked(
        rf,
        ippe::translation_for(&rf, object, image)?,
    ))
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
    p3p::nearest_from(o, m, reference).or_else(|| closed_form_near(o, m, reference))
}

/// The closed form's solution nearest to `reference`, polished by LM: [`triplet_near`] where
/// Newton gives no certified pose.
pub(crate) fn closed_form_near(o: &[Point<B>; 3], m: &[ImagePoint; 3], reference: &BToC) -> Option<BToC> {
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

    /// [`images`] with each coordinate off by up to `noise` (1.7e-5: 10 µrad RMS).
    pub fn noisy_images(pose: &BToC, object: &[Point<B>], noise: f64, rng: &mut Lcg) -> Vec<ImagePoint> {
        object
            .iter()
            .map(|s| {
                pose.project(s) + nalgebra::Vector2::new(rng.range(-noise, noise), rng.range(-noise, noise))
            })
            .collect()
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
            let image = noisy_images(&truth, &object, 1.7e-5, &mut rng);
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

    /// A kept sensor set solves as `solve` does, bit for bit, exact and noisy, planar and not.
    #[test]
    fn a_sensor_set_solves_as_solve_does() {
        let mut rng = Lcg(29);
        for (k, object) in [square_frame(), cube_frame()].into_iter().enumerate() {
            let set = SensorSet::new(&object);
            assert_eq!(set.is_planar(), k == 0);
            for i in 0..100 {
                let truth = random_pose(&mut rng);
                let noise = if i % 2 == 0 { 0.0 } else { 1.7e-5 };
                let image = noisy_images(&truth, &object, noise, &mut rng);
                assert_eq!(set.solve(&image), solve(&object, &image));
            }
        }
        let mut bad = square_frame();
        bad[2].coords.y = f64::NAN;
        let image = images(&random_pose(&mut Lcg(1)), &square_frame());
        assert_eq!(SensorSet::new(&bad).solve(&image), Err(PoseError::NotFinite));
    }

    /// From a start near the truth the warm solve gives the cold solve's least-squares pose;
    /// from the mirror-image branch (IPPE's other candidate), from a start too far away, for
    /// sensors not in a plane, and where the view makes the mirror image a contender (the plane
    /// far away and nearly face-on), it refuses.
    #[test]
    fn a_warm_start_is_taken_only_where_the_cold_solve_would_agree() {
        let mut rng = Lcg(37);
        let object = square_frame();
        let set = SensorSet::new(&object);
        let (mut taken, mut mirrored) = (0, 0);
        for _ in 0..200 {
            let truth = random_pose(&mut rng);
            let image = noisy_images(&truth, &object, 1.7e-5, &mut rng);
            let cold = solve(&object, &image).unwrap();
            let near = nudged(
                &truth,
                Vector3::new(0.01, -0.005, 0.008),
                Vector3::new(0.004, 0.002, -0.003),
            );
            if let Some(warm) = set.solve_warm(&image, &near) {
                taken += 1;
                assert!(pose_error(&warm.pose, &cold.pose) < 1e-8);
            }
            let far = nudged(&truth, Vector3::new(0.1, 0.0, 0.0), Vector3::zeros());
            assert!(set.solve_warm(&image, &far).is_none());
            // The candidate farther from the truth is the mirror image.
            let c = ippe::candidates(&object, &image).unwrap();
            let mirror = if pose_error(&c[0], &truth) > pose_error(&c[1], &truth) {
                c[0]
            } else {
                c[1]
            };
            if pose_error(&mirror, &truth) > 0.05 {
                mirrored += 1;
                assert!(set.solve_warm(&image, &mirror).is_none());
            }
        }
        assert!(taken >= 190 && mirrored > 100, "{taken} {mirrored}");
        // Face-on, 8 m away, with the same noise: the mirror image explains the images about as
        // well.
        let truth = Pose::from_matrix_unchecked(
            crate::so3::exp(&Vector3::new(0.0, 0.02, 0.0)),
            Vector3::new(-0.15, -0.15, 8.0),
        );
        let image = noisy_images(&truth, &object, 1.7e-5, &mut rng);
        assert!(set.solve_warm(&image, &truth).is_none());
        let cube = cube_frame();
        let truth = random_pose(&mut rng);
        assert!(SensorSet::new(&cube)
            .solve_warm(&images(&truth, &cube), &truth)
            .is_none());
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

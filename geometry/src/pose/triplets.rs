//! The seed paper's triplet estimate (section 7): a pose from every triplet of sensors, a point
//! of frame B (the swivel point) mapped by each, and the mean of those points after dropping the
//! worst 25 % (the ones farthest from the plain mean).

use super::p3p::Triangle;
use super::{closed_form_near, triplet_near, BToC, PoseError};
use crate::frames::{Point, B, C};
use crate::image::ImagePoint;
use nalgebra::Vector3;

/// Fraction of triplet points dropped by the paper's trimmed mean.
pub const TRIM_FRACTION: f64 = 0.25;

/// All index triplets `i < j < k` of `n` items, in lexicographic order.
pub fn combinations(n: usize) -> Vec<[usize; 3]> {
    let mut v = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                v.push([i, j, k]);
            }
        }
    }
    v
}

/// Mean of `points` after dropping the `floor(fraction · n)` points farthest from their plain
/// mean (one of four for the paper's four triplets). `None` for no points.
pub fn trimmed_mean<F>(points: &[Point<F>], fraction: f64) -> Option<Point<F>> {
    trimmed_mean_with(points, fraction, &mut Vec::new())
}

/// [`trimmed_mean`] sorting in `order` (cleared first), so that a caller running it per sample
/// allocates nothing.
fn trimmed_mean_with<F>(
    points: &[Point<F>],
    fraction: f64,
    order: &mut Vec<(f64, usize)>,
) -> Option<Point<F>> {
    let mean = Point::mean(points)?;
    let n = points.len();
    let drop = ((fraction.clamp(0.0, 1.0) * n as f64).floor() as usize).min(n - 1);
    order.clear();
    order.extend(points.iter().enumerate().map(|(i, p)| (p.distance(&mean), i)));
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let keep = &order[..n - drop];
    let sum: nalgebra::Vector3<f64> = keep.iter().map(|&(_, i)| points[i].coords).sum();
    Some(Point::from_coords(sum / keep.len() as f64))
}

/// One pose per sensor triplet, each chosen nearest to `reference` (normally the all-sensor pose
/// of the same sample). Triplets without a pose are left out.
///
/// Each is found by Newton from the reference when that can be proven to give the nearest
/// solution ([`super::p3p::nearest_from`]), by the closed form and LM otherwise: the poses are
/// those of [`super::solve_near`] to rounding (~1e-15), not bit for bit.
pub fn triplet_poses(
    object: &[Point<B>],
    image: &[ImagePoint],
    reference: &BToC,
) -> Result<Vec<([usize; 3], BToC)>, PoseError> {
    super::check_inputs(object, image)?;
    let mut out = Vec::new();
    for t in combinations(object.len()) {
        let o = [object[t[0]], object[t[1]], object[t[2]]];
        let m = [image[t[0]], image[t[1]], image[t[2]]];
        if let Some(pose) = triplet_near(&o, &m, reference) {
            out.push((t, pose));
        }
    }
    Ok(out)
}

/// The paper's estimate of a frame-B point `point` in frame C: trimmed mean over triplets.
///
/// The same as mapping `point` by every pose of [`triplet_poses`]; a swivel run, which asks
/// this for thousands of samples of the same sensors, keeps a [`TripletSet`] instead.
pub fn triplet_point(
    object: &[Point<B>],
    image: &[ImagePoint],
    reference: &BToC,
    point: &Point<B>,
) -> Result<Point<C>, PoseError> {
    TripletSet::new(object).point(image, reference, point)
}

/// [`triplet_point`] for many samples of one sensor set.
///
/// Why: per triplet the pose's work splits into a part that depends on the three sensors alone
/// (their sides and frame: [`Triangle`]), a part shared by every triplet of a sample (each
/// image point's ray, the rays' cosines, each sensor mapped by the reference: a sensor is in
/// `(n − 1)(n − 2)/2` triplets) and Newton with its certificate. This keeps the first per set
/// and computes the second once per sample, in buffers kept from sample to sample. Each
/// triplet's Newton starts where the last sample's solution was relative to its reference
/// ([`Triangle::nearest_offset`]), so the poses are those of [`triplet_poses`] to rounding
/// (bit for bit on a new set's first sample: the same operations on the same numbers).
#[derive(Debug, Clone)]
pub struct TripletSet {
    object: Vec<Point<B>>,
    /// Per triplet (lexicographic, as [`combinations`]): its indices and its triangle (`None`:
    /// degenerate, left to the closed form as [`triplet_poses`] leaves it).
    triangles: Vec<([usize; 3], Option<Triangle>)>,
    rays: Vec<Vector3<f64>>,
    /// Cosines of the rays, `i < j` at `i * n + j`.
    cosines: Vec<f64>,
    at_ref: Vec<Vector3<f64>>,
    /// Per triplet, how far the last sample's solution was from its reference's depths: the
    /// next sample's Newton start ([`Triangle::nearest_offset`]); zero after a failure.
    offsets: Vec<[f64; 3]>,
    points: Vec<Point<C>>,
    order: Vec<(f64, usize)>,
}

impl TripletSet {
    pub fn new(object: &[Point<B>]) -> TripletSet {
        let triangles = combinations(object.len())
            .into_iter()
            .map(|t| (t, Triangle::new(&t.map(|i| object[i]))))
            .collect::<Vec<_>>();
        TripletSet {
            object: object.to_vec(),
            points: Vec::with_capacity(triangles.len()),
            offsets: vec![[0.0; 3]; triangles.len()],
            order: Vec::with_capacity(triangles.len()),
            triangles,
            rays: Vec::with_capacity(object.len()),
            cosines: vec![0.0; object.len() * object.len()],
            at_ref: Vec::with_capacity(object.len()),
        }
    }

    /// The sensors (frame B), in the order the image points must come in.
    pub fn object(&self) -> &[Point<B>] {
        &self.object
    }

    /// [`triplet_point`] of this set's sensors imaged at `image`.
    pub fn point(
        &mut self,
        image: &[ImagePoint],
        reference: &BToC,
        point: &Point<B>,
    ) -> Result<Point<C>, PoseError> {
        super::check_inputs(&self.object, image)?;
        let n = self.object.len();
        let (r0, t0) = (reference.matrix(), reference.translation);
        self.rays.clear();
        self.rays.extend(image.iter().map(|m| m.ray().coords));
        self.at_ref.clear();
        self.at_ref.extend(self.object.iter().map(|s| r0 * s.coords + t0));
        for i in 0..n {
            for j in i + 1..n {
                self.cosines[i * n + j] = self.rays[i].dot(&self.rays[j]);
            }
        }
        self.points.clear();
        for ((t, triangle), offset) in self.triangles.iter().zip(&mut self.offsets) {
            let [i, j, k] = *t;
            let from_newton = triangle.as_ref().and_then(|tri| {
                let y = [self.rays[i], self.rays[j], self.rays[k]];
                let c = [
                    self.cosines[i * n + j],
                    self.cosines[i * n + k],
                    self.cosines[j * n + k],
                ];
                let found = tri.nearest_offset(
                    &y,
                    &c,
                    &[self.at_ref[i], self.at_ref[j], self.at_ref[k]],
                    reference,
                    offset,
                );
                *offset = found.map_or([0.0; 3], |(_, o)| o);
                found.map(|(pose, _)| pose)
            });
            // As `triplet_near`: the closed form where Newton gives no certified pose.
            let pose = from_newton.or_else(|| {
                let o = [self.object[i], self.object[j], self.object[k]];
                closed_form_near(&o, &[image[i], image[j], image[k]], reference)
            });
            if let Some(pose) = pose {
                self.points.push(pose.transform(point));
            }
        }
        trimmed_mean_with(&self.points, TRIM_FRACTION, &mut self.order).ok_or(PoseError::NoSolution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;
    use crate::pose::Pose;
    use nalgebra::Vector3;

    #[test]
    fn trimmed_mean_drops_the_farthest_quarter() {
        let pts = [
            Point::<B>::new(1.0, 0.0, 0.0),
            Point::<B>::new(1.2, 0.0, 0.0),
            Point::<B>::new(0.8, 0.2, 0.0),
            Point::<B>::new(5.0, 5.0, 5.0),
        ];
        // Plain mean (2, 1.3, 1.25); the outlier is farthest and goes.
        let m = trimmed_mean(&pts, 0.25).unwrap();
        assert!(m.distance(&Point::new(1.0, 0.2 / 3.0, 0.0)) < 1e-15);
        // Eight points: two dropped.
        let mut eight: Vec<_> = (0..6)
            .map(|i| Point::<B>::new(i as f64 * 0.01, 0.0, 0.0))
            .collect();
        eight.push(Point::<B>::new(9.0, 0.0, 0.0));
        eight.push(Point::<B>::new(0.0, -7.0, 0.0));
        let m = trimmed_mean(&eight, 0.25).unwrap();
        assert!(m.distance(&Point::new(0.025, 0.0, 0.0)) < 1e-15);
        // Three points: none dropped (floor of 0.75).
        let m = trimmed_mean(&pts[..3], 0.25).unwrap();
        assert!(m.distance(&Point::new(1.0, 0.2 / 3.0, 0.0)) < 1e-15);
        assert!(trimmed_mean::<B>(&[], 0.25).is_none());
        assert_eq!(combinations(4), vec![[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]);
    }

    /// A kept set gives, sample after sample, the trimmed mean of `triplet_poses` to rounding
    /// (its Newton starts from the last sample's offsets, here those of an unrelated pose: the
    /// worst case), and a new set bit for bit: with references at the truth and millimetres off
    /// it (where Newton's certificate needs the quartic's other roots), and with five sensors
    /// (ten triplets, two dropped).
    #[test]
    fn a_kept_triplet_set_gives_the_triplet_poses() {
        let mut rng = Lcg(43);
        let leg = Point::<B>::new(0.314, 0.0, 0.0);
        for object in [square_frame(), cube_frame()[..5].to_vec()] {
            let mut set = TripletSet::new(&object);
            assert_eq!(set.object(), &object[..]);
            for k in 0..60 {
                let truth = random_pose(&mut rng);
                let image = noisy_images(&truth, &object, 1.7e-5, &mut rng);
                let off = if k % 2 == 0 { 0.0 } else { 0.003 };
                let reference = nudged(
                    &truth,
                    Vector3::new(off, -off, 0.5 * off),
                    Vector3::new(off, 0.0, -off),
                );
                let pts: Vec<Point<C>> = triplet_poses(&object, &image, &reference)
                    .unwrap()
                    .iter()
                    .map(|(_, p)| p.transform(&leg))
                    .collect();
                let want = trimmed_mean(&pts, TRIM_FRACTION).unwrap();
                let kept = set.point(&image, &reference, &leg).unwrap();
                assert!(kept.distance(&want) < 1e-13, "{:e}", kept.distance(&want));
                assert_eq!(triplet_point(&object, &image, &reference, &leg), Ok(want));
                assert_eq!(TripletSet::new(&object).point(&image, &reference, &leg), Ok(want));
            }
            assert!(set
                .point(&[ImagePoint::new(0.0, 0.0)], &Pose::identity(), &leg)
                .is_err());
        }
    }

    #[test]
    fn triplet_point_is_exact_on_exact_images() {
        let mut rng = Lcg(31);
        let object = square_frame();
        let leg = Point::<B>::new(0.314, 0.0, 0.0);
        for _ in 0..20 {
            let truth = random_pose(&mut rng);
            let image = images(&truth, &object);
            let all = crate::pose::solve(&object, &image).unwrap();
            let poses = triplet_poses(&object, &image, &all.pose).unwrap();
            assert_eq!(poses.len(), 4);
            let p = triplet_point(&object, &image, &all.pose, &leg).unwrap();
            assert!(p.distance(&truth.transform(&leg)) < 1e-11);
        }
    }
}

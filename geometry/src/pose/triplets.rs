//! The seed paper's triplet estimate (section 7): a pose from every triplet of sensors, a point
//! of frame B (the swivel point) mapped by each, and the mean of those points after dropping the
//! worst 25 % (the ones farthest from the plain mean).

use super::{triplet_near, BToC, PoseError};
use crate::frames::{Point, B, C};
use crate::image::ImagePoint;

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
    let mean = Point::mean(points)?;
    let n = points.len();
    let drop = ((fraction.clamp(0.0, 1.0) * n as f64).floor() as usize).min(n - 1);
    let mut by_dist: Vec<(f64, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (p.distance(&mean), i))
        .collect();
    by_dist.sort_by(|a, b| a.0.total_cmp(&b.0));
    let keep = &by_dist[..n - drop];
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
/// The same as mapping `point` by every pose of [`triplet_poses`], without collecting the
/// triplets and their poses first (this runs for every sample of a validation).
pub fn triplet_point(
    object: &[Point<B>],
    image: &[ImagePoint],
    reference: &BToC,
    point: &Point<B>,
) -> Result<Point<C>, PoseError> {
    super::check_inputs(object, image)?;
    let n = object.len();
    let mut pts: Vec<Point<C>> = Vec::with_capacity(n * (n - 1) * (n - 2) / 6);
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let o = [object[i], object[j], object[k]];
                let m = [image[i], image[j], image[k]];
                if let Some(pose) = triplet_near(&o, &m, reference) {
                    pts.push(pose.transform(point));
                }
            }
        }
    }
    trimmed_mean(&pts, TRIM_FRACTION).ok_or(PoseError::NoSolution)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;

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

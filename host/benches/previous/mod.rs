//! The validation pass's per-sample pose path as it was before it was made faster (commit
//! 56ed523): `validation::swivel_path`, the triplet estimate `triplets::triplet_point` and
//! `pose::solve_near` with the P3P solver that polishes every candidate and finds every real
//! root ([`p3p`]), kept verbatim (but for paths) so that the bench times both in one run and
//! checks that they give the same bits.

pub mod p3p;

use lighthouse_geometry::frames::{Point, B, C};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::pose::{self, refine, BToC, LmOptions, PoseError, PoseSolution};
use lighthouse_geometry::validation::{ImageSample, PathOptions, SwivelPath};

/// `pose::check_inputs` for valid inputs (the bench's are).
fn check_inputs(object: &[Point<B>], image: &[ImagePoint]) -> Result<(), PoseError> {
    if object.len() != image.len() {
        return Err(PoseError::LengthMismatch(object.len(), image.len()));
    }
    if object.len() < 3 {
        return Err(PoseError::TooFewPoints(object.len()));
    }
    Ok(())
}

pub fn solve_near(
    object: &[Point<B>],
    image: &[ImagePoint],
    reference: &BToC,
) -> Result<PoseSolution, PoseError> {
    check_inputs(object, image)?;
    if object.len() > 3 {
        return pose::solve(object, image);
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

pub fn triplet_poses(
    object: &[Point<B>],
    image: &[ImagePoint],
    reference: &BToC,
) -> Result<Vec<([usize; 3], BToC)>, PoseError> {
    check_inputs(object, image)?;
    let mut out = Vec::new();
    for t in combinations(object.len()) {
        let o = [object[t[0]], object[t[1]], object[t[2]]];
        let m = [image[t[0]], image[t[1]], image[t[2]]];
        if let Ok(sol) = solve_near(&o, &m, reference) {
            if sol.rms.is_finite() {
                out.push((t, sol.pose));
            }
        }
    }
    Ok(out)
}

pub fn triplet_point(
    object: &[Point<B>],
    image: &[ImagePoint],
    reference: &BToC,
    point: &Point<B>,
) -> Result<Point<C>, PoseError> {
    let poses = triplet_poses(object, image, reference)?;
    let pts: Vec<Point<C>> = poses.iter().map(|(_, p)| p.transform(point)).collect();
    pose::triplets::trimmed_mean(&pts, pose::triplets::TRIM_FRACTION).ok_or(PoseError::NoSolution)
}

pub fn swivel_path(
    sensors: &[(u8, Point<B>)],
    leg: &Point<B>,
    samples: &[ImageSample],
    opts: &PathOptions,
) -> SwivelPath {
    let mut out = SwivelPath::default();
    let mut previous: Option<BToC> = None;
    let mut object = Vec::with_capacity(sensors.len());
    let mut image = Vec::with_capacity(sensors.len());
    for sample in samples {
        object.clear();
        image.clear();
        for (ch, m) in &sample.points {
            if let Some((_, s)) = sensors.iter().find(|(c, _)| c == ch) {
                if !object.contains(s) {
                    object.push(*s);
                    image.push(*m);
                }
            }
        }
        let solved: Option<PoseSolution> = match (object.len(), previous) {
            (0..=2, _) => None,
            (3, Some(prev)) => solve_near(&object, &image, &prev).ok(),
            (3, None) => None,
            _ => pose::solve(&object, &image).ok(),
        };
        let Some(sol) = solved.filter(|s| s.rms <= opts.max_rms) else {
            out.skipped += 1;
            continue;
        };
        previous = Some(sol.pose);
        let point = sol.pose.transform(leg);
        if opts.triplets {
            let t = if object.len() > 3 {
                triplet_point(&object, &image, &sol.pose, leg).unwrap_or(point)
            } else {
                point
            };
            out.triplet_points.push(t);
        }
        out.times.push(sample.time);
        out.points.push(point);
        out.rms.push(sol.rms);
    }
    out
}

//! Validation by the swivel point's path (the seed paper, section 7, Table 3).
//!
//! While frame B swivels about one leg, that leg's tip does not move. Solving the pose of every
//! sample and mapping the leg tip into frame C therefore traces a "path" whose spread measures
//! the whole chain (sensor positions, angles, pose solver): zero with perfect data.
//!
//! Per sample the swivel point is computed twice: with the all-sensor pose, and as the paper's
//! trimmed mean over sensor triplets ([`crate::pose::triplets`]). The spread of a set of points
//! is `σ = sqrt(mean ‖pₙ − p̄‖²)` (RMS distance from the mean) and `relative = σ / ‖p̄‖`.

use crate::frames::{Point, B, C};
use crate::image::ImagePoint;
use crate::pose::{self, triplets, BToC, PoseSolution};

/// One sample: the image point `(tan θ, tan φ)` of every sensor seen in it.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageSample {
    pub time: f64,
    pub points: Vec<(u8, ImagePoint)>,
}

/// Mean, spread and distance of a set of points (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// The mean point in the station's frame.
    pub mean: Point<C>,
    /// ‖mean‖: the distance from the lighthouse.
    pub distance: f64,
    /// RMS distance of the points from their mean.
    pub sigma: f64,
    /// sigma / distance.
    pub relative: f64,
}

/// The spread of `points`; `None` for no points.
pub fn spread(points: &[Point<C>]) -> Option<Spread> {
    let mean = Point::mean(points)?;
    let n = points.len() as f64;
    let sigma = (points.iter().map(|p| (*p - mean).norm_squared()).sum::<f64>() / n).sqrt();
    let distance = mean.coords.norm();
    Some(Spread {
        mean,
        distance,
        sigma,
        relative: if distance > 0.0 {
            sigma / distance
        } else {
            f64::NAN
        },
    })
}

/// How samples are turned into poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathOptions {
    /// Samples whose all-sensor pose leaves an RMS image residual above this are dropped
    /// (tangent units; a wrong sensor match or a reflection, not measurement noise).
    pub max_rms: f64,
    /// Also compute the triplet trimmed mean per sample.
    pub triplets: bool,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions {
            max_rms: 0.01,
            triplets: true,
        }
    }
}

/// The reconstructed swivel point per usable sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SwivelPath {
    pub times: Vec<f64>,
    /// Swivel point in frame C from the all-sensor pose, per sample.
    pub points: Vec<Point<C>>,
    /// The same from the triplet trimmed mean (empty when triplets are off).
    pub triplet_points: Vec<Point<C>>,
    /// RMS image residual of each all-sensor pose.
    pub rms: Vec<f64>,
    /// Samples dropped: fewer than three known sensors, no pose, or residual above `max_rms`.
    pub skipped: usize,
}

impl SwivelPath {
    /// `Δpₙ = ‖pₙ − p̄‖` per sample (what the paper's Fig. 10 plots).
    pub fn deviations(points: &[Point<C>]) -> Vec<f64> {
        match spread(points) {
            Some(s) => points.iter().map(|p| p.distance(&s.mean)).collect(),
            None => Vec::new(),
        }
    }
}

/// Reconstructs the path of the frame-B point `leg` over `samples`, with sensors at `sensors`
/// (channel, frame-B position). Channels the frame does not know are ignored. Each sample's
/// pose is solved from scratch when four or more sensors are seen; with exactly three the
/// previous sample's pose picks among the P3P solutions.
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
            (3, Some(prev)) => pose::solve_near(&object, &image, &prev).ok(),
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
                triplets::triplet_point(&object, &image, &sol.pose, leg).unwrap_or(point)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;
    use crate::so3;
    use nalgebra::Vector3;

    /// A swivel run: frame B turns about the vertical axis through `anchor`, with leg `leg` on it.
    fn swivel_samples(sensors: &[(u8, Point<B>)], leg: &Point<B>, n: usize) -> (Vec<ImageSample>, Point<C>) {
        // Lighthouse 0.5 m above the table looking down 30°; the table normal in C.
        let tilt = so3::exp(&Vector3::new(-0.5, 0.0, 0.0));
        let up = tilt * Vector3::new(0.0, 1.0, 0.0);
        let anchor = Vector3::new(0.03, -0.4, 0.9);
        // Frame B lies on the table (its z along `up`), x/y in the table plane.
        let base = tilt * so3::exp(&Vector3::new(-std::f64::consts::FRAC_PI_2, 0.0, 0.0));
        let mut samples = Vec::new();
        for k in 0..n {
            let a = k as f64 * 0.0063;
            let r = so3::exp(&(up * a)) * base;
            let pose = BToC::from_matrix_unchecked(r, anchor - r * leg.coords);
            let points = sensors.iter().map(|(c, s)| (*c, pose.project(s))).collect();
            samples.push(ImageSample {
                time: k as f64 / 60.0,
                points,
            });
        }
        (samples, Point::from_coords(anchor))
    }

    #[test]
    fn noise_free_swivel_has_zero_spread() {
        let sensors: Vec<(u8, Point<B>)> = square_frame()
            .into_iter()
            .enumerate()
            .map(|(i, s)| (i as u8, s))
            .collect();
        let leg = Point::new(0.314, 0.0, 0.0);
        let (samples, anchor) = swivel_samples(&sensors, &leg, 1000);
        let path = swivel_path(&sensors, &leg, &samples, &PathOptions::default());
        assert_eq!(path.points.len(), 1000);
        assert_eq!(path.skipped, 0);
        let s = spread(&path.points).unwrap();
        assert!(s.sigma < 1e-12, "{}", s.sigma);
        assert!(s.mean.distance(&anchor) < 1e-12);
        assert!((s.distance - anchor.coords.norm()).abs() < 1e-12);
        let t = spread(&path.triplet_points).unwrap();
        assert!(t.sigma < 1e-11, "{}", t.sigma);
        // Wrong sensor positions make the swivel point wander.
        let mut wrong = sensors.clone();
        wrong[2].1 = wrong[2].1 + Vector3::new(0.002, -0.001, 0.0);
        let bad = spread(&swivel_path(&wrong, &leg, &samples, &PathOptions::default()).points).unwrap();
        assert!(bad.sigma > 1e-4, "{}", bad.sigma);
    }

    #[test]
    fn samples_with_too_few_known_sensors_are_skipped() {
        let sensors: Vec<(u8, Point<B>)> = square_frame()
            .into_iter()
            .enumerate()
            .map(|(i, s)| (i as u8, s))
            .collect();
        let leg = Point::origin();
        let (mut samples, _) = swivel_samples(&sensors, &leg, 5);
        samples[0].points.truncate(3); // three, but no previous pose yet
        samples[2].points.truncate(3); // three, resolved by the previous pose
        samples[3].points.truncate(2);
        samples[4].points.iter_mut().for_each(|p| p.0 += 10); // unknown channels
        let path = swivel_path(&sensors, &leg, &samples, &PathOptions::default());
        assert_eq!(path.points.len(), 2);
        assert_eq!(path.skipped, 3);
        assert!(spread(&[]).is_none());
        let s = spread(&[Point::new(1.0, 0.0, 0.0), Point::new(-1.0, 0.0, 0.0)]).unwrap();
        assert_eq!(s.sigma, 1.0);
        assert_eq!(
            SwivelPath::deviations(&[Point::new(1.0, 0.0, 0.0), Point::new(3.0, 0.0, 0.0)]),
            vec![1.0, 1.0]
        );
    }
}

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
use crate::pose::sequence::PoseSequence;
pub use crate::pose::sequence::WARM_MAX_GAP;
use crate::pose::triplets::TripletSet;
use crate::pose::{self, PoseSolution};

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
    /// Start each all-sensor pose from the one predicted by the samples before it
    /// ([`crate::pose::SensorSet::solve_warm`]), solving from scratch only where that is refused; off, every
    /// pose is solved from scratch (the same least-squares minima, the previous bits).
    pub warm_start: bool,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions {
            max_rms: 0.01,
            triplets: true,
            warm_start: true,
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
    /// Samples of four or more sensors whose all-sensor pose was solved from scratch: every one
    /// without [`PathOptions::warm_start`]; with it the first of a run, those after a gap or a
    /// dropped sample, and those whose warm start was refused.
    pub cold: usize,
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
/// (channel, frame-B position). Channels the frame does not know are ignored. With four or more
/// sensors seen each sample's pose is solved from scratch, or (with
/// [`PathOptions::warm_start`]) by LM from the pose predicted by the two samples before it; with
/// exactly three the previous sample's pose picks among the P3P solutions.
pub fn swivel_path(
    sensors: &[(u8, Point<B>)],
    leg: &Point<B>,
    samples: &[ImageSample],
    opts: &PathOptions,
) -> SwivelPath {
    // Sized for every sample at once: grown by doubling, each path was copied into fresh pages
    // several times over.
    let mut out = SwivelPath {
        times: Vec::with_capacity(samples.len()),
        points: Vec::with_capacity(samples.len()),
        triplet_points: Vec::with_capacity(if opts.triplets { samples.len() } else { 0 }),
        rms: Vec::with_capacity(samples.len()),
        ..SwivelPath::default()
    };
    let mut poses = PoseSequence::new(opts.warm_start);
    let mut object = Vec::with_capacity(sensors.len());
    let mut image = Vec::with_capacity(sensors.len());
    // The sensors seen change rarely within a run: their triplets are kept.
    let mut triplets: Option<TripletSet> = None;
    for (index, sample) in samples.iter().enumerate() {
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
        if object.len() > 3 && triplets.as_ref().is_none_or(|t| t.object() != &object[..]) {
            triplets = Some(TripletSet::new(&object));
        }
        let solved: Option<PoseSolution> = match (object.len(), poses.last()) {
            (0..=2, _) => None,
            (3, Some(prev)) => pose::solve_near(&object, &image, &prev).ok(),
            (3, None) => None,
            _ => poses.solve(index, sample.time, &object, &image, opts.max_rms),
        };
        let Some(sol) = solved.filter(|s| s.rms <= opts.max_rms) else {
            out.skipped += 1;
            continue;
        };
        poses.take(index, sample.time, sol.pose);
        let point = sol.pose.transform(leg);
        if opts.triplets {
            let t = match &mut triplets {
                Some(t) if object.len() > 3 => t.point(&image, &sol.pose, leg).unwrap_or(point),
                _ => point,
            };
            out.triplet_points.push(t);
        }
        out.times.push(sample.time);
        out.points.push(point);
        out.rms.push(sol.rms);
    }
    out.cold = poses.cold;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;
    use crate::pose::BToC;
    use crate::so3;
    use nalgebra::Vector3;

    /// A swivel run: frame B turns about the vertical axis through `anchor`, with leg `leg` on it.
    fn swivel_samples(sensors: &[(u8, Point<B>)], leg: &Point<B>, n: usize) -> (Vec<ImageSample>, Point<C>) {
        let poses = swivel_poses(leg, n, |k| k as f64 * 0.0063);
        (samples_of(&poses, sensors, 0.0), Point::from_coords(anchor()))
    }

    fn anchor() -> Vector3<f64> {
        Vector3::new(0.03, -0.4, 0.9)
    }

    /// The poses of frame B turned by `angle(k)` at sample `k` about the vertical through the
    /// anchor, where leg `leg` stays.
    fn swivel_poses(leg: &Point<B>, n: usize, angle: impl Fn(usize) -> f64) -> Vec<BToC> {
        // Lighthouse 0.5 m above the table looking down 30°; the table normal in C.
        let tilt = so3::exp(&Vector3::new(-0.5, 0.0, 0.0));
        let up = tilt * Vector3::new(0.0, 1.0, 0.0);
        // Frame B lies on the table (its z along `up`), x/y in the table plane.
        let base = tilt * so3::exp(&Vector3::new(-std::f64::consts::FRAC_PI_2, 0.0, 0.0));
        (0..n)
            .map(|k| {
                let r = so3::exp(&(up * angle(k))) * base;
                BToC::from_matrix_unchecked(r, anchor() - r * leg.coords)
            })
            .collect()
    }

    /// Samples at 60 Hz of the sensors at `poses`, each image coordinate off by up to `noise`.
    fn samples_of(poses: &[BToC], sensors: &[(u8, Point<B>)], noise: f64) -> Vec<ImageSample> {
        let mut rng = Lcg(77);
        let mut jitter = || nalgebra::Vector2::new(rng.range(-noise, noise), rng.range(-noise, noise));
        poses
            .iter()
            .enumerate()
            .map(|(k, pose)| ImageSample {
                time: k as f64 / 60.0,
                points: sensors
                    .iter()
                    .map(|(c, s)| (*c, pose.project(s) + jitter()))
                    .collect(),
            })
            .collect()
    }

    fn numbered(object: Vec<Point<B>>) -> Vec<(u8, Point<B>)> {
        object
            .into_iter()
            .enumerate()
            .map(|(i, s)| (i as u8, s))
            .collect()
    }

    /// Warm and cold all-sensor poses of the same samples: the same samples kept, points within
    /// `tolerance` (the least-squares minimum, each run of LM within its stopping rule), the
    /// triplet estimate to rounding (its poses are exact triplet solutions, whichever reference
    /// picks them).
    fn assert_warm_matches_cold(warm: &SwivelPath, cold: &SwivelPath, tolerance: f64) {
        assert_eq!((&warm.times, warm.skipped), (&cold.times, cold.skipped));
        for (p, q) in warm.points.iter().zip(&cold.points) {
            assert!(p.distance(q) < tolerance, "{:e}", p.distance(q));
        }
        for (p, q) in warm.triplet_points.iter().zip(&cold.triplet_points) {
            assert!(p.distance(q) < 1e-12, "{:e}", p.distance(q));
        }
        for (a, b) in warm.rms.iter().zip(&cold.rms) {
            assert!((a - b).abs() <= 1e-6 * b + 1e-15, "{a:e} {b:e}");
        }
    }

    /// A hand-held swivel back and forth (the rate changes every sample) with 10 µrad of image
    /// noise: after the first sample every pose starts warm, and gives the cold solve's
    /// least-squares pose; the measured and design positions of a calibrated frame (the latter
    /// millimetres off, so that the images do not fit them) both.
    #[test]
    fn warm_start_agrees_with_the_cold_solve_on_a_swivel_run() {
        let leg = Point::new(0.314, 0.0, 0.0);
        let poses = swivel_poses(&leg, 1500, |k| 0.9 * (k as f64 / 45.0).sin());
        let measured = numbered(square_frame());
        let mut design = measured.clone();
        design[1].1.coords.x += 0.0015;
        design[3].1.coords.y -= 0.001;
        let samples = samples_of(&poses, &measured, 1.7e-5);
        let cold_opts = PathOptions {
            warm_start: false,
            ..PathOptions::default()
        };
        for sensors in [&measured, &design] {
            let warm = swivel_path(sensors, &leg, &samples, &PathOptions::default());
            let cold = swivel_path(sensors, &leg, &samples, &cold_opts);
            assert_eq!(warm.points.len(), 1500);
            assert_eq!((warm.cold, cold.cold), (1, 1500));
            assert_warm_matches_cold(&warm, &cold, 1e-8);
        }
    }

    /// The frame jumps by 0.3 rad at one sample, and the recording has a hole of 0.2 s and a
    /// sample with two sensors: each is followed by a cold solve (the jump and the sample after
    /// it, whose prediction carries the jump on; the first sample after the hole and after the
    /// dropped sample), and the poses are the cold solve's.
    #[test]
    fn a_jump_a_gap_or_a_dropped_sample_falls_back_to_the_cold_solve() {
        let leg = Point::new(0.314, 0.0, 0.0);
        let sensors = numbered(square_frame());
        let poses = swivel_poses(&leg, 600, |k| 0.005 * k as f64 + if k >= 200 { 0.3 } else { 0.0 });
        let mut samples = samples_of(&poses, &sensors, 1.7e-5);
        let warm = swivel_path(&sensors, &leg, &samples, &PathOptions::default());
        assert_eq!(warm.cold, 3);
        samples[400].points.truncate(2);
        for s in &mut samples[500..] {
            s.time += 0.2;
        }
        let cold_opts = PathOptions {
            warm_start: false,
            ..PathOptions::default()
        };
        let warm = swivel_path(&sensors, &leg, &samples, &PathOptions::default());
        assert_eq!((warm.cold, warm.skipped), (5, 1));
        assert_warm_matches_cold(&warm, &swivel_path(&sensors, &leg, &samples, &cold_opts), 1e-8);
    }

    #[test]
    fn noise_free_swivel_has_zero_spread() {
        let sensors = numbered(square_frame());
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
        let sensors = numbered(square_frame());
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

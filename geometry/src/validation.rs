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
use crate::pose::triplets::TripletSet;
use crate::pose::{self, BToC, PoseSolution, SensorSet};
use nalgebra::Matrix3;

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
    /// ([`SensorSet::solve_warm`]), solving from scratch only where that is refused; off, every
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

/// Longest time (s) from one sample to the next for the next to start from a pose predicted by
/// the one before: a few sample periods (the lighthouse's 60 Hz), so that a short gap in the
/// recording still starts warm and a long one, after which the frame may be anywhere, does not.
pub const WARM_MAX_GAP: f64 = 0.1;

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
    let mut out = SwivelPath::default();
    let mut previous: Option<BToC> = None;
    // The poses of the last two samples, when they gave one: (sample index, time, pose).
    let mut track: [Option<(usize, f64, BToC)>; 2] = [None, None];
    let mut object = Vec::with_capacity(sensors.len());
    let mut image = Vec::with_capacity(sensors.len());
    // The sensors seen change rarely within a run: what depends on them alone is kept.
    let mut set: Option<(SensorSet, TripletSet)> = None;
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
        if object.len() > 3 && set.as_ref().is_none_or(|(s, _)| s.object() != &object[..]) {
            set = Some((SensorSet::new(&object), TripletSet::new(&object)));
        }
        let solved: Option<PoseSolution> = match (object.len(), previous) {
            (0..=2, _) => None,
            (3, Some(prev)) => pose::solve_near(&object, &image, &prev).ok(),
            (3, None) => None,
            _ => {
                let (sensor_set, _) = set.as_ref().expect("kept for four or more sensors");
                let warm = opts
                    .warm_start
                    .then(|| predict(&track, index, sample.time))
                    .flatten()
                    .and_then(|start| sensor_set.solve_warm(&image, &start))
                    .filter(|s| s.rms <= opts.max_rms);
                warm.or_else(|| {
                    out.cold += 1;
                    sensor_set.solve(&image).ok()
                })
            }
        };
        let Some(sol) = solved.filter(|s| s.rms <= opts.max_rms) else {
            out.skipped += 1;
            continue;
        };
        previous = Some(sol.pose);
        track = [track[1], Some((index, sample.time, sol.pose))];
        let point = sol.pose.transform(leg);
        if opts.triplets {
            let t = match &mut set {
                Some((_, triplets)) if object.len() > 3 => {
                    triplets.point(&image, &sol.pose, leg).unwrap_or(point)
                }
                _ => point,
            };
            out.triplet_points.push(t);
        }
        out.times.push(sample.time);
        out.points.push(point);
        out.rms.push(sol.rms);
    }
    out
}

/// The start for sample `index` at `time` from the poses of the samples before it (`track`,
/// oldest first): `None` unless the sample just before gave a pose at most [`WARM_MAX_GAP`]
/// earlier; that pose moved on at the same rate when the one before it gave a pose too at about
/// the same interval (the swivel turns smoothly, so the prediction is off by the change of rate
/// over one sample: on the paper scene LM then needs 2.6 iterations per sample, against 3.5 from
/// the last pose alone and 3.0 from the cold solve's closed-form start); that pose itself
/// otherwise.
fn predict(track: &[Option<(usize, f64, BToC)>; 2], index: usize, time: f64) -> Option<BToC> {
    let (i1, t1, p1) = track[1]?;
    let dt = time - t1;
    if i1 + 1 != index || !(dt > 0.0 && dt <= WARM_MAX_GAP) {
        return None;
    }
    let steady = |&(i0, t0, _): &(usize, f64, BToC)| i0 + 1 == i1 && ((t1 - t0) - dt).abs() <= 0.25 * dt;
    let Some((_, _, p0)) = track[0].filter(steady) else {
        return Some(p1);
    };
    // The motion from p0 to p1 (in C), applied once more.
    let step = p1 * p0.inverse();
    let p = step * p1;
    // Re-orthonormalised (one Newton step of the polar decomposition), or each prediction would
    // inherit and grow the rounding of the products it is made of.
    let r = p.matrix();
    let r = r * (Matrix3::identity() * 3.0 - r.transpose() * r) * 0.5;
    Some(BToC::from_matrix_unchecked(r, p.translation))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;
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

//! The all-sensor poses of a run's samples, taken in time order: the validation's path and the
//! bundle adjustment's start both pose every sample of a swivel run, and consecutive samples of
//! a run are ~17 ms apart, so each pose starts from the one the two before it predict
//! ([`SensorSet::solve_warm`]), and from scratch only where that start is refused or there is
//! none (the first sample, after a gap, after a sample without a pose). The sensor set's
//! principal frame is kept while the sensors seen stay the same (they change rarely in a run).

use super::{BToC, PoseSolution, SensorSet};
use crate::frames::{Point, B};
use crate::image::ImagePoint;
use nalgebra::Matrix3;

/// Longest time (s) from one sample to the next for the next to start from a pose predicted by
/// the one before: a few sample periods (the lighthouse's 60 Hz), so that a short gap in the
/// recording still starts warm and a long one, after which the frame may be anywhere, does not.
pub const WARM_MAX_GAP: f64 = 0.1;

/// A run's poses so far, and what the next one starts from.
#[derive(Debug, Clone, Default)]
pub struct PoseSequence {
    set: Option<SensorSet>,
    /// The poses of the last two samples taken: (sample index, time, pose), oldest first.
    track: [Option<(usize, f64, BToC)>; 2],
    warm_start: bool,
    /// Samples of four or more sensors solved from scratch.
    pub cold: usize,
}

impl PoseSequence {
    /// `warm_start` off: every pose from scratch, as [`super::solve`] gives it, bit for bit.
    pub fn new(warm_start: bool) -> PoseSequence {
        PoseSequence {
            warm_start,
            ..PoseSequence::default()
        }
    }

    /// The sensor set of `object`, made anew only when the sensors differ from the last one's.
    pub fn set_for(&mut self, object: &[Point<B>]) -> &SensorSet {
        if self.set.as_ref().is_none_or(|s| s.object() != object) {
            self.set = Some(SensorSet::new(object));
        }
        self.set.as_ref().expect("just set")
    }

    /// The pose of sample `index` at `time` from four or more sensors (`object` and their
    /// `image` points): warm where the prediction gives one within `max_rms` (RMS image
    /// residual), else from scratch (whatever its residual: the caller decides). Not taken as
    /// the base of the next prediction until [`PoseSequence::take`].
    pub fn solve(
        &mut self,
        index: usize,
        time: f64,
        object: &[Point<B>],
        image: &[ImagePoint],
        max_rms: f64,
    ) -> Option<PoseSolution> {
        let start = if self.warm_start {
            predict(&self.track, index, time)
        } else {
            None
        };
        let set = self.set_for(object);
        let warm = start
            .and_then(|s| set.solve_warm(image, &s))
            .filter(|s| s.rms <= max_rms);
        if warm.is_some() {
            return warm;
        }
        let cold = set.solve(image).ok();
        self.cold += 1;
        cold
    }

    /// Records `pose` as sample `index`'s (at `time`): the next sample's prediction starts there.
    pub fn take(&mut self, index: usize, time: f64, pose: BToC) {
        self.track = [self.track[1], Some((index, time, pose))];
    }

    /// The last pose taken.
    pub fn last(&self) -> Option<BToC> {
        self.track[1].map(|(_, _, p)| p)
    }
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
    use crate::pose::solve;
    use crate::pose::testdata::*;
    use nalgebra::Vector3;

    /// A turning frame sampled at 60 Hz (`gap` seconds skipped before sample 10), with noise.
    fn run(object: &[Point<B>], gap: f64) -> Vec<(f64, Vec<ImagePoint>, BToC)> {
        let mut rng = Lcg(5);
        let start = random_pose(&mut Lcg(9));
        (0..20)
            .map(|k| {
                let time = k as f64 / 60.0 + if k >= 10 { gap } else { 0.0 };
                let pose = nudged(
                    &start,
                    Vector3::new(0.0, 0.0, 0.4 * time),
                    Vector3::new(0.02 * time, 0.0, 0.0),
                );
                (time, noisy_images(&pose, object, 1.7e-5, &mut rng), pose)
            })
            .collect()
    }

    #[test]
    fn without_warm_starts_every_pose_is_the_cold_solve_bit_for_bit() {
        let object = square_frame();
        let mut seq = PoseSequence::new(false);
        for (k, (time, image, _)) in run(&object, 0.0).into_iter().enumerate() {
            let got = seq.solve(k, time, &object, &image, 1.0).unwrap();
            assert_eq!(got, solve(&object, &image).unwrap());
            seq.take(k, time, got.pose);
        }
        assert_eq!(seq.cold, 20);
    }

    #[test]
    fn warm_poses_are_the_least_squares_poses_and_a_gap_or_new_sensors_start_cold() {
        let object = square_frame();
        let mut seq = PoseSequence::new(true);
        for (k, (time, image, truth)) in run(&object, 0.5).into_iter().enumerate() {
            let got = seq.solve(k, time, &object, &image, 1.0).unwrap();
            let cold = solve(&object, &image).unwrap();
            assert!(pose_error(&got.pose, &cold.pose) < 1e-8, "sample {k}");
            assert!(pose_error(&got.pose, &truth) < 1e-3, "sample {k}");
            seq.take(k, time, got.pose);
        }
        // The first sample, and the one after the gap.
        assert_eq!(seq.cold, 2);
        // Other sensors: their own set (the square's principal frame would be wrong for them).
        let other: Vec<Point<B>> = object
            .iter()
            .map(|p| Point::from_coords(p.coords * 1.5))
            .collect();
        let (time, image, truth) = &run(&other, 0.0)[0];
        let last = seq.last().unwrap();
        let got = seq.solve(20, *time + 20.0 / 60.0, &other, image, 1.0).unwrap();
        assert!(pose_error(&got.pose, truth) < 1e-3);
        assert!(seq.set_for(&other).object() == &other[..]);
        assert_eq!(seq.last(), Some(last), "solve alone takes nothing");
    }
}

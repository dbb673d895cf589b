//! Start values of the runs: which samples start the adjustment, and from what.
//!
//! The adjustment is non-linear in every rotation and must start near its solution. Its start
//! is the ratio solution's own view of each sample it takes: the pose of the frame (the
//! all-sensor pose on the current sensor positions), each one close but each with its own axis
//! and swivel point; the run's model has a single axis, a single swivel point and one heading
//! per sample. So [`start_run`] fits that model to the poses in closed form, with no iteration
//! to fail: the mean axis, the least-squares swivel point, and the heading of each pose about
//! that axis — unwrapped along the samples, since a run can turn the frame through more than one
//! branch of `atan2`. Only the samples the adjustment takes are posed, with their neighbours
//! for the turning rate (each started from the two before it where that start holds:
//! [`crate::pose::sequence`]): a run has ~10,000 samples, the adjustment a few hundred.
//!
//! The rules around it live here too, so that every caller starts the same adjustment from the
//! same image points ([`run_start`] for one run, [`run_starts`] for a calibration):
//!
//! * at most `max_samples` of the samples with [`MIN_POSE_SENSORS`] or more sensors go in,
//!   evenly spaced among them, first and last included; one whose pose has an RMS image
//!   residual above [`MAX_POSE_RMS`] (a bad sample, not a start) is left out;
//! * a run needs [`MIN_POSED_SAMPLES`] posed samples whose headings span [`MIN_HEADING_SPAN`]:
//!   poses that all sit at about one heading (on a saturated link only the rest before the
//!   first turn kept all four sensors) leave the run's swivel axis and point free — such a run
//!   bent the frame by 0.84 mm (7.9 mm with the frame tilt estimated) on the paper scene at
//!   57,600 baud with a 256-deep FIFO, so it stays out;
//! * the turning rate of a sample, which the adjustment holds fixed (the sensors of one sample
//!   are struck up to ~0.6 ms apart), is the central difference of the start headings of its
//!   neighbours (the samples with enough sensors before and after it), one-sided where a
//!   neighbour has no pose or is more than [`MAX_RATE_GAP`] away (a gap in the recording).
//!
//! The caller turns its decoded samples into [`RunSample`]s (image points by sensor index) and
//! applies the result; nothing here knows about channels or decoders.

use super::{BundleError, Observation, SwivelRun, SwivelSample};
use crate::frames::{BToC, Point, Rotation, Table, B, C};
use crate::image::ImagePoint;
use crate::pose::sequence::PoseSequence;
use crate::so3::{exp, nearest_rotation};
use nalgebra::{Matrix3, Vector3};

/// A sample is posed only with at least this many sensors (three are ambiguous).
pub const MIN_POSE_SENSORS: usize = 4;
/// A per-sample pose worse than this RMS image residual (≈ rad) is a bad sample, not a start
/// value.
pub const MAX_POSE_RMS: f64 = 1e-3;
/// A run needs at least this many posed samples.
pub const MIN_POSED_SAMPLES: usize = 10;
/// A run's posed samples must cover at least this much of its turn (rad, 30°).
pub const MIN_HEADING_SPAN: f64 = std::f64::consts::PI / 6.0;
/// Posed neighbours further apart than this (s) give no turning rate (a gap in the recording).
pub const MAX_RATE_GAP: f64 = 0.1;

/// One sample of a run as the start rules see it: its time and the image points of the sensors
/// seen in it (`Observation::dt` relative to `time`).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSample {
    pub time: f64,
    pub observations: Vec<Observation>,
}

/// Why a run gives no start values.
#[derive(Debug, Clone, PartialEq)]
pub enum NoStart {
    /// Fewer than [`MIN_POSED_SAMPLES`] samples have a pose.
    TooFewPoses(usize),
    /// The posed samples' headings span less than [`MIN_HEADING_SPAN`] (rad; NaN if undefined).
    NarrowTurn(f64),
    /// The poses give no start ([`start_run`]).
    Start(BundleError),
}

/// Start values of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStart {
    /// `A_j`: the swivel axis in C is its third column.
    pub tilt: Rotation<Table, C>,
    /// `c_j`: where the leg tip stays.
    pub anchor: Point<C>,
    /// `ψ_n` per pose, unwrapped.
    pub headings: Vec<f64>,
}

/// `A_j`, `c_j` and the headings of a run from per-sample poses `(R_n, T_n)` of the frame and
/// the leg position: B's z axis in C is the same for every sample (`R_n e_z`), the swivel point
/// is where the leg tip stays (`R_n p + T_n`, averaged: the linear least-squares solution), and
/// `A^T R_n` is a turn about z whose angle is the heading, unwrapped along the samples.
pub fn start_run(poses: &[BToC], leg: &Point<B>) -> Result<RunStart, BundleError> {
    if poses.len() < 2 {
        return Err(BundleError::TooFewPoses);
    }
    let p = leg.coords;
    let axis_sum: Vector3<f64> = poses.iter().map(|q| q.matrix().column(2).into_owned()).sum();
    let axis = axis_sum.try_normalize(1e-12).ok_or(BundleError::TooFewPoses)?;
    let anchor = poses
        .iter()
        .map(|q| q.matrix() * p + q.translation)
        .sum::<Vector3<f64>>()
        / poses.len() as f64;
    // A: the first pose turned so that its z column lies on the mean axis.
    let r0 = *poses[0].matrix();
    let z0 = r0.column(2).into_owned();
    let w = z0.cross(&axis);
    let angle = w.norm().atan2(z0.dot(&axis));
    let turn = match w.try_normalize(1e-15) {
        Some(u) => exp(&(u * angle)),
        None => Matrix3::identity(),
    };
    let tilt = nearest_rotation(&(turn * r0));
    let headings = unwrapped_headings(&tilt, poses);
    Ok(RunStart {
        // The nearest rotation of a matrix: a rotation.
        tilt: Rotation::from_matrix_unchecked(tilt),
        anchor: Point::from_coords(anchor),
        headings,
    })
}

/// The heading of each pose about the axis of `tilt` (`A^T R_n` is a turn about z), unwrapped
/// along the poses: each within π of the one before.
fn unwrapped_headings(tilt: &Matrix3<f64>, poses: &[BToC]) -> Vec<f64> {
    let mut headings = Vec::with_capacity(poses.len());
    let mut prev: Option<f64> = None;
    for q in poses {
        let psi = heading(tilt, q);
        let psi = prev.map_or(psi, |p| unwrapped(psi, p));
        prev = Some(psi);
        headings.push(psi);
    }
    headings
}

/// The heading of `pose` about the axis of `tilt`, in (−π, π].
fn heading(tilt: &Matrix3<f64>, pose: &BToC) -> f64 {
    let m = tilt.transpose() * pose.matrix();
    (m[(1, 0)] - m[(0, 1)]).atan2(m[(0, 0)] + m[(1, 1)])
}

/// `psi` moved by whole turns to within π of `near`.
fn unwrapped(psi: f64, near: f64) -> f64 {
    psi + ((near - psi) / std::f64::consts::TAU).round() * std::f64::consts::TAU
}

/// The positions `chosen` (ascending, below `n`) and their neighbours, ascending and each once:
/// the order the pose sequence needs, also where the chosen lie next to each other (a short run,
/// or as many samples asked for as the run has), so that no sample is posed twice or backwards.
fn with_neighbours(chosen: &[usize], n: usize) -> Vec<usize> {
    let mut wanted: Vec<usize> = chosen
        .iter()
        .flat_map(|&c| [c.wrapping_sub(1), c, c + 1])
        .filter(|&c| c < n)
        .collect();
    wanted.sort_unstable();
    wanted.dedup();
    wanted
}

/// Run `leg`'s start values and the samples chosen for the adjustment, from its `samples` and
/// the current sensor positions (indexed by [`Observation::sensor`]) and leg position, by the
/// rules of the module notes; or why the run gives none.
pub fn run_start(
    leg: usize,
    samples: &[RunSample],
    sensors: &[Point<B>],
    leg_position: &Point<B>,
    max_samples: usize,
) -> Result<SwivelRun, NoStart> {
    // The samples with enough sensors for a pose, and of them the ones the adjustment takes:
    // evenly spaced, first and last included (positions in `candidates`).
    let candidates: Vec<usize> = (0..samples.len())
        .filter(|&k| samples[k].observations.len() >= MIN_POSE_SENSORS)
        .collect();
    let take = max_samples.max(1).min(candidates.len());
    let chosen: Vec<usize> = (0..take)
        .map(|m| {
            if take == 1 {
                0
            } else {
                m * (candidates.len() - 1) / (take - 1)
            }
        })
        .collect();
    // Posed: each chosen candidate and its two neighbours among the candidates (its turning
    // rate), in sample order, each warm from the two before it where that start is taken (the
    // validation's rule, `PoseSequence`): a neighbour follows its chosen sample by one sample
    // period. Nothing else is posed: the adjustment takes a few hundred samples of a run's
    // ~10,000, and posing them all cost more than the adjustment itself.
    let wanted = with_neighbours(&chosen, candidates.len());
    let mut pose_of: Vec<Option<BToC>> = vec![None; candidates.len()];
    let mut poses = PoseSequence::new(true);
    let (mut object, mut image): (Vec<Point<B>>, Vec<ImagePoint>) = (Vec::new(), Vec::new());
    for &c in &wanted {
        let k = candidates[c];
        let smp = &samples[k];
        object.clear();
        image.clear();
        for o in &smp.observations {
            object.push(sensors[o.sensor]);
            image.push(o.image);
        }
        if let Some(sol) = poses.solve(k, smp.time, &object, &image, MAX_POSE_RMS) {
            if sol.rms <= MAX_POSE_RMS {
                poses.take(k, smp.time, sol.pose);
                pose_of[c] = Some(sol.pose);
            }
        }
    }
    // A chosen sample without a pose is left out.
    let posed: Vec<usize> = chosen.into_iter().filter(|&c| pose_of[c].is_some()).collect();
    if posed.len() < MIN_POSED_SAMPLES {
        return Err(NoStart::TooFewPoses(posed.len()));
    }
    let chosen_poses: Vec<BToC> = posed.iter().filter_map(|&c| pose_of[c]).collect();
    let RunStart {
        tilt,
        anchor,
        headings,
    } = start_run(&chosen_poses, leg_position).map_err(NoStart::Start)?;
    let (lo, hi) = headings
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| {
            (lo.min(h), hi.max(h))
        });
    let span = hi - lo;
    if span.is_nan() || span < MIN_HEADING_SPAN {
        return Err(NoStart::NarrowTurn(span));
    }
    let time = |c: usize| samples[candidates[c]].time;
    let chosen = posed
        .iter()
        .zip(&headings)
        .map(|(&c, &heading)| {
            // The neighbours that have a pose within MAX_RATE_GAP, the sample itself otherwise;
            // their headings unwrapped from this one's.
            let near = |n: Option<usize>| {
                n.filter(|&n| n < candidates.len() && (time(n) - time(c)).abs() < MAX_RATE_GAP)
                    .and_then(|n| pose_of[n].map(|p| (n, p)))
            };
            let at = |n: Option<(usize, BToC)>| {
                n.map_or((c, heading), |(n, p)| {
                    (n, unwrapped(self::heading(tilt.matrix(), &p), heading))
                })
            };
            let (lo, hi) = (at(near(c.checked_sub(1))), at(near(Some(c + 1))));
            let rate = if lo.0 == hi.0 {
                0.0
            } else {
                (hi.1 - lo.1) / (time(hi.0) - time(lo.0))
            };
            SwivelSample {
                observations: samples[candidates[c]].observations.clone(),
                heading,
                rate,
            }
        })
        .collect();
    Ok(SwivelRun {
        leg,
        tilt,
        anchor,
        samples: chosen,
    })
}

/// The start of every run `(leg, samples)` that has one ([`run_start`]); a run without enough
/// posed samples or turn is left out. An error when a run's poses give no start at all, or when
/// no run is left ([`BundleError::NoStart`]).
pub fn run_starts(
    runs: &[(usize, Vec<RunSample>)],
    sensors: &[Point<B>],
    legs: &[Point<B>],
    max_samples: usize,
) -> Result<Vec<SwivelRun>, BundleError> {
    let mut out = Vec::with_capacity(runs.len());
    // Each run's poses are its own: one run per core.
    let starts = crate::parallel::in_parallel(runs, |(leg, samples)| {
        run_start(*leg, samples, sensors, &legs[*leg], max_samples)
    });
    for start in starts {
        match start {
            Ok(run) => out.push(run),
            Err(NoStart::TooFewPoses(_) | NoStart::NarrowTurn(_)) => {}
            Err(NoStart::Start(e)) => return Err(e),
        }
    }
    if out.is_empty() {
        return Err(BundleError::NoStart);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::with_neighbours;

    /// Spread out, next to each other, at both ends: each position once, in order.
    #[test]
    fn the_posed_samples_are_the_chosen_and_their_neighbours_in_order() {
        assert_eq!(with_neighbours(&[0, 4, 9], 10), [0, 1, 3, 4, 5, 8, 9]);
        assert_eq!(with_neighbours(&[0, 2, 4], 5), [0, 1, 2, 3, 4]);
        assert_eq!(with_neighbours(&[0, 1, 2, 3], 4), [0, 1, 2, 3]);
        assert_eq!(with_neighbours(&[0, 1, 3, 4], 5), [0, 1, 2, 3, 4]);
        assert_eq!(with_neighbours(&[0], 1), [0]);
        assert!(with_neighbours(&[], 0).is_empty());
    }
}

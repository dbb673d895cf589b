//! The survey's samples and start values: per-sample closed-form poses from each station,
//! `T_C0C1 = T_C0B·T_C1B⁻¹` per sample, averaged robustly; rates from neighbouring samples.

use super::prior::Kinematic;
use super::solver::Sample;
use super::{Motion, SurveyOptions};
use crate::frames::{BToW, Point, Pose, B};
use crate::track::joint::closed_form_pose;
use crate::track::{Observation, Station};
use lighthouse_lh1::Fcal;
use nalgebra::{Rotation3, Vector3};
use std::collections::BTreeMap;

/// Observation indices per sample: all of them when static, else by window number; samples
/// without [`SurveyOptions::min_angles_per_station`] of each station dropped, at most
/// [`SurveyOptions::max_samples`] kept (evenly spread).
pub(super) fn groups(observations: &[Observation], options: &SurveyOptions) -> Vec<Vec<usize>> {
    let mut groups: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (i, o) in observations.iter().enumerate() {
        let key = match options.motion {
            Motion::Static => 0,
            Motion::NearestPose | Motion::Moving => o.window / options.windows_per_sample.max(1),
        };
        groups.entry(key).or_default().push(i);
    }
    let mut kept: Vec<Vec<usize>> = groups
        .into_values()
        .filter(|g| {
            (0..2).all(|s| {
                g.iter().filter(|&&i| observations[i].station == s).count() >= options.min_angles_per_station
            })
        })
        .collect();
    let m = options.max_samples.max(1);
    if kept.len() > m {
        let n = kept.len();
        kept = (0..m).map(|k| std::mem::take(&mut kept[k * n / m])).collect();
    }
    kept
}

/// Station 1's `(R_WC, origin)`.
pub(super) type StationPose = (Rotation3<f64>, Vector3<f64>);

/// Station 1 as the model takes it, from the `(R_WC, origin)` the survey iterates on.
pub(super) fn station(pose: &StationPose, fcal: Option<Fcal>) -> Station {
    Station::new(Pose::new(pose.0.into(), pose.1), fcal)
}

/// The start: station 1's pose (robust mean of the per-sample estimates), and the samples with
/// a closed-form pose (station 0's, else station 1's moved into W) with their start states.
/// `None` when no sample has closed forms from both stations.
pub(super) fn start(
    object: &[Point<B>],
    c: &Point<B>,
    fcal: [Option<Fcal>; 2],
    observations: &[Observation],
    groups: &[Vec<usize>],
) -> Option<(StationPose, Vec<Sample>, Vec<Kinematic>)> {
    // Each station's closed form in its own frame C (the station put at W's origin for it).
    let own = [Station::reference(fcal[0]), Station::reference(fcal[1])];
    let closed: Vec<[Option<BToW>; 2]> = groups
        .iter()
        .map(|g| {
            let obs: Vec<Observation> = g.iter().map(|&i| observations[i]).collect();
            [0, 1].map(|s| closed_form_pose(object, &[own[s], own[s]], s, &obs))
        })
        .collect();
    let candidates: Vec<StationPose> = closed
        .iter()
        .filter_map(|[a, b]| {
            let (a, b) = (a.as_ref()?, b.as_ref()?);
            let r = a.rotation.rotation3() * b.rotation.rotation3().inverse();
            Some((r, a.translation - r * b.translation))
        })
        .collect();
    let station = robust_mean(&candidates)?;
    let mut samples = Vec::new();
    let mut states = Vec::new();
    for (g, cf) in groups.iter().zip(&closed) {
        let pose = match cf {
            [Some(p), _] => *p,
            [None, Some(p)] => Pose::new(
                (station.0 * p.rotation.rotation3()).into(),
                station.0 * p.translation + station.1,
            ),
            _ => continue,
        };
        let time = g.iter().map(|&i| observations[i].time).sum::<f64>() / g.len() as f64;
        samples.push(Sample {
            time,
            members: g.clone(),
        });
        states.push(Kinematic {
            rotation: *pose.rotation.rotation3(),
            position: pose.translation + pose.matrix() * c.coords,
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        });
    }
    Some((station, samples, states))
}

/// The robust mean of station poses: the candidate with the smallest median distance to the
/// others (over at most 64 probes), then the mean of the candidates within three of its
/// median distances.
fn robust_mean(c: &[StationPose]) -> Option<StationPose> {
    if c.is_empty() {
        return None;
    }
    let scale = c.iter().map(|x| x.1.norm()).fold(0.1f64, f64::max);
    let dist = |a: &StationPose, b: &StationPose| {
        crate::so3::angle_between(a.0.matrix(), b.0.matrix()) + (a.1 - b.1).norm() / scale
    };
    let median = |d: &mut Vec<f64>| {
        let mid = d.len() / 2;
        *d.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let probes = c.len().min(64);
    let (best, spread) = (0..probes)
        .map(|k| {
            let i = k * c.len() / probes;
            let mut d: Vec<f64> = c.iter().map(|x| dist(&c[i], x)).collect();
            (i, median(&mut d))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let centre = c[best];
    let near: Vec<_> = c
        .iter()
        .filter(|x| dist(&centre, x) <= 3.0 * spread + 1e-12)
        .collect();
    let n = near.len() as f64;
    let w = near
        .iter()
        .map(|x| crate::so3::log((centre.0.inverse() * x.0).matrix()))
        .sum::<Vector3<f64>>()
        / n;
    let o = near.iter().map(|x| x.1).sum::<Vector3<f64>>() / n;
    Some((centre.0 * Rotation3::new(w), o))
}

/// Starting rates from the neighbouring samples' start poses (central differences, where the
/// neighbours are within three sample periods).
pub(super) fn rates(samples: &[Sample], k: &mut [Kinematic], options: &SurveyOptions) {
    let period = options.windows_per_sample as f64 * lighthouse_lh1::WINDOW_S;
    let rates: Vec<(Vector3<f64>, Vector3<f64>)> = (0..k.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(k.len() - 1));
            let dt = samples[b].time - samples[a].time;
            if a == b || !(dt > 0.0 && dt < 3.0 * period * (b - a) as f64) {
                return (Vector3::zeros(), Vector3::zeros());
            }
            let v = (k[b].position - k[a].position) / dt;
            let w = crate::so3::log((k[a].rotation.inverse() * k[b].rotation).matrix()) / dt;
            (v, w)
        })
        .collect();
    for (x, (v, w)) in k.iter_mut().zip(rates) {
        x.velocity = v;
        x.angular_velocity = w;
    }
}

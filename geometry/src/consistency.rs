//! Sensors whose angles stay far from the others' pose: a damaged, shadowed or misplaced
//! sensor (on a real tracker one sensor is consistently ~1 mrad off, seen from one station).
//!
//! Per sample, the pose of the object is solved from all its sensors; if the worst sensor's
//! residual stands far out from the others', the pose is solved again without it, so one bad
//! sensor does not spread its error over the rest. Every sensor's residual against that robust
//! pose is collected over the recording. A sensor is flagged when its *median* residual — a
//! constant offset, not noise, which averages out — is large both in absolute terms and against
//! the other sensors'. Nothing is dropped here; the caller decides (the tracker leaves a flagged
//! sensor of that station out, the report names it).

use crate::frames::{Point, B};
use crate::image::ImagePoint;
use crate::pose;
use crate::validation::ImageSample;
use nalgebra::Vector2;

/// A sensor must be off by at least this much (median image residual, ≈ rad) to be flagged …
pub const MIN_BIAS: f64 = 300e-6;
/// … and by this many times the median of the other sensors' offsets.
pub const BIAS_FACTOR: f64 = 5.0;
/// A sample's worst sensor is left out of its pose when, against the pose of the others, its
/// residual is this many times their median residual and above [`MIN_BIAS`].
const LEAVE_OUT_FACTOR: f64 = 4.0;
/// Samples need this many sensors for the check (a pose from four, one left out, still three
/// constraining the rest).
const MIN_SENSORS: usize = 5;

/// One sensor's agreement with the others, over a recording (serialised as `decode --frame`
/// reports it).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SensorAgreement {
    pub channel: u8,
    /// Samples in which the sensor was seen with enough others.
    pub samples: usize,
    /// Median image residual per coordinate (observed − predicted, ≈ rad).
    pub median_offset: [f64; 2],
    /// RMS image residual (both coordinates).
    pub rms: f64,
    /// Samples in which the sensor was left out of the pose as the one standing out.
    pub left_out: usize,
    /// Whether the sensor stays far off the others' pose.
    pub flagged: bool,
}

/// Every sensor of `object` (channel, position in B) that the samples see, in channel order.
pub fn sensor_agreement(object: &[(u8, Point<B>)], samples: &[ImageSample]) -> Vec<SensorAgreement> {
    let mut residuals: Vec<Vec<[f64; 2]>> = vec![Vec::new(); object.len()];
    let mut left_out = vec![0usize; object.len()];
    let index = |ch: u8| object.iter().position(|o| o.0 == ch);
    for s in samples {
        let seen: Vec<(usize, ImagePoint)> = s
            .points
            .iter()
            .filter_map(|(c, p)| index(*c).map(|i| (i, *p)))
            .collect();
        if seen.len() < MIN_SENSORS {
            continue;
        }
        let obj: Vec<Point<B>> = seen.iter().map(|(i, _)| object[*i].1).collect();
        let img: Vec<ImagePoint> = seen.iter().map(|(_, p)| *p).collect();
        let Ok(sol) = pose::solve(&obj, &img) else {
            continue;
        };
        let res = |pose: &pose::BToC| -> Vec<Vector2<f64>> {
            obj.iter().zip(&img).map(|(o, p)| *p - pose.project(o)).collect()
        };
        let mut r = res(&sol.pose);
        // The sensor that stands out most, judged against a pose solved without it (with it, the
        // pose would take up part of its offset and spread the rest over the others).
        let worst = r
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
            .map(|(k, _)| k)
            .expect("at least five sensors");
        let (o2, i2): (Vec<Point<B>>, Vec<ImagePoint>) = obj
            .iter()
            .zip(&img)
            .enumerate()
            .filter(|(k, _)| *k != worst)
            .map(|(_, (o, p))| (*o, *p))
            .unzip();
        if let Ok(again) = pose::solve_from(&o2, &i2, &sol.pose) {
            let r2 = res(&again.pose);
            let mut others: Vec<f64> = r2
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != worst)
                .map(|(_, v)| v.norm())
                .collect();
            others.sort_by(f64::total_cmp);
            let median = others[others.len() / 2];
            let own = r2[worst].norm();
            if own > MIN_BIAS && own > LEAVE_OUT_FACTOR * median {
                r = r2;
                left_out[seen[worst].0] += 1;
            }
        }
        for ((i, _), v) in seen.iter().zip(&r) {
            residuals[*i].push([v.x, v.y]);
        }
    }
    let mut out: Vec<SensorAgreement> = object
        .iter()
        .enumerate()
        .filter(|(i, _)| !residuals[*i].is_empty())
        .map(|(i, (ch, _))| {
            let r = &residuals[i];
            let med = |k: usize| {
                let mut v: Vec<f64> = r.iter().map(|x| x[k]).collect();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let rms =
                (r.iter().map(|x| x[0] * x[0] + x[1] * x[1]).sum::<f64>() / (2 * r.len()) as f64).sqrt();
            SensorAgreement {
                channel: *ch,
                samples: r.len(),
                median_offset: [med(0), med(1)],
                rms,
                left_out: left_out[i],
                flagged: false,
            }
        })
        .collect();
    let offset = |a: &SensorAgreement| a.median_offset[0].hypot(a.median_offset[1]);
    for k in 0..out.len() {
        let mut others: Vec<f64> = out
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .map(|(_, a)| offset(a))
            .collect();
        others.sort_by(f64::total_cmp);
        let typical = others.get(others.len() / 2).copied().unwrap_or(0.0);
        let own = offset(&out[k]);
        out[k].flagged = own > MIN_BIAS && own > BIAS_FACTOR * typical;
    }
    out.sort_by_key(|a| a.channel);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::BToC;
    use crate::so3;
    use nalgebra::Vector3;

    #[test]
    fn a_sensor_one_milliradian_off_is_flagged_and_no_other() {
        let object: Vec<(u8, Point<B>)> = [
            [0.05, 0.02, 0.03],
            [0.04, -0.04, 0.01],
            [-0.03, 0.05, 0.02],
            [-0.05, -0.02, 0.04],
            [0.01, 0.06, -0.01],
            [0.0, -0.05, 0.05],
            [0.03, 0.0, 0.06],
        ]
        .iter()
        .enumerate()
        .map(|(i, p)| (i as u8, Point::from(*p)))
        .collect();
        let mut seed = 3u64;
        let mut noise = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 60e-6
        };
        let samples: Vec<ImageSample> = (0..200)
            .map(|k| {
                let t = k as f64 * 0.02;
                let pose = BToC::from_matrix_unchecked(
                    so3::exp(&Vector3::new(0.3 + 0.2 * t.sin(), 0.5 * t, 0.1)),
                    Vector3::new(0.1 * t.cos(), -0.2, 2.5),
                );
                let points = object
                    .iter()
                    .map(|(c, p)| {
                        let mut img = pose.project(p) + Vector2::new(noise(), noise());
                        if *c == 4 {
                            img.x += 1e-3;
                        }
                        (*c, img)
                    })
                    .collect();
                ImageSample { time: t, points }
            })
            .collect();
        let a = sensor_agreement(&object, &samples);
        assert_eq!(a.len(), 7);
        for s in &a {
            assert_eq!(s.flagged, s.channel == 4, "{s:?}");
        }
        let bad = &a[4];
        assert!((bad.median_offset[0] - 1e-3).abs() < 1e-4, "{bad:?}");
        assert!(bad.left_out > 150, "{bad:?}");
    }
}

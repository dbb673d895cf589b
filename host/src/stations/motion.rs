//! Static or moving, decided from the data.
//!
//! The survey's static model (one pose for all angles) is the most precise when the object
//! lay still, and wrong by the motion when it did not; the moving model (a pose and rates per
//! A/B cycle, tied by a motion prior) is right either way but spends unknowns on rates. So:
//!
//! 1. In every A/B cycle (4 windows, 33 ms) each station's closed-form pose of the object
//!    (`joint::closed_form_pose`, factory calibration removed) gives the frame's sensors in
//!    that station's frame C.
//! 2. Per cycle, `d` is the RMS distance of those sensor positions from their per-coordinate
//!    median over the segment (rotation and translation together, in millimetres where the
//!    sensors are); the *spread* is the 90th percentile of `d`.
//! 3. The *noise* is the median RMS change of the sensor positions from one cycle to the next,
//!    divided by √2 (what two independent noisy poses of a still object differ by).
//! 4. A segment is moving when its spread exceeds both [`MIN_SPREAD`] and [`NOISE_RATIO`] times
//!    its noise. A still object's spread is ~1.6× its noise, a hand-held one's tens to hundreds
//!    of times (0.5 m/s moves it 17 mm a cycle and metres a recording); an object that drifted
//!    slowly by millimetres is moving too, as it should be.
//!
//! The whole solve is moving when any segment (any station's view of it) is.

use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::track::joint::closed_form_pose;
use lighthouse_geometry::track::{Observation, Station};
use lighthouse_lh1::Fcal;
use nalgebra::Vector3;

/// Below this spread (metres) an object counts as still whatever its noise.
pub const MIN_SPREAD: f64 = 2e-3;
/// A segment is moving when its spread exceeds this many times its cycle-to-cycle noise.
pub const NOISE_RATIO: f64 = 4.0;

/// What the detection measured for one segment and station.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MotionEvidence {
    pub station: usize,
    /// Cycles with a closed-form pose.
    pub cycles: usize,
    /// Metres (90th percentile of the per-cycle distance from the median sensor positions).
    pub spread: f64,
    /// Metres (median cycle-to-cycle change / √2).
    pub noise: f64,
    pub moving: bool,
}

/// The evidence from each station's view of one segment (stations with fewer than 3 cycles of
/// closed forms say nothing and are left out).
pub fn detect(
    object: &[Point<B>],
    fcal: [Option<Fcal>; 2],
    observations: &[Observation],
) -> Vec<MotionEvidence> {
    let mut out = Vec::new();
    for (k, f) in fcal.iter().enumerate() {
        let st = [Station::reference(*f)];
        let mine: Vec<Observation> = observations
            .iter()
            .filter(|o| o.station == k)
            .map(|o| Observation { station: 0, ..*o })
            .collect();
        let mut cycles: Vec<Vec<Vector3<f64>>> = Vec::new();
        for cyc in mine.chunk_by(|a, b| a.window / 4 == b.window / 4) {
            if let Some(p) = closed_form_pose(object, &st, 0, cyc) {
                cycles.push(object.iter().map(|s| p.transform(s).coords).collect());
            }
        }
        if cycles.len() < 3 {
            continue;
        }
        let n = object.len();
        let median: Vec<Vector3<f64>> = (0..n)
            .map(|j| Vector3::from_fn(|c, _| median_of(cycles.iter().map(|x| x[j][c]).collect())))
            .collect();
        let rms = |a: &[Vector3<f64>], b: &[Vector3<f64>]| {
            (a.iter().zip(b).map(|(x, y)| (x - y).norm_squared()).sum::<f64>() / n as f64).sqrt()
        };
        let mut d: Vec<f64> = cycles.iter().map(|x| rms(x, &median)).collect();
        d.sort_by(f64::total_cmp);
        let spread = d[(d.len() * 9 / 10).min(d.len() - 1)];
        let steps: Vec<f64> = cycles.windows(2).map(|w| rms(&w[0], &w[1])).collect();
        let noise = median_of(steps) / std::f64::consts::SQRT_2;
        out.push(MotionEvidence {
            station: k,
            cycles: cycles.len(),
            spread,
            noise,
            moving: spread > MIN_SPREAD && spread > NOISE_RATIO * noise,
        });
    }
    out
}

fn median_of(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

//! What each swivel run delivered: its station's samples and the run statistics the report
//! and the table show (what the link lost, what each sensor kept).

use lighthouse_decode::{Decoded, FcalApplied, Sample, StationSamples};
use lighthouse_lh1::Slot;
use std::collections::BTreeMap;

/// One swivel run, as much as the report says about it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    pub leg: String,
    pub file: Option<String>,
    /// Samples (θ window + φ window) of the base station used.
    pub samples: usize,
    pub pulses: usize,
    pub hits: usize,
    pub bad_frames: u64,
    pub dropped: u32,
    pub duration: f64,
    /// Base-station slot whose samples were used.
    pub station: Slot,
    pub fcal_applied: bool,
    /// OOTX id of the base station whose factory calibration was applied.
    pub fcal_id: Option<u32>,
    /// The run whose factory calibration was applied, when this run's own OOTX frame was lost.
    pub fcal_from: Option<String>,
    /// Intact frames decoded (beside `bad_frames`, the link's side of the loss).
    pub frames: u64,
    /// Samples (θ window + φ window of the station used) a loss-free link delivers from the
    /// first sample to the last for a sensor seen in every window.
    pub possible_samples: usize,
    /// Channel → samples with that sensor.
    pub sensor_samples: BTreeMap<u8, usize>,
    /// Fraction of the (frame sensor, possible sample) pairs with a sample: 1 on a loss-free link when
    /// every sensor stays in view; lost frames, dropped pulses and occlusion lower it.
    pub kept: f64,
    /// The same fraction for the sensor that kept least.
    pub kept_worst: f64,
}

impl RunSummary {
    /// The summary of run `leg` (recorded in `file`) whose station samples are `st`, counted
    /// for the frame's sensors on `channels`.
    pub fn of(
        leg: &str,
        file: Option<&str>,
        decoded: &Decoded,
        st: &StationSamples,
        channels: &[u8],
    ) -> RunSummary {
        let (possible_samples, sensor_samples, kept, kept_worst) = sample_survival(&st.samples, channels);
        RunSummary {
            leg: leg.to_string(),
            file: file.map(str::to_string),
            samples: st.samples.len(),
            pulses: decoded.pulses.len(),
            hits: decoded.hits.len(),
            bad_frames: decoded.stats.bad_frames(),
            dropped: decoded.dropped,
            duration: decoded.duration,
            station: st.slot,
            fcal_applied: st.fcal.is_some(),
            fcal_id: st.fcal.as_ref().map(|f| f.id),
            fcal_from: st.fcal.as_ref().and_then(|f: &FcalApplied| f.from.clone()),
            frames: decoded.stats.frames,
            possible_samples,
            sensor_samples,
            kept,
            kept_worst,
        }
    }
}

/// How many samples a run could have had and how many of them each sensor filled.
fn sample_survival(samples: &[Sample], channels: &[u8]) -> (usize, BTreeMap<u8, usize>, f64, f64) {
    let per: BTreeMap<u8, usize> = channels
        .iter()
        .map(|&c| (c, samples.iter().filter(|s| s.sensor(c).is_some()).count()))
        .collect();
    // Successive samples are one sample period apart in window numbers (two windows with one
    // base station, four with two); the commonest step is that period, gaps are losses.
    let mut steps = BTreeMap::<u64, usize>::new();
    for w in samples.windows(2) {
        *steps.entry(w[1].window.abs_diff(w[0].window)).or_default() += 1;
    }
    let step = steps
        .into_iter()
        .filter(|&(d, _)| d > 0)
        .max_by_key(|&(d, n)| (n, std::cmp::Reverse(d)))
        .map_or(2, |(d, _)| d);
    let (lo, hi) = samples
        .iter()
        .fold((u64::MAX, 0), |(lo, hi), s| (lo.min(s.window), hi.max(s.window)));
    let possible = if samples.is_empty() {
        0
    } else {
        ((hi - lo) / step) as usize + 1
    };
    let frac = |n: usize| {
        if possible == 0 {
            0.0
        } else {
            n as f64 / possible as f64
        }
    };
    let kept = if per.is_empty() {
        0.0
    } else {
        per.values().map(|&n| frac(n)).sum::<f64>() / per.len() as f64
    };
    let worst = per.values().map(|&n| frac(n)).fold(f64::INFINITY, f64::min);
    (possible, per, kept, if worst.is_finite() { worst } else { 0.0 })
}

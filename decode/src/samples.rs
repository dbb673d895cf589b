//! θ and φ of each sensor paired into samples.
//!
//! A sample is one θ window and the φ window that follows it (of the same base station). The
//! two are 8.33 ms apart; a frame swivelled at a turn per ten seconds moves a sensor 0.2 m from
//! the axis by about a millimetre in that time, so by default θ is interpolated linearly to the
//! time of the φ hit from the θ windows before and after it. Where the later θ is missing the
//! sample keeps θ as measured and says so.

use crate::Hit;
use lighthouse_lh1::{Axis, Slot};
use std::collections::BTreeMap;

/// How θ and φ of a sample are paired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pairing {
    /// θ and φ as measured, 8.33 ms apart.
    AsMeasured,
    /// θ interpolated to the φ time (the default).
    #[default]
    InterpolateTheta,
}

impl Pairing {
    /// The name reports use (`interpolate_theta`, `as_measured`), as serde writes it.
    pub fn name(self) -> &'static str {
        match self {
            Pairing::InterpolateTheta => "interpolate_theta",
            Pairing::AsMeasured => "as_measured",
        }
    }

    /// How θ and φ were paired, in words for a report.
    pub fn note(self) -> &'static str {
        match self {
            Pairing::InterpolateTheta => "θ interpolated to the time of the following φ window",
            Pairing::AsMeasured => "θ and φ as measured in consecutive windows (8.33 ms apart)",
        }
    }
}

/// One sensor's angles in a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSample {
    pub channel: u8,
    pub theta: f64,
    pub phi: f64,
    /// Time θ refers to (the φ time when interpolated), seconds.
    pub t_theta: f64,
    pub t_phi: f64,
    /// Whether θ was interpolated to the φ time.
    pub interpolated: bool,
}

/// The sensors seen in one θ window and the following φ window.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Base-station slot.
    pub slot: Slot,
    /// Number of the θ window.
    pub window: u64,
    /// Mean φ time of the sensors, seconds.
    pub time: f64,
    pub sensors: Vec<SensorSample>,
}

impl Sample {
    /// The sensor on `channel`, if seen.
    pub fn sensor(&self, channel: u8) -> Option<&SensorSample> {
        self.sensors.iter().find(|s| s.channel == channel)
    }
}

/// One window of a station: its number, its axis and its hits, one per channel, sorted by
/// channel. (Sorted vectors rather than maps: a recording has ~120 windows a second, and the
/// maps' allocations were most of the pairing's time.)
struct WindowHits {
    num: u64,
    axis: Axis,
    hits: Vec<Hit>,
}

impl WindowHits {
    fn get(&self, channel: u8) -> Option<&Hit> {
        self.hits
            .binary_search_by_key(&channel, |h| h.channel)
            .ok()
            .map(|k| &self.hits[k])
    }
}

/// Pairs the hits of a recording into samples, in time order.
pub fn samples(hits: &[Hit], pairing: Pairing) -> Vec<Sample> {
    // Per station slot, its windows in number order; a channel seen twice in one window keeps
    // its widest pulse (a reflection is weaker than the direct hit).
    let mut stations: [Vec<WindowHits>; 2] = Default::default();
    for h in hits {
        let list = &mut stations[h.slot.index()];
        let fresh = || WindowHits {
            num: h.window,
            axis: h.axis,
            hits: Vec::with_capacity(8),
        };
        // Hits come in time order, so a hit's window is nearly always the latest one.
        let i = match list.last() {
            Some(w) if w.num == h.window => list.len() - 1,
            Some(w) if w.num > h.window => match list.binary_search_by_key(&h.window, |w| w.num) {
                Ok(i) => i,
                Err(i) => {
                    list.insert(i, fresh());
                    i
                }
            },
            _ => {
                list.push(fresh());
                list.len() - 1
            }
        };
        let w = &mut list[i];
        match w.hits.binary_search_by_key(&h.channel, |x| x.channel) {
            Ok(k) => {
                if w.hits[k].width < h.width {
                    w.hits[k] = *h;
                }
            }
            Err(k) => w.hits.insert(k, *h),
        }
    }
    let mut out = Vec::new();
    for (slot, list) in Slot::BOTH.into_iter().zip(&stations) {
        if list.is_empty() {
            continue;
        }
        // A station's θ sweeps come every `cycle` windows (2 with one station: A0 A1; 4 with
        // two: A0 A1 B0 B1); its φ sweep is its first window after a θ one, within the cycle.
        let cycle = theta_cycle(list);
        let at = |num: u64| list.binary_search_by_key(&num, |w| w.num).ok().map(|i| &list[i]);
        for (i, theta_hits) in list.iter().enumerate() {
            if theta_hits.axis != Axis::Theta {
                continue;
            }
            let num = theta_hits.num;
            let Some(phi_hits) = list
                .get(i + 1)
                .filter(|w| w.axis == Axis::Phi && w.num < num + cycle)
            else {
                continue;
            };
            let next_theta = at(num + cycle).filter(|w| w.axis == Axis::Theta);
            let mut sensors = Vec::with_capacity(phi_hits.hits.len());
            for ph in &phi_hits.hits {
                let ch = ph.channel;
                let Some(th) = theta_hits.get(ch) else { continue };
                let mut s = SensorSample {
                    channel: ch,
                    theta: th.angle,
                    phi: ph.angle,
                    t_theta: th.time,
                    t_phi: ph.time,
                    interpolated: false,
                };
                if pairing == Pairing::InterpolateTheta {
                    if let Some(th2) = next_theta.and_then(|n| n.get(ch)) {
                        let f = (ph.time - th.time) / (th2.time - th.time);
                        s.theta = th.angle + (th2.angle - th.angle) * f;
                        s.t_theta = ph.time;
                        s.interpolated = true;
                    }
                }
                sensors.push(s);
            }
            if !sensors.is_empty() {
                let time = sensors.iter().map(|s| s.t_phi).sum::<f64>() / sensors.len() as f64;
                out.push(Sample {
                    slot,
                    window: num,
                    time,
                    sensors,
                });
            }
        }
    }
    // Stations' windows interleave: nearly in order already.
    crate::order::sort_nearly_sorted_by(&mut out, |a, b| a.time.total_cmp(&b.time).is_lt());
    out
}

/// The most common step between a station's successive θ windows.
fn theta_cycle(list: &[WindowHits]) -> u64 {
    let mut counts: BTreeMap<u64, usize> = BTreeMap::new();
    let mut last = None;
    for w in list.iter().filter(|w| w.axis == Axis::Theta) {
        if let Some(l) = last {
            *counts.entry(w.num - l).or_default() += 1;
        }
        last = Some(w.num);
    }
    counts
        .into_iter()
        .max_by_key(|&(step, n)| (n, std::cmp::Reverse(step)))
        .map_or(2, |(s, _)| s.max(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hit(window: u64, channel: u8, angle: f64, time: f64) -> Hit {
        Hit {
            window,
            channel,
            axis: Axis::from_bit(window % 2 == 1),
            slot: Slot::First,
            angle,
            time,
            width: 5e-6,
        }
    }

    #[test]
    fn pairs_and_interpolates_theta() {
        let w = 1.0 / 120.0;
        let hits = vec![
            hit(0, 0, 0.10, 0.004),
            hit(1, 0, 0.20, w + 0.004),
            hit(2, 0, 0.12, 2.0 * w + 0.004),
            hit(3, 0, 0.22, 3.0 * w + 0.004),
            // Channel 1 only has a θ: no sample for it.
            hit(2, 1, 0.3, 2.0 * w + 0.005),
        ];
        let s = samples(&hits, Pairing::InterpolateTheta);
        assert_eq!(s.len(), 2);
        let a = s[0].sensor(0).unwrap();
        assert!(a.interpolated);
        assert!((a.theta - 0.11).abs() < 1e-12);
        assert_eq!(a.phi, 0.20);
        // The last sample has no later θ: kept as measured.
        let b = s[1].sensor(0).unwrap();
        assert!(!b.interpolated);
        assert_eq!(b.theta, 0.12);
        assert!(s[1].sensor(1).is_none());
        let m = samples(&hits, Pairing::AsMeasured);
        assert_eq!(m[0].sensor(0).unwrap().theta, 0.10);
    }

    #[test]
    fn a_missing_phi_window_drops_only_that_sample() {
        let hits = vec![hit(0, 0, 0.1, 0.0), hit(2, 0, 0.1, 0.02), hit(3, 0, 0.2, 0.03)];
        let s = samples(&hits, Pairing::AsMeasured);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].window, 2);
    }
}

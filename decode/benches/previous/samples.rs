//! θ and φ of each sensor paired into samples.
//!
//! A sample is one θ window and the φ window that follows it (of the same base station). The
//! two are 8.33 ms apart; a frame swivelled at a turn per ten seconds moves a sensor 0.2 m from
//! the axis by about a millimetre in that time, so by default θ is interpolated linearly to the
//! time of the φ hit from the θ windows before and after it. Where the later θ is missing the
//! sample keeps θ as measured and says so.

use super::Hit;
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
    pub station: u8,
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
    axis: u8,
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
    let mut stations: Vec<Vec<WindowHits>> = Vec::new();
    for h in hits {
        let st = h.station as usize;
        if stations.len() <= st {
            stations.resize_with(st + 1, Vec::new);
        }
        let list = &mut stations[st];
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
    for (st, list) in stations.iter().enumerate() {
        if list.is_empty() {
            continue;
        }
        // A station sweeps every window (one station) or every other window (two stations):
        // its own windows step by `stride`.
        let stride = station_stride(list);
        let find = |num: u64, axis: u8| {
            list.binary_search_by_key(&num, |w| w.num)
                .ok()
                .map(|i| &list[i])
                .filter(|w| w.axis == axis)
        };
        for theta_hits in list {
            if theta_hits.axis != 0 {
                continue;
            }
            let num = theta_hits.num;
            let Some(phi_hits) = find(num + stride, 1) else {
                continue;
            };
            let next_theta = find(num + 2 * stride, 0);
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
                    station: st as u8,
                    window: num,
                    time,
                    sensors,
                });
            }
        }
    }
    out.sort_by(|a, b| a.time.total_cmp(&b.time));
    out
}

/// Undoes the base station's factory calibration on every sensor sample (both angles at once:
/// the tilt and curve terms of one rotor depend on the other axis). See `lighthouse_lh1::fcal`.
pub fn correct_fcal(samples: &mut [Sample], fcal: &lighthouse_lh1::Fcal) {
    if fcal.is_zero() {
        return;
    }
    for s in samples {
        for x in &mut s.sensors {
            let [t, p] = fcal.correct([x.theta, x.phi]);
            x.theta = t;
            x.phi = p;
        }
    }
}

/// The most common step between a station's successive window numbers.
fn station_stride(list: &[WindowHits]) -> u64 {
    let mut counts: BTreeMap<u64, usize> = BTreeMap::new();
    for w in list.windows(2) {
        *counts.entry(w[1].num - w[0].num).or_default() += 1;
    }
    counts
        .into_iter()
        .max_by_key(|&(step, n)| (n, std::cmp::Reverse(step)))
        .map_or(1, |(s, _)| s.max(1))
}

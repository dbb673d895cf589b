//! The outputs of a run: the track CSV rows, the summary (table on screen, object in JSON), and
//! the JSON document with every pose's covariance.
//!
//! Quaternions are written with a continuous sign (each row's the one nearer the previous
//! row's, the first with `qw ≥ 0`), so a reader may difference or average them.

use super::object::{Object, UnknownChannels};
use super::setup::{FcalSource, Setup};
use super::{FilterKind, TrackedPose, Tracker};
use crate::io::track_csv::TrackRow;
use lighthouse_lh1::Slot;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// No pose for longer than this (seconds) is a gap in the summary.
pub const GAP: f64 = 0.1;

/// The `stations` column: `0`, `1`, `0+1`.
pub fn slots_text(setup: &Setup, stations: &[usize]) -> String {
    stations
        .iter()
        .filter_map(|&i| setup.slots.get(i))
        .map(|s| s.to_string())
        .collect::<Vec<_>>()
        .join("+")
}

/// Turns poses into CSV rows, keeping the quaternion's sign continuous.
#[derive(Debug, Clone, Default)]
pub struct RowWriter {
    last: Option<[f64; 4]>,
}

impl RowWriter {
    pub fn row(&mut self, setup: &Setup, p: &TrackedPose) -> TrackRow {
        let q = p.pose.quaternion();
        let mut q = [q.w, q.i, q.j, q.k];
        let flip = match self.last {
            Some(l) => l.iter().zip(&q).map(|(a, b)| a * b).sum::<f64>() < 0.0,
            None => q[0] < 0.0,
        };
        if flip {
            q = q.map(|x| -x);
        }
        self.last = Some(q);
        TrackRow {
            time: p.time,
            position: p.pose.translation.into(),
            quaternion: q,
            stations: slots_text(setup, &p.stations),
            sensors: Some(p.sensors),
            rms: Some(p.rms),
        }
    }
}

/// One station in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StationSummary {
    pub slot: Slot,
    pub id: Option<u32>,
    pub fcal: FcalSource,
    pub used: u64,
    pub gated: u64,
    /// Radians (`None`: no angle used).
    pub rms: Option<f64>,
    /// The filter's angle noise at the end (radians).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_sigma: Option<f64>,
}

/// One sensor seen by one station.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorSummary {
    pub slot: Slot,
    pub channel: u8,
    pub name: String,
    /// θ, φ.
    pub used: [u64; 2],
    pub gated: [u64; 2],
    pub gated_fraction: f64,
    pub rms: Option<f64>,
}

/// Intervals without a pose longer than [`GAP`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Gaps {
    pub threshold: f64,
    pub count: usize,
    pub longest: f64,
    pub total: f64,
}

/// The run's summary (`summary` in the JSON; the table on screen).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub input: String,
    pub filter: FilterKind,
    pub frame: String,
    pub poses: usize,
    /// Seconds from the first to the last angle.
    pub span: f64,
    /// Poses per second of the span.
    pub rate: f64,
    pub stations: Vec<StationSummary>,
    pub sensors: Vec<SensorSummary>,
    /// Hits of channels the frame does not have.
    pub unknown_channels: BTreeMap<u8, u64>,
    pub gaps: Gaps,
    /// Tracks lost and started again (the filter).
    pub restarts: u64,
    /// Samples or windows that gave no pose.
    pub unsolved: u64,
    /// The filter: the fraction of its tracked windows whose pose was the near-still model's
    /// (`track::filtered`); `None` unfiltered.
    pub still_fraction: Option<f64>,
}

impl Summary {
    pub fn of(
        input: &str,
        poses: &[TrackedPose],
        tracker: &Tracker,
        object: &Object,
        setup: &Setup,
        unknown: &UnknownChannels,
        span: f64,
    ) -> Summary {
        let st = tracker.stats();
        let sigmas = tracker.angle_sigmas();
        let stations = (0..setup.stations.len())
            .map(|i| {
                let c = st.station(i);
                StationSummary {
                    slot: setup.slots[i],
                    id: setup.ids[i],
                    fcal: setup.fcal_source[i],
                    used: c.used,
                    gated: c.gated,
                    rms: c.rms(),
                    angle_sigma: sigmas.as_ref().map(|s| s[i]),
                }
            })
            .collect();
        let mut sensors = Vec::new();
        for i in 0..setup.stations.len() {
            for j in 0..object.channels.len() {
                let c = st.sensor(i, j);
                if c.used + c.gated == 0 {
                    continue;
                }
                let [a, b] = [st.cell(i, j, 0), st.cell(i, j, 1)];
                sensors.push(SensorSummary {
                    slot: setup.slots[i],
                    channel: object.channels[j],
                    name: object.names[j].clone(),
                    used: [a.used, b.used],
                    gated: [a.gated, b.gated],
                    gated_fraction: c.gated_fraction(),
                    rms: c.rms(),
                });
            }
        }
        let mut gaps = Gaps {
            threshold: GAP,
            ..Gaps::default()
        };
        for w in poses.windows(2) {
            let d = w[1].time - w[0].time;
            if d > GAP {
                gaps.count += 1;
                gaps.longest = gaps.longest.max(d);
                gaps.total += d;
            }
        }
        Summary {
            input: input.to_string(),
            filter: match tracker {
                Tracker::None(_) => FilterKind::None,
                Tracker::Ekf(_) => FilterKind::Ekf,
            },
            frame: setup.frame_name(),
            poses: poses.len(),
            span,
            rate: if span > 0.0 {
                poses.len() as f64 / span
            } else {
                0.0
            },
            stations,
            sensors,
            unknown_channels: unknown.0.clone(),
            gaps,
            restarts: st.restarts,
            unsolved: st.unsolved,
            still_fraction: match tracker {
                Tracker::Ekf(f) if f.model_windows > 0 => {
                    Some(f.still_windows as f64 / f.model_windows as f64)
                }
                _ => None,
            },
        }
    }

    /// The table printed on screen.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let us = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{:.1}", x * 1e6));
        let _ = writeln!(
            s,
            "track ({}): {} poses over {:.2} s ({:.1} per second) from {}; poses in {}",
            match self.filter {
                FilterKind::None => "no filter",
                FilterKind::Ekf => "EKF",
            },
            self.poses,
            self.span,
            self.rate,
            self.input,
            self.frame
        );
        let _ = writeln!(
            s,
            "\nstation  id          fcal           used    gated  rms [µrad]  σ [µrad]"
        );
        for t in &self.stations {
            let _ = writeln!(
                s,
                "{:<8} {:<11} {:<13} {:>7} {:>8} {:>11} {:>9}",
                t.slot,
                t.id.map_or("-".to_string(), |i| format!("0x{i:08X}")),
                match t.fcal {
                    FcalSource::StationsFile => "stations file",
                    FcalSource::Ootx => "OOTX",
                    FcalSource::None => "none",
                },
                t.used,
                t.gated,
                us(t.rms),
                us(t.angle_sigma)
            );
        }
        let _ = writeln!(
            s,
            "\nstation  channel  sensor        used θ/φ       gated θ/φ   gated  rms [µrad]"
        );
        for t in &self.sensors {
            let _ = writeln!(
                s,
                "{:<8} {:>7}  {:<12} {:>6}/{:<6} {:>7}/{:<6} {:>5.1}% {:>11}",
                t.slot,
                t.channel,
                t.name,
                t.used[0],
                t.used[1],
                t.gated[0],
                t.gated[1],
                t.gated_fraction * 100.0,
                us(t.rms)
            );
        }
        if !self.unknown_channels.is_empty() {
            let list: Vec<String> = self
                .unknown_channels
                .iter()
                .map(|(c, n)| format!("{c} ({n})"))
                .collect();
            let _ = writeln!(
                s,
                "\nhits of channels the frame does not have (not used): {}",
                list.join(", ")
            );
        }
        let _ = writeln!(
            s,
            "\ngaps over {:.0} ms: {} (longest {:.3} s, {:.3} s in all); restarts {}; unsolved {}",
            self.gaps.threshold * 1e3,
            self.gaps.count,
            self.gaps.longest,
            self.gaps.total,
            self.restarts,
            self.unsolved
        );
        if let Some(f) = self.still_fraction {
            let _ = writeln!(s, "near-still motion model's pose: {:.0} % of windows", f * 100.0);
        }
        s
    }
}

/// A pose in the JSON.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JsonPose {
    pub time: f64,
    pub position: [f64; 3],
    pub quaternion: [f64; 4],
    pub stations: String,
    pub sensors: usize,
    pub rms: f64,
    /// 6×6 by rows: δp of frame B's origin in the output frame (m), then δθ in B (rad).
    pub covariance: [[f64; 6]; 6],
}

/// `--json`: the rows with their covariances, and the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JsonReport {
    pub poses: Vec<JsonPose>,
    pub summary: Summary,
}

impl JsonReport {
    pub fn of(setup: &Setup, poses: &[TrackedPose], summary: Summary) -> JsonReport {
        let mut w = RowWriter::default();
        JsonReport {
            poses: poses
                .iter()
                .map(|p| {
                    let r = w.row(setup, p);
                    JsonPose {
                        time: r.time,
                        position: r.position,
                        quaternion: r.quaternion,
                        stations: r.stations,
                        sensors: p.sensors,
                        rms: p.rms,
                        covariance: std::array::from_fn(|i| std::array::from_fn(|j| p.covariance[(i, j)])),
                    }
                })
                .collect(),
            summary,
        }
    }
}

//! What `lighthouse stations` reports: `--json` (the solution with its covariance, residuals,
//! rejected angles and samples) and the summary table on screen.
//!
//! The covariance is of station 1's pose in slot 0's frame C, as solved (`δo` in that frame,
//! then `δφ` in station 1's own frame: `R = R̂·exp([δφ]×)`), whatever W the stations file is
//! in: moving both stations by one rigid transform changes nothing about how well they are
//! known relative to each other.

use super::{MotionChoice, MotionEvidence, Segment, World};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_geometry::stations::StationsSpec;
use lighthouse_geometry::track::survey::SurveySolution;
use lighthouse_geometry::track::Observation;
use serde::Serialize;
use std::fmt::Write as _;

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// `slot0`, `slot1`, or `slot 0 of FILE`.
    pub world: String,
    /// `static` or `moving`, and whether that was decided from the data (`auto`) or forced.
    pub motion: String,
    pub motion_choice: MotionChoice,
    pub motion_evidence: Vec<Evidence>,
    pub recordings: Vec<Recording>,
    /// The stations as written (in W).
    pub stations: Vec<StationOut>,
    /// Station 1 in slot 0's frame C: pose, σ and covariance.
    pub relative: Relative,
    /// RMS angle residual per slot (inliers), radians.
    pub rms: [f64; 2],
    /// Angles used and rejected (the rest were in no usable sample).
    pub angles: usize,
    pub used: usize,
    pub rejected: Vec<Rejected>,
    /// Angles left out because the station never saw their sensor on the other axis in an
    /// adjacent window (`lighthouse_geometry::track::paired`).
    pub unpaired: usize,
    pub samples: Vec<SampleOut>,
    pub iterations: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct Evidence {
    pub file: String,
    #[serde(flatten)]
    pub evidence: MotionEvidence,
}

#[derive(Debug, Clone, Serialize)]
pub struct Recording {
    pub file: String,
    /// Angles of the frame's sensors per slot.
    pub angles: [usize; 2],
    /// OOTX ids per slot (null: none decoded).
    pub ids: [Option<u32>; 2],
}

#[derive(Debug, Clone, Serialize)]
pub struct StationOut {
    pub slot: u8,
    pub id: Option<u32>,
    pub origin: [f64; 3],
    /// `R_WC` by rows.
    pub rotation: [[f64; 3]; 3],
    pub fcal: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Relative {
    pub origin: [f64; 3],
    pub rotation: [[f64; 3]; 3],
    /// Distance between the stations' optical centres, metres.
    pub distance: f64,
    /// σ of the origin per axis of slot 0's frame (m) and of the rotation per axis of station
    /// 1's frame (rad).
    pub sigma_position: [f64; 3],
    pub sigma_rotation: [f64; 3],
    /// 6×6 by rows: δo (slot 0's frame), δφ (station 1's frame).
    pub covariance: Vec<[f64; 6]>,
    /// The robust mean of the per-sample closed forms the solve started from.
    pub start_origin: [f64; 3],
    pub start_rotation: [[f64; 3]; 3],
}

#[derive(Debug, Clone, Serialize)]
pub struct Rejected {
    pub file: String,
    pub time: f64,
    pub slot: usize,
    pub channel: u8,
    pub axis: usize,
    pub angle: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SampleOut {
    pub file: String,
    /// In the recording's own time base.
    pub time: f64,
    /// Frame B's origin in slot 0's frame C and the unit quaternion of R_C0B (w, x, y, z).
    pub position: [f64; 3],
    pub quaternion: [f64; 4],
    pub angles: usize,
}

/// What the report is made from.
pub struct Parts<'a> {
    pub segments: &'a [Segment],
    pub frame: &'a FrameSpec,
    pub observations: &'a [Observation],
    pub offsets: &'a [f64],
    pub shift: u32,
    pub solution: &'a SurveySolution,
    pub stations: &'a StationsSpec,
    pub world: &'a World,
    pub motion: &'static str,
    pub choice: MotionChoice,
    pub evidence: &'a [(usize, MotionEvidence)],
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

impl Report {
    pub fn new(p: Parts<'_>) -> Report {
        let file = |k: usize| p.segments[k].file.display().to_string();
        let s = p.solution;
        let cov = &s.covariance;
        let seg_of = |window: u64| (window >> p.shift) as usize;
        let channel = |j: usize| p.frame.sensors[j].channel;
        Report {
            world: match p.world {
                World::Station(slot) => format!("slot{slot}"),
                World::Slot0Of(_, name) => format!("slot 0 of {name}"),
            },
            motion: p.motion.into(),
            motion_choice: p.choice,
            motion_evidence: p
                .evidence
                .iter()
                .map(|(k, e)| Evidence {
                    file: file(*k),
                    evidence: *e,
                })
                .collect(),
            recordings: p
                .segments
                .iter()
                .map(|g| Recording {
                    file: g.file.display().to_string(),
                    angles: [0, 1].map(|k| g.observations.iter().filter(|o| o.station == k).count()),
                    ids: g.ootx.map(|x| x.map(|(id, _)| id)),
                })
                .collect(),
            stations: p
                .stations
                .stations
                .iter()
                .map(|st| StationOut {
                    slot: st.slot as u8,
                    id: st.id,
                    origin: st.origin.coords.into(),
                    rotation: rows(st.rotation.matrix()),
                    fcal: st.fcal.is_some(),
                })
                .collect(),
            relative: Relative {
                origin: s.station.pose.translation.into(),
                rotation: rows(s.station.pose.matrix()),
                distance: s.station.pose.translation.norm(),
                sigma_position: [0, 1, 2].map(|i| cov[(i, i)].sqrt()),
                sigma_rotation: [3, 4, 5].map(|i| cov[(i, i)].sqrt()),
                covariance: (0..6).map(|i| [0, 1, 2, 3, 4, 5].map(|j| cov[(i, j)])).collect(),
                start_origin: s.start.pose.translation.into(),
                start_rotation: rows(s.start.pose.matrix()),
            },
            rms: s.rms,
            angles: p.observations.len(),
            used: s.used,
            unpaired: s.unpaired,
            rejected: s
                .rejected
                .iter()
                .map(|&i| {
                    let o = &p.observations[i];
                    let k = seg_of(o.window);
                    Rejected {
                        file: file(k),
                        time: o.time - p.offsets[k],
                        slot: o.station,
                        channel: channel(o.sensor),
                        axis: o.axis.index(),
                        angle: o.angle,
                    }
                })
                .collect(),
            samples: s
                .samples
                .iter()
                .map(|x| {
                    // The segment of a sample: the one whose joint time range holds it.
                    let k = segment_at(p.segments, p.offsets, x.time);
                    let q = x.pose.quaternion();
                    SampleOut {
                        file: file(k),
                        time: x.time - p.offsets[k],
                        position: x.pose.translation.into(),
                        quaternion: [q.w, q.i, q.j, q.k],
                        angles: x.angles,
                    }
                })
                .collect(),
            iterations: s.iterations,
        }
    }

    /// The summary table printed on screen.
    pub fn text(&self) -> String {
        let mut t = String::new();
        for r in &self.recordings {
            let id = |x: Option<u32>| x.map_or("no OOTX id".to_string(), |i| format!("0x{i:08X}"));
            let _ = writeln!(
                t,
                "{}: {} angles of the frame's sensors from slot 0 ({}), {} from slot 1 ({})",
                r.file,
                r.angles[0],
                id(r.ids[0]),
                r.angles[1],
                id(r.ids[1])
            );
        }
        let spread = self
            .motion_evidence
            .iter()
            .map(|e| e.evidence.spread)
            .fold(0.0, f64::max);
        let _ = writeln!(
            t,
            "motion: {} ({}; the object's per-cycle pose spreads up to {:.1} mm), {} samples",
            self.motion,
            match self.motion_choice {
                MotionChoice::Auto => "decided from the data",
                _ => "forced",
            },
            spread * 1e3,
            self.samples.len()
        );
        let _ = writeln!(t, "world W: {}", self.world);
        let _ = writeln!(
            t,
            "{:<4} {:<10} {:>28} {:>22} {:>9} {:>9} {:>8}",
            "slot", "id", "origin in W (m)", "rotation R_WC (deg)", "σ (mm)", "σ (deg)", "rms µrad"
        );
        let sp = (self.relative.sigma_position.iter().map(|x| x * x).sum::<f64>()).sqrt();
        let sr = (self.relative.sigma_rotation.iter().map(|x| x * x).sum::<f64>()).sqrt();
        for (k, s) in self.stations.iter().enumerate() {
            let m = nalgebra::Matrix3::from_fn(|i, j| s.rotation[i][j]);
            let (roll, pitch, yaw) = nalgebra::Rotation3::from_matrix_unchecked(m).euler_angles();
            // σ of the pair's relative pose, shown on the station that is not W's reference.
            let reference = usize::from(self.world == "slot1");
            let (sigma_p, sigma_r) = if k == reference {
                ("ref".to_string(), "ref".to_string())
            } else {
                (format!("{:.3}", sp * 1e3), format!("{:.4}", sr.to_degrees()))
            };
            let _ = writeln!(
                t,
                "{:<4} {:<10} {:>28} {:>22} {:>9} {:>9} {:>8.1}",
                s.slot,
                s.id.map_or("-".to_string(), |i| format!("0x{i:08X}")),
                format!("{:.4} {:.4} {:.4}", s.origin[0], s.origin[1], s.origin[2]),
                format!(
                    "{:.2} {:.2} {:.2}",
                    roll.to_degrees(),
                    pitch.to_degrees(),
                    yaw.to_degrees()
                ),
                sigma_p,
                sigma_r,
                self.rms[k] * 1e6
            );
        }
        let _ = writeln!(
            t,
            "stations {:.4} m apart; {} of {} angles used, {} rejected as outliers, {} of sensors not seen on both axes (rotation as roll, pitch, yaw about x, y, z)",
            self.relative.distance,
            self.used,
            self.angles,
            self.rejected.len(),
            self.unpaired
        );
        t
    }
}

/// The segment whose part of the joint time line holds `t`.
fn segment_at(segments: &[Segment], offsets: &[f64], t: f64) -> usize {
    let mut best = 0;
    for (k, s) in segments.iter().enumerate() {
        let start = s
            .observations
            .iter()
            .map(|o| o.time)
            .fold(f64::INFINITY, f64::min)
            + offsets[k];
        if t >= start - super::SEGMENT_GAP / 2.0 {
            best = k;
        }
    }
    best
}

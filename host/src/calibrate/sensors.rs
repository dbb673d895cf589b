//! Each sensor placed from its radius ratios (the seed paper, equations 6–7): ratios from the
//! unit-circle distances of its ellipses, then the position whose distances from the legs'
//! swivel axes have those ratios; optionally legs and sensors adjusted jointly afterwards.

use super::{Options, Track};
use anyhow::{bail, Result};
use lighthouse_geometry::circle::radius_ratios;
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::legs::{LegSolution, LegSource};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_geometry::swivel::{solve_joint, solve_sensor, JointInput, LegRatio, SensorSolution};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// A placed sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorResult {
    pub channel: u8,
    pub name: Option<String>,
    pub position: Point<B>,
    pub design: Point<B>,
    /// Leg name → ρ, for the legs used.
    pub ratios: BTreeMap<String, f64>,
    /// Leg name → radius about that leg's axis at the solution, metres.
    pub radii: BTreeMap<String, f64>,
    /// RMS of `r_j − ρ_j r_max` over the non-reference legs, metres.
    pub residual: f64,
    pub max_leg: String,
    /// Legs with a recording that were not used, and why.
    pub skipped: BTreeMap<String, String>,
}

/// Places every sensor of `frame` from its tracks, on the legs `legs` (named `leg_names`);
/// `recorded` names the legs that have a recording. One error lists every sensor that could not
/// be placed, with the reason per leg.
pub fn place_sensors(
    frame: &FrameSpec,
    legs: &LegSolution,
    leg_names: &[String],
    tracks: &[Track],
    recorded: &[&String],
) -> Result<Vec<SensorResult>> {
    let mut sensors = Vec::with_capacity(frame.sensors.len());
    let mut failures = Vec::new();
    for s in &frame.sensors {
        let label = sensor_label(s.channel, s.name.as_deref());
        let mut used: Vec<(usize, f64)> = Vec::new();
        let mut skipped = BTreeMap::new();
        for t in tracks.iter().filter(|t| t.channel == s.channel) {
            match &t.conic {
                Ok(c) => used.push((t.leg, c.unit_distance)),
                Err(why) => {
                    skipped.insert(leg_names[t.leg].clone(), why.clone());
                }
            }
        }
        let design = frame.sensor_design(s);
        let start = Point::new(design.x(), design.y(), s.position.z());
        let mut ratios_used: Vec<f64> = Vec::new();
        let solved = (|| -> Result<SensorSolution, String> {
            let d: Vec<f64> = used.iter().map(|u| u.1).collect();
            ratios_used = radius_ratios(&d).map_err(|e| e.to_string())?.ratios;
            let ratios: Vec<LegRatio> = used
                .iter()
                .zip(&ratios_used)
                .map(|(u, &rho)| LegRatio { leg: u.0, rho })
                .collect();
            solve_sensor(&legs.positions, &ratios, start).map_err(|e| e.to_string())
        })();
        match solved {
            Ok(sol) => {
                let by_leg = |v: &[f64]| -> BTreeMap<String, f64> {
                    used.iter()
                        .zip(v)
                        .map(|(u, &x)| (leg_names[u.0].clone(), x))
                        .collect()
                };
                sensors.push(SensorResult {
                    channel: s.channel,
                    name: s.name.clone(),
                    position: sol.position,
                    design,
                    ratios: by_leg(&ratios_used),
                    radii: by_leg(&sol.radii),
                    residual: sol.rms,
                    max_leg: leg_names[sol.max_leg].clone(),
                    skipped,
                });
            }
            Err(why) => {
                let mut msg = format!("{label}: {why}");
                if used.is_empty() && recorded.is_empty() {
                    msg.push_str(" (no recordings)");
                }
                for (leg, w) in &skipped {
                    let _ = write!(msg, "; leg {leg}: {w}");
                }
                let missing: Vec<&str> = leg_names
                    .iter()
                    .filter(|n| !recorded.contains(n))
                    .map(String::as_str)
                    .collect();
                if !missing.is_empty() {
                    let _ = write!(msg, "; no recording for leg(s) {}", missing.join(", "));
                }
                failures.push(msg);
            }
        }
    }
    if !failures.is_empty() {
        bail!(
            "cannot place {} of {} sensors: {}",
            failures.len(),
            frame.sensors.len(),
            failures.join(" | ")
        );
    }

    Ok(sensors)
}

/// Replaces the sequential solution (legs, then sensors) by the joint adjustment, started from it.
pub fn adjust_jointly(
    legs: &mut LegSolution,
    sensors: &mut [SensorResult],
    leg_names: &[String],
    opts: &Options,
) -> Result<()> {
    let distances: Vec<(usize, usize, f64)> = legs
        .distances
        .iter()
        .map(|d| (d.legs[0], d.legs[1], d.measured))
        .collect();
    let index = |n: &str| leg_names.iter().position(|x| x == n).unwrap_or(0);
    let ratios: Vec<Vec<LegRatio>> = sensors
        .iter()
        .map(|s| {
            s.ratios
                .iter()
                .map(|(leg, &rho)| LegRatio { leg: index(leg), rho })
                .collect()
        })
        .collect();
    let starts: Vec<Point<B>> = sensors.iter().map(|s| s.position).collect();
    let joint = solve_joint(&JointInput {
        legs: &legs.positions,
        design_legs: &legs.design,
        distances: &distances,
        ratios: &ratios,
        starts: &starts,
        sigma_distance: opts.sigma_distance,
        sigma_radius: opts.sigma_radius,
    })
    .map_err(|e| anyhow::anyhow!("joint adjustment of legs and sensors: {e}"))?;
    for (s, j) in sensors.iter_mut().zip(&joint.sensors) {
        s.position = j.position;
        s.residual = j.rms;
        let names: Vec<String> = s.ratios.keys().cloned().collect();
        s.radii = names.into_iter().zip(j.radii.iter().copied()).collect();
    }
    *legs = legs.with_positions(&joint.legs, LegSource::Joint);
    Ok(())
}

fn sensor_label(channel: u8, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("sensor {n} (channel {channel})"),
        None => format!("sensor on channel {channel}"),
    }
}

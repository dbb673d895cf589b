//! The calibration's report: `report.json` (`shared/spec/cli-and-files.md`) and the terminal
//! tables (the seed paper's Tables 1 and 2), both written from the same [`Calibration`].

use super::Calibration;
use lighthouse_geometry::legs::{LegSolution, LegSource};
use serde_json::{json, Value};
use std::fmt::Write as _;

impl Calibration {
    /// The model the positions were measured with, in words: the one description that both
    /// `report.json` and the table print.
    pub fn model(&self) -> String {
        if self.bundle.refined {
            let tilt = match self.bundle.frame_tilt_deg {
                Some(t) => format!("; frame tilted {t:.3}° on the table, height slope kept"),
                None => String::new(),
            };
            format!(
                "radius about the vertical swivel axis, then the bundle adjustment (sensors' relative \
                 heights measured, mean height kept from the frame file{tilt})"
            )
        } else {
            "radius about the vertical swivel axis; z kept from the frame file".to_string()
        }
    }

    /// `report.json` (`shared/spec/cli-and-files.md`), with conic quality per sensor and leg.
    pub fn to_json(&self) -> Value {
        let legs: Vec<Value> = self
            .leg_names
            .iter()
            .enumerate()
            .map(|(i, n)| json!({"name": n, "position": self.legs.positions[i], "design": self.legs.design[i]}))
            .collect();
        let (source, reason) = match &self.legs.source {
            LegSource::Fitted => ("fitted", Value::Null),
            LegSource::Joint => ("joint", Value::Null),
            LegSource::Design(w) => ("design", json!(w)),
        };
        let sensors: Vec<Value> = self
            .sensors
            .iter()
            .map(|s| {
                let conics: serde_json::Map<String, Value> = self
                    .tracks
                    .iter()
                    .filter(|t| t.channel == s.channel)
                    .map(|t| {
                        let v = match &t.conic {
                            Ok(c) => json!({
                                "samples": c.fit.points,
                                "inliers": c.fit.inliers,
                                "rms_sampson": c.fit.rms,
                                "threshold": c.fit.threshold,
                                "centre": c.ellipse.centre,
                                "semi_axes": c.ellipse.semi_axes,
                                "angle": c.ellipse.angle,
                                "unit_circle_distance": c.unit_distance,
                                "coefficients": c.fit.conic.coeffs,
                            }),
                            Err(why) => json!({"samples": t.theta.len(), "error": why}),
                        };
                        (self.leg_names[t.leg].clone(), v)
                    })
                    .collect();
                json!({
                    "channel": s.channel,
                    "name": s.name,
                    "position": s.position,
                    "design": s.design,
                    "ratios": s.ratios,
                    "residual": s.residual,
                    "radii": s.radii,
                    "max_leg": s.max_leg,
                    "conics": conics,
                    "skipped": s.skipped,
                })
            })
            .collect();
        json!({
            "legs": legs,
            "leg_fit": {
                "source": source,
                "reason": reason,
                "rms": self.legs.rms,
                "design_rms": self.legs.design_rms,
                "distances": self.legs.distances,
            },
            "sensors": sensors,
            "runs": self.runs,
            "pairing": self.pairing.name(),
            "bundle": self.bundle,
            "model": self.model(),
        })
    }

    /// The legs as the seed paper's Table 1 (millimetres).
    pub fn legs_table(&self) -> String {
        legs_table(&self.legs, &self.leg_names)
    }

    /// Ratios and positions as the seed paper's Table 2, and what each run lost.
    pub fn sensors_table(&self) -> String {
        let mut s = String::new();
        let legs: Vec<&String> = self
            .leg_names
            .iter()
            .filter(|n| self.runs.iter().any(|r| &r.leg == *n))
            .collect();
        let _ = writeln!(s, "Sensors: radius ratios and positions [m]");
        let mut head = format!("{:<10}", "sensor");
        for l in &legs {
            let _ = write!(head, " {:>7}", format!("ρ {l}"));
        }
        let _ = write!(
            head,
            " {:>10} {:>10} {:>10} {:>10} {:>10}",
            "x", "y", "design x", "design y", "resid mm"
        );
        let _ = writeln!(s, "{head}");
        for x in &self.sensors {
            let name = x.name.clone().unwrap_or_else(|| format!("ch {}", x.channel));
            let _ = write!(s, "{name:<10}");
            for l in &legs {
                match x.ratios.get(*l) {
                    Some(r) => {
                        let _ = write!(s, " {r:>7.4}");
                    }
                    None => {
                        let _ = write!(s, " {:>7}", "-");
                    }
                }
            }
            let _ = writeln!(
                s,
                " {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>10.4}",
                x.position.x(),
                x.position.y(),
                x.design.x(),
                x.design.y(),
                x.residual * 1e3
            );
            for (leg, why) in &x.skipped {
                let _ = writeln!(s, "  (leg {leg} not used: {why})");
            }
        }
        let _ = writeln!(s, "\nRuns");
        let _ = writeln!(
            s,
            "{:<6} {:>8} {:>8} {:>8} {:>10} {:>8} {:>7} {:>7} {:>8}  fcal",
            "leg", "samples", "pulses", "hits", "bad frames", "dropped", "kept", "worst", "seconds"
        );
        for r in &self.runs {
            let _ = writeln!(
                s,
                "{:<6} {:>8} {:>8} {:>8} {:>10} {:>8} {:>6.1}% {:>6.1}% {:>8.1}  {}",
                r.leg,
                r.samples,
                r.pulses,
                r.hits,
                r.bad_frames,
                r.dropped,
                r.kept * 100.0,
                r.kept_worst * 100.0,
                r.duration,
                match (&r.fcal_from, r.fcal_applied) {
                    (Some(leg), _) => format!("from {leg}"),
                    (None, true) => "applied".into(),
                    (None, false) => "no".into(),
                }
            );
        }
        let _ = writeln!(
            s,
            "(kept: the sensors' share of the θ+φ samples possible from a run's first sample to its last, \
             worst: the sensor that kept least; lost frames, dropped pulses and occlusion lower them)"
        );
        let model = self.model();
        let _ = writeln!(s, "Model: {model}. Pairing: {}.", self.pairing.note());
        s
    }
}

/// Table 1 of the seed paper: design and estimated leg positions, and the distances (mm).
pub fn legs_table(sol: &LegSolution, names: &[String]) -> String {
    let mut s = String::new();
    match &sol.source {
        LegSource::Fitted => {
            let _ = writeln!(
                s,
                "Legs: least squares on {} measured distances, placed on the design",
                sol.distances.len()
            );
        }
        LegSource::Joint => {
            let _ = writeln!(
                s,
                "Legs: least squares on {} measured distances and the swivel radius ratios, placed on the design",
                sol.distances.len()
            );
        }
        LegSource::Design(why) => {
            let _ = writeln!(s, "Legs: DESIGN positions used — {why}");
        }
    }
    let _ = writeln!(
        s,
        "{:<8} {:>10} {:>10} {:>12} {:>12}",
        "leg", "design x", "design y", "estimated x", "estimated y"
    );
    for (i, n) in names.iter().enumerate() {
        let (d, p) = (sol.design[i], sol.positions[i]);
        let _ = writeln!(
            s,
            "{n:<8} {:>10.1} {:>10.1} {:>12.2} {:>12.2}",
            d.x() * 1e3,
            d.y() * 1e3,
            p.x() * 1e3,
            p.y() * 1e3
        );
    }
    if !sol.distances.is_empty() {
        let _ = writeln!(
            s,
            "{:<12} {:>10} {:>10} {:>10}",
            "distance", "measured", "fitted", "residual"
        );
        for d in &sol.distances {
            let _ = writeln!(
                s,
                "{:<12} {:>10.2} {:>10.2} {:>10.3}",
                format!("{}–{}", d.between[0], d.between[1]),
                d.measured * 1e3,
                d.fitted * 1e3,
                d.residual * 1e3
            );
        }
        let _ = writeln!(
            s,
            "RMS residual {:.3} mm; RMS offset from design {:.3} mm",
            sol.rms * 1e3,
            sol.design_rms * 1e3
        );
    }
    s
}

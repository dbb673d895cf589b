//! The validation's report: `validate --json` (`shared/spec/cli-and-files.md`) and the
//! terminal table after the seed paper's Table 3, both from the same [`Validation`].

use super::Validation;
use lighthouse_decode::Pairing;
use lighthouse_geometry::frames::{Point, C};
use lighthouse_lh1::Slot;
use serde::Serialize;
use std::fmt::Write as _;

/// `validate --json`: the keys of `shared/spec/cli-and-files.md`, then the design-position
/// figures as `design_*` and how the data were used.
#[derive(Debug, Serialize)]
struct JsonLeg<'a> {
    name: &'a str,
    samples: usize,
    skipped: usize,
    anchor: Point<C>,
    distance: f64,
    sigma: f64,
    relative: f64,
    sigma_triplets: f64,
    relative_triplets: f64,
    anchor_triplets: Point<C>,
    has_design: bool,
    design_samples: usize,
    design_anchor: Point<C>,
    design_distance: f64,
    design_sigma: f64,
    design_relative: f64,
    design_sigma_triplets: f64,
    design_relative_triplets: f64,
    station: Slot,
    fcal_applied: bool,
    fcal_id: Option<u32>,
}

#[derive(Debug, Serialize)]
struct Json<'a> {
    pairing: Pairing,
    pairing_note: &'static str,
    legs: Vec<JsonLeg<'a>>,
}

impl Validation {
    /// The JSON report value.
    pub fn to_json(&self) -> serde_json::Value {
        let legs = self
            .legs
            .iter()
            .map(|l| JsonLeg {
                name: &l.name,
                samples: l.measured.samples,
                skipped: l.measured.skipped,
                anchor: l.measured.anchor,
                distance: l.measured.distance,
                sigma: l.measured.sigma,
                relative: l.measured.relative,
                sigma_triplets: l.measured.sigma_triplets,
                relative_triplets: l.measured.relative_triplets,
                anchor_triplets: l.measured.anchor_triplets,
                has_design: l.has_design,
                design_samples: l.design.samples,
                design_anchor: l.design.anchor,
                design_distance: l.design.distance,
                design_sigma: l.design.sigma,
                design_relative: l.design.relative,
                design_sigma_triplets: l.design.sigma_triplets,
                design_relative_triplets: l.design.relative_triplets,
                station: l.station,
                fcal_applied: l.fcal.is_some(),
                fcal_id: l.fcal.as_ref().map(|f| f.id),
            })
            .collect();
        serde_json::to_value(Json {
            pairing: self.pairing,
            pairing_note: self.pairing.note(),
            legs,
        })
        .unwrap_or(serde_json::Value::Null)
    }

    /// A table like the paper's Table 3, for the terminal.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Swivel-point spread (seed paper, Table 3). Pairing: {}.",
            self.pairing.note()
        );
        let _ = writeln!(
            s,
            "{:<6} {:>7} {:>9} {:>9} {:>9} {:>8} | {:>10} {:>7} {:>10} {:>7} | {:>10} {:>7}",
            "leg",
            "samples",
            "x [m]",
            "y [m]",
            "z [m]",
            "|p| [m]",
            "σ meas.",
            "rel.",
            "σ design",
            "rel.",
            "σ trip.",
            "rel."
        );
        for l in &self.legs {
            let m = &l.measured;
            let _ = writeln!(
                s,
                "{:<6} {:>7} {:>9.5} {:>9.5} {:>9.5} {:>8.4} | {:>10.6} {:>6.3}% {:>10.6} {:>6.3}% | {:>10.6} {:>6.3}%",
                l.name,
                m.samples,
                m.anchor.x(),
                m.anchor.y(),
                m.anchor.z(),
                m.distance,
                m.sigma,
                100.0 * m.relative,
                l.design.sigma,
                100.0 * l.design.relative,
                m.sigma_triplets,
                100.0 * m.relative_triplets,
            );
        }
        let notes: Vec<String> = self
            .legs
            .iter()
            .map(|l| {
                format!(
                    "{}: station {}, {} skipped, factory calibration {}{}",
                    l.name,
                    l.station,
                    l.measured.skipped,
                    match &l.fcal {
                        Some(f) => format!("applied (0x{:08X})", f.id),
                        None => "not applied".to_string(),
                    },
                    if l.has_design {
                        ""
                    } else {
                        ", no design values (design = measured)"
                    }
                )
            })
            .collect();
        for n in notes {
            let _ = writeln!(s, "  {n}");
        }
        s
    }
}

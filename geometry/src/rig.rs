//! The mobile frame (frame B) as a user describes it in a frame file.
//!
//! These types are the schema of `frame.toml` (`shared/spec/cli-and-files.md`); reading and
//! writing the file is the host's business, checking that the description makes sense is here.

use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// A frame file: sensors and legs (swivel points) in frame B, and hand-measured leg distances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(rename = "sensor", default)]
    pub sensors: Vec<SensorSpec>,
    #[serde(rename = "leg", default, skip_serializing_if = "Vec::is_empty")]
    pub legs: Vec<LegSpec>,
    #[serde(rename = "distance", default, skip_serializing_if = "Vec::is_empty")]
    pub distances: Vec<DistanceSpec>,
}

/// One light sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Gateware input channel.
    pub channel: u8,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Position in frame B: the design (CAD) value, or the measured one in a calibrated file.
    pub position: [f64; 3],
    /// The design value, kept here when `position` has been replaced by a measurement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<[f64; 3]>,
    /// Unit vector in frame B: where the sensor faces (a tracker skips sensors facing away
    /// from a base station; exported to libsurvive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 3]>,
}

/// One leg tip (swivel point); z = 0 by convention.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegSpec {
    pub name: String,
    pub position: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<[f64; 3]>,
}

/// A hand-measured distance between two legs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistanceSpec {
    pub between: [String; 2],
    pub length: f64,
}

/// What is wrong with a frame description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    #[error("the frame has {0} sensors; at least 3 are needed")]
    TooFewSensors(usize),
    #[error("the frame has {0} legs; at least 3 are needed")]
    TooFewLegs(usize),
    #[error("sensor channel {0} appears more than once")]
    DuplicateChannel(u8),
    #[error("name \"{0}\" appears more than once")]
    DuplicateName(String),
    #[error("distance names leg \"{0}\", which the frame does not have")]
    UnknownLeg(String),
    #[error("distance between \"{0}\" and itself")]
    SelfDistance(String),
    #[error("{0} is not a finite number")]
    NotFinite(String),
    #[error("distance between \"{0}\" and \"{1}\" is {2} m; it must be positive")]
    BadLength(String, String, f64),
    #[error("sensor {0} normal has length {1}; it must be a unit vector")]
    BadNormal(u8, f64),
}

impl FrameSpec {
    /// Checks the rules of a frame for the swivel commands (calibrate, validate, legs): those of
    /// [`FrameSpec::validate_object`] and at least three legs.
    pub fn validate(&self) -> Result<(), RigError> {
        if self.sensors.len() >= 3 && self.legs.len() < 3 {
            return Err(RigError::TooFewLegs(self.legs.len()));
        }
        self.validate_object()
    }

    /// Checks the rules of any frame file, legs or not (a tracked object needs none): unique
    /// channels and names, at least three sensors, finite coordinates, unit normals, distances
    /// between known, distinct legs.
    pub fn validate_object(&self) -> Result<(), RigError> {
        if self.sensors.len() < 3 {
            return Err(RigError::TooFewSensors(self.sensors.len()));
        }
        let mut channels = HashSet::new();
        let mut names = HashSet::new();
        for s in &self.sensors {
            if !channels.insert(s.channel) {
                return Err(RigError::DuplicateChannel(s.channel));
            }
            if let Some(n) = &s.name {
                if !names.insert(n.clone()) {
                    return Err(RigError::DuplicateName(n.clone()));
                }
            }
            check_finite(&format!("sensor {} position", s.channel), &s.position)?;
            if let Some(d) = &s.design {
                check_finite(&format!("sensor {} design", s.channel), d)?;
            }
            if let Some(n) = &s.normal {
                check_finite(&format!("sensor {} normal", s.channel), n)?;
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if (len - 1.0).abs() > 1e-3 {
                    return Err(RigError::BadNormal(s.channel, len));
                }
            }
        }
        let mut legs = HashSet::new();
        for l in &self.legs {
            if !legs.insert(l.name.clone()) || names.contains(&l.name) {
                return Err(RigError::DuplicateName(l.name.clone()));
            }
            check_finite(&format!("leg {} position", l.name), &l.position)?;
            if let Some(d) = &l.design {
                check_finite(&format!("leg {} design", l.name), d)?;
            }
        }
        for d in &self.distances {
            for n in &d.between {
                if !legs.contains(n) {
                    return Err(RigError::UnknownLeg(n.clone()));
                }
            }
            if d.between[0] == d.between[1] {
                return Err(RigError::SelfDistance(d.between[0].clone()));
            }
            if !d.length.is_finite() || d.length <= 0.0 {
                return Err(RigError::BadLength(
                    d.between[0].clone(),
                    d.between[1].clone(),
                    d.length,
                ));
            }
        }
        Ok(())
    }

    /// The sensor on `channel`, if any.
    pub fn sensor(&self, channel: u8) -> Option<&SensorSpec> {
        self.sensors.iter().find(|s| s.channel == channel)
    }

    /// Index of the leg called `name`, if any.
    pub fn leg_index(&self, name: &str) -> Option<usize> {
        self.legs.iter().position(|l| l.name == name)
    }

    /// The design position of each sensor (`design` where kept, else `position`).
    pub fn sensor_design(&self, s: &SensorSpec) -> [f64; 3] {
        s.design.unwrap_or(s.position)
    }

    /// The calibrated frame: this one with measured positions, each entry's design value kept
    /// in `design` (an already calibrated input keeps its original design, not the previous
    /// measurement). `sensors[i]` / `legs[j]` are the measured positions of `self.sensors[i]` /
    /// `self.legs[j]`; `None` leaves that entry as it was.
    pub fn with_measured(&self, sensors: &[Option<[f64; 3]>], legs: &[Option<[f64; 3]>]) -> FrameSpec {
        let mut out = self.clone();
        for (s, m) in out.sensors.iter_mut().zip(sensors) {
            if let Some(p) = m {
                s.design = Some(s.design.unwrap_or(s.position));
                s.position = *p;
            }
        }
        for (l, m) in out.legs.iter_mut().zip(legs) {
            if let Some(p) = m {
                l.design = Some(l.design.unwrap_or(l.position));
                l.position = *p;
            }
        }
        out
    }
}

fn check_finite(what: &str, v: &[f64; 3]) -> Result<(), RigError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(RigError::NotFinite(what.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> FrameSpec {
        FrameSpec {
            name: Some("t".into()),
            sensors: (0..3)
                .map(|c| SensorSpec {
                    channel: c,
                    name: None,
                    position: [c as f64, 0.0, 0.03],
                    design: None,
                    normal: None,
                })
                .collect(),
            legs: ["a", "b", "c"]
                .iter()
                .map(|n| LegSpec {
                    name: n.to_string(),
                    position: [0.0; 3],
                    design: None,
                })
                .collect(),
            distances: vec![DistanceSpec {
                between: ["a".into(), "b".into()],
                length: 0.3,
            }],
        }
    }

    #[test]
    fn accepts_a_good_frame_and_refuses_bad_ones() {
        assert_eq!(spec().validate(), Ok(()));
        let mut s = spec();
        s.sensors[1].channel = 0;
        assert_eq!(s.validate(), Err(RigError::DuplicateChannel(0)));
        let mut s = spec();
        s.legs.pop();
        assert_eq!(s.validate(), Err(RigError::TooFewLegs(2)));
        let mut s = spec();
        s.distances[0].between[1] = "zz".into();
        assert_eq!(s.validate(), Err(RigError::UnknownLeg("zz".into())));
        let mut s = spec();
        s.sensors[0].position[2] = f64::NAN;
        assert!(matches!(s.validate(), Err(RigError::NotFinite(_))));
    }
}

//! The tracked object as the estimators see it: the frame file's sensors, indexed, and the map
//! from a gateware channel to a sensor.
//!
//! Why a map and not the channel itself: the estimators index sensors densely (gate counts,
//! Jacobians per sensor), while channels are whatever inputs the sensors were wired to. A hit on
//! a channel the frame does not describe cannot be used (its position is unknown); it is
//! counted, so a frame file that forgot a sensor shows in the summary instead of silently
//! thinning the data.

use super::TrackError;
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::rig::FrameSpec;
use std::collections::BTreeMap;

/// A pose from one station needs four sensors: the closed-form start (`pose::solve`) does, and
/// every (re)initialisation of the filter goes through it.
pub const MIN_SENSORS: usize = 4;

/// The sensors of the frame file.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub channels: Vec<u8>,
    /// Metres.
    pub positions: Vec<Point<B>>,
    /// The frame's names, or `ch<N>`.
    pub names: Vec<String>,
}

impl Object {
    /// The object of a frame file (`file` names it in the error); at least [`MIN_SENSORS`].
    pub fn from_frame(frame: &FrameSpec, file: &str) -> Result<Object, TrackError> {
        if frame.sensors.len() < MIN_SENSORS {
            return Err(TrackError::TooFewSensors {
                file: file.to_string(),
                count: frame.sensors.len(),
            });
        }
        Ok(Object {
            channels: frame.sensors.iter().map(|s| s.channel).collect(),
            positions: frame.sensors.iter().map(|s| s.position).collect(),
            names: frame
                .sensors
                .iter()
                .map(|s| s.name.clone().unwrap_or_else(|| format!("ch{}", s.channel)))
                .collect(),
        })
    }

    /// The sensor index of a channel, if the frame has it.
    pub fn sensor(&self, channel: u8) -> Option<usize> {
        self.channels.iter().position(|&c| c == channel)
    }
}

/// Hits on channels the frame does not describe, per channel.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct UnknownChannels(pub BTreeMap<u8, u64>);

impl UnknownChannels {
    pub fn count(&mut self, channel: u8) {
        *self.0.entry(channel).or_default() += 1;
    }

    pub fn total(&self) -> u64 {
        self.0.values().sum()
    }
}

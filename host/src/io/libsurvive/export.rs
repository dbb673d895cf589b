//! `lighthouse export libsurvive`: a frame's sensors as the `lighthouse_config` block of a
//! libsurvive / OpenVR device configuration, so a calibrated custom object can be tracked by them.
//!
//! **Frames.** Frame B is the configuration's model frame (libsurvive's "trackref", the frame
//! of `modelPoints`): positions and normals are written as they are, in metres. Model index `k`
//! is the `k`-th sensor of the frame file, on raw channel `channelMap[k]`. The `head` and `imu`
//! blocks are written as the identity at B's origin, so libsurvive reports the pose of frame B
//! itself. The import reads the same mapping back (`import.rs`), which a test checks.

use anyhow::{bail, Result};
use lighthouse_geometry::rig::FrameSpec;
use serde_json::{json, Value};

/// What the export decided on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    pub config: Value,
    /// Channels of sensors without a normal, exported facing +z of frame B.
    pub assumed_normals: Vec<u8>,
}

/// The device configuration for `frame`.
#[allow(clippy::useless_conversion)] // the schema's point type converts to an array
pub fn config(frame: &FrameSpec) -> Result<Exported> {
    frame.validate_object()?;
    if frame.sensors.len() > 32 {
        bail!(
            "the frame has {} sensors; a libsurvive device has at most 32 channels",
            frame.sensors.len()
        );
    }
    let mut assumed = Vec::new();
    let mut points = Vec::new();
    let mut normals = Vec::new();
    for s in &frame.sensors {
        let p: [f64; 3] = s.position.into();
        points.push(json!(p));
        let n: [f64; 3] = match s.normal {
            Some(n) => n.into(),
            None => {
                assumed.push(s.channel);
                [0.0, 0.0, 1.0]
            }
        };
        normals.push(json!(n));
    }
    let identity = json!({"plus_x": [1.0, 0.0, 0.0], "plus_z": [0.0, 0.0, 1.0], "position": [0.0, 0.0, 0.0]});
    let config = json!({
        "device_class": "generic_tracker",
        "model_name": frame.name.clone().unwrap_or_else(|| "lighthouse frame".to_string()),
        "head": identity,
        "imu": identity,
        "lighthouse_config": {
            "channelMap": frame.sensors.iter().map(|s| s.channel).collect::<Vec<_>>(),
            "modelPoints": points,
            "modelNormals": normals,
        },
    });
    Ok(Exported {
        config,
        assumed_normals: assumed,
    })
}

//! What the vector tests share: where the shared vectors are, their recordings decoded, and
//! their truth as a frame.
#![allow(dead_code)] // each test binary uses its own part

use lighthouse::io::frame_file;
use lighthouse_decode as decode;
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::rig::FrameSpec;
use std::path::{Path, PathBuf};

/// A set of the shared vectors, as copied into the repository (`data/vectors/<name>`).
pub fn vectors(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/vectors")).join(name)
}

/// The set's `--swivel LEG=FILE` values, legs l1–l4.
pub fn swivel_values(dir: &Path) -> Vec<String> {
    ["l1", "l2", "l3", "l4"]
        .iter()
        .map(|l| format!("{l}={}", dir.join(format!("swivel-{l}.lhs")).display()))
        .collect()
}

/// The set's frame file and each leg's recording, decoded, in the frame's leg order.
pub fn frame_and_runs(dir: &Path) -> (FrameSpec, Vec<(String, decode::Decoded)>) {
    let frame = frame_file::read(&dir.join("frame.toml")).unwrap();
    let decoded = frame
        .legs
        .iter()
        .map(|l| {
            let bytes = std::fs::read(dir.join(format!("swivel-{}.lhs", l.name))).unwrap();
            (l.name.clone(), decode::decode_recording(&bytes))
        })
        .collect();
    (frame, decoded)
}

fn points(v: &serde_json::Value) -> Vec<Point<B>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let a = p.as_array().unwrap();
            Point::new(
                a[0].as_f64().unwrap(),
                a[1].as_f64().unwrap(),
                a[2].as_f64().unwrap(),
            )
        })
        .collect()
}

/// The set's frame file with the true positions (truth.json: sensors in channel order, legs by
/// `leg_names`), no design values.
pub fn true_frame(dir: &Path, frame: &FrameSpec) -> FrameSpec {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let sensors = points(&v["sensors"]);
    let legs = points(&v["legs"]);
    let names: Vec<&str> = v["leg_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    let mut out = frame.clone();
    let mut channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
    channels.sort_unstable();
    for s in &mut out.sensors {
        s.position = sensors[channels.iter().position(|&c| c == s.channel).unwrap()];
        s.design = None;
    }
    for l in &mut out.legs {
        l.position = legs[names.iter().position(|&n| n == l.name).unwrap()];
        l.design = None;
    }
    out
}

pub fn dist(a: &Point<B>, b: &Point<B>) -> f64 {
    ((a.x() - b.x()).powi(2) + (a.y() - b.y()).powi(2) + (a.z() - b.z()).powi(2)).sqrt()
}

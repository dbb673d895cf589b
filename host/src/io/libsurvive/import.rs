//! `lighthouse import libsurvive`: a libsurvive recording → this project's files.
//!
//! Per device with raw light: `<device>.lhs` (wire format v1 at 48 MHz) with a sidecar saying
//! where it came from, `<device>.frame.toml` (the sensors from `channelMap`, `modelPoints` and
//! `modelNormals`; no legs) and `<device>.libsurvive.csv` (libsurvive's own poses of the device,
//! as track rows in this project's frames); and `stations.toml`, the base stations' poses.
//!
//! **Frames.** libsurvive's world is W. Its lighthouse frame is frame C with x and z negated
//! (`p_libsurvive = diag(−1, 1, −1)·p_C`: with that flip the two stations' poses of a device
//! agree within centimetres, with every other flip by more than a metre), so
//! `R_WC = R_LH·diag(−1, 1, −1)` and the origin is `LH_POSE`'s position. Frame B is the frame of
//! `modelPoints` (libsurvive's "trackref"). libsurvive's `POSE` is of the device's `head` frame,
//! whose axes and origin the `CONFIG` `head` block gives in frame B (`plus_x`, `plus_z`,
//! `position`; `plus_y = plus_z × plus_x`): with `R_BH`, `t_BH` from it, the pose of B in W is
//! `R_WB = R_WH·R_BHᵀ`, `t_WB = t_WH − R_WB·t_BH`.
//!
//! **Slots.** libsurvive numbers base stations its own way; which of its stations flashes
//! first (slot 0) is found by matching its decoded angles (`A` records) to the hits this
//! project's decoder finds in the same pulses, and the OOTX id comes from our decoder.
//!
//! **Time.** `POSE` lines carry the host's receive time only. Each device's `C` records carry
//! both that time and the device tick, so a line fitted through them (outliers of USB buffering
//! dropped) puts every pose on the `.lhs` time base: seconds from its first intact frame, as
//! in the decode CSV.

use super::{Device, Pose7, Recording, DEVICE_CLOCK_HZ};
use crate::io::atomic;
use crate::io::track_csv::{self, TrackRow};
use anyhow::{bail, Context, Result};
use lighthouse_decode::{decode_recording, Decoded};
use lighthouse_geometry::rig::{FrameSpec, SensorSpec};
use lighthouse_geometry::stations::{StationSpec, StationsSpec};
use lighthouse_lh1::Slot;
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// What one imported device gave.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ImportedDevice {
    pub name: String,
    pub pulses: usize,
    pub sensors: usize,
    pub poses: usize,
    /// libsurvive angles matched to our hits (of those it printed), for the slot vote.
    pub angles_matched: usize,
    pub angles: usize,
    pub steps_back: u64,
    pub wraps: u64,
}

/// What the whole import did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ImportSummary {
    pub devices: Vec<ImportedDevice>,
    /// libsurvive's base-station index → our slot and OOTX id.
    pub stations: Vec<(u8, Slot, Option<u32>)>,
    pub counts: super::LineCounts,
    pub files: Vec<PathBuf>,
}

/// The sidecar of an imported `.lhs`: where its bytes came from.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ImportSidecar {
    pub imported_from: String,
    pub source: String,
    pub device: String,
    pub clock_hz: u32,
    pub pulses: usize,
    pub steps_back: u64,
    pub wraps: u64,
    pub host_version: String,
    pub imported: String,
}

/// Imports `rec` (read from `source`) into `out`, all files or none.
pub fn import(rec: &Recording, source: &Path, out: &Path, device: Option<&str>) -> Result<ImportSummary> {
    let with_light: Vec<(&String, &Device)> =
        rec.devices.iter().filter(|(_, d)| !d.pulses.is_empty()).collect();
    if with_light.is_empty() {
        bail!(
            "{}: no device has raw light (no `C` records in {} lines): an LH2 session, or a recording \
             without light",
            source.display(),
            rec.counts.lines
        );
    }
    let chosen: Vec<(&String, &Device)> = match device {
        None => with_light,
        Some(name) => {
            let names: Vec<&str> = with_light.iter().map(|(n, _)| n.as_str()).collect();
            match with_light.into_iter().find(|(n, _)| n.as_str() == name) {
                Some(d) => vec![d],
                None => bail!(
                    "--device {name}: the recording has no device {name} with raw light (devices with raw \
                     light: {})",
                    names.join(", ")
                ),
            }
        }
    };
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut devices = Vec::new();
    // libsurvive station index → votes per slot, from every device's matched angles.
    let mut votes: BTreeMap<u8, [usize; 2]> = BTreeMap::new();
    let mut ids: [Option<u32>; 2] = [None, None];
    for (name, dev) in &chosen {
        let bytes = dev.lhs_bytes();
        let decoded = decode_recording(&bytes);
        let (matched, device_votes) = slot_votes(dev, &decoded);
        for (lh, v) in device_votes {
            let e = votes.entry(lh).or_default();
            e[0] += v[0];
            e[1] += v[1];
        }
        for st in &decoded.base_stations {
            if let Some(info) = &st.info {
                ids[st.slot.index()].get_or_insert(info.id);
            }
        }
        let lhs = out.join(format!("{name}.lhs"));
        let sidecar = ImportSidecar {
            imported_from: "libsurvive".to_string(),
            source: source.display().to_string(),
            device: name.to_string(),
            clock_hz: DEVICE_CLOCK_HZ,
            pulses: dev.pulses.len(),
            steps_back: dev.steps_back,
            wraps: dev.wraps,
            host_version: env!("CARGO_PKG_VERSION").to_string(),
            imported: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        };
        let frame = frame_of(name, dev)?;
        let frame_text = crate::io::frame_file::to_toml(
            &frame,
            &format!(
                "{name}: sensors imported from libsurvive's CONFIG ({})",
                source.display()
            ),
        )?;
        let poses = poses_csv(dev, &decoded)?;
        files.push((
            crate::io::recording::sidecar_path(&lhs),
            serde_json::to_vec_pretty(&sidecar)?,
        ));
        files.push((lhs, bytes));
        files.push((out.join(format!("{name}.frame.toml")), frame_text.into_bytes()));
        files.push((out.join(format!("{name}.libsurvive.csv")), poses.into_bytes()));
        devices.push(ImportedDevice {
            name: name.to_string(),
            pulses: dev.pulses.len(),
            sensors: frame.sensors.len(),
            poses: dev.poses.len(),
            angles_matched: matched,
            angles: dev.angles.len(),
            steps_back: dev.steps_back,
            wraps: dev.wraps,
        });
    }
    let mut stations = Vec::new();
    let mut slot_of: HashMap<u8, Slot> = HashMap::new();
    for (&lh, v) in &votes {
        let slot = if v[1] > v[0] { Slot::Second } else { Slot::First };
        if v[0] + v[1] > 0 {
            slot_of.insert(lh, slot);
            stations.push((lh, slot, ids[slot.index()]));
        }
    }
    if !rec.stations.is_empty() {
        let spec = stations_of(rec, &slot_of, &ids)?;
        let text = crate::io::stations_file::to_toml(
            &spec,
            &format!(
                "Base stations from libsurvive's LH_POSE ({}), in libsurvive's world frame W;\n\
                 R_WC = R_LH·diag(-1, 1, -1) (libsurvive's lighthouse frame is frame C with x and z negated)",
                source.display()
            ),
        )?;
        files.push((out.join("stations.toml"), text.into_bytes()));
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let staged: Vec<(&PathBuf, &[u8])> = files.iter().map(|(p, b)| (p, b.as_slice())).collect();
    atomic::write_set(&staged)?;
    Ok(ImportSummary {
        devices,
        stations,
        counts: rec.counts.clone(),
        files: files.into_iter().map(|(p, _)| p).collect(),
    })
}

/// How many of the device's libsurvive angles match one of our hits (same raw channel, same
/// rise tick, same axis), and per libsurvive station index the votes for each of our slots.
fn slot_votes(dev: &Device, decoded: &Decoded) -> (usize, BTreeMap<u8, [usize; 2]>) {
    let mut votes: BTreeMap<u8, [usize; 2]> = BTreeMap::new();
    let Some(map) = dev.channel_map() else {
        return (0, votes);
    };
    let hz = decoded.clock_hz;
    let ours: HashMap<(u8, u32), (usize, lighthouse_lh1::Axis)> = decoded
        .hits
        .iter()
        .map(|h| {
            let rise = decoded.origin as f64 + h.time * hz - h.width * hz / 2.0;
            ((h.channel, rise.round() as u64 as u32), (h.slot.index(), h.axis))
        })
        .collect();
    let mut matched = 0;
    for a in &dev.angles {
        let Some(&channel) = map.get(a.sensor as usize) else {
            continue;
        };
        if let Some(&(slot, axis)) = ours.get(&(channel, a.rise as u32)) {
            if axis.index() == a.axis as usize {
                matched += 1;
                votes.entry(a.lh).or_default()[slot] += 1;
            }
        }
    }
    (matched, votes)
}

/// The device's sensors as a frame file: model index k is raw channel `channelMap[k]` at
/// `modelPoints[k]` facing `modelNormals[k]`.
// `.into()`: the schema's point and rotation types convert from arrays (they are arrays today).
#[allow(clippy::useless_conversion)]
fn frame_of(name: &str, dev: &Device) -> Result<FrameSpec> {
    let cfg = dev
        .config
        .as_ref()
        .with_context(|| format!("device {name}: no CONFIG record (its sensor positions are in it)"))?;
    let lc = &cfg["lighthouse_config"];
    let map = dev
        .channel_map()
        .with_context(|| format!("device {name}: CONFIG has no lighthouse_config.channelMap"))?;
    let points = vec3s(&lc["modelPoints"]).with_context(|| format!("device {name}: bad modelPoints"))?;
    let normals = vec3s(&lc["modelNormals"]).ok();
    if points.len() != map.len() {
        bail!(
            "device {name}: {} modelPoints but {} channelMap entries",
            points.len(),
            map.len()
        );
    }
    let sensors = map
        .iter()
        .zip(&points)
        .enumerate()
        .map(|(k, (&channel, p))| {
            let normal = normals.as_ref().and_then(|n| n.get(k)).map(|n| {
                // libsurvive's normals are unit to ~1e-7; made exact once (and kept as they are
                // when already unit, so an export and import round trip is exact).
                let v = Vector3::from(*n);
                let v = if (v.norm() - 1.0).abs() > 1e-12 && v.norm() > 0.0 {
                    v / v.norm()
                } else {
                    v
                };
                [v.x, v.y, v.z]
            });
            SensorSpec {
                channel,
                name: Some(format!("m{k}")),
                position: (*p).into(),
                design: None,
                normal: normal.map(Into::into),
            }
        })
        .collect();
    let frame = FrameSpec {
        name: Some(name.to_string()),
        sensors,
        legs: vec![],
        distances: vec![],
    };
    frame
        .validate_object()
        .with_context(|| format!("device {name}: its CONFIG does not make a frame"))?;
    Ok(frame)
}

fn vec3s(v: &serde_json::Value) -> Result<Vec<[f64; 3]>> {
    v.as_array()
        .context("not an array")?
        .iter()
        .map(|p| {
            let a = p.as_array().filter(|a| a.len() == 3).context("not [x, y, z]")?;
            let f = |i: usize| a[i].as_f64().filter(|x| x.is_finite()).context("not a number");
            Ok([f(0)?, f(1)?, f(2)?])
        })
        .collect()
}

/// The `head` frame in frame B, from the device's CONFIG.
fn head_in_b(dev: &Device) -> Option<(Rotation3<f64>, Vector3<f64>)> {
    let head = dev.config.as_ref()?.get("head")?;
    let v = |k: &str| {
        vec3s(&serde_json::Value::Array(vec![head.get(k)?.clone()]))
            .ok()
            .map(|v| Vector3::from(v[0]))
    };
    let (x, z, p) = (v("plus_x")?, v("plus_z")?, v("position")?);
    let y = z.cross(&x);
    let m = Matrix3::from_columns(&[x, y, z]);
    // The block's axes are rounded: the nearest rotation.
    Some((Rotation3::from_matrix(&m), p))
}

fn rotation_of(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// libsurvive's poses of the device as track rows (`time,x,y,z,qw,qx,qy,qz,stations,sensors,rms`)
/// of frame B in W; `stations`, `sensors` and `rms` are empty (libsurvive does not say).
fn poses_csv(dev: &Device, decoded: &Decoded) -> Result<String> {
    if dev.poses.is_empty() {
        return Ok(track_csv::to_csv(&[]));
    }
    let Some((r_bh, t_bh)) = head_in_b(dev) else {
        bail!("the device has POSE records but its CONFIG has no head block to place them in frame B");
    };
    let clock = wall_to_tick(dev)
        .context("too few raw pulses to put libsurvive's poses on the recording's time base")?;
    let r_hb = UnitQuaternion::from_rotation_matrix(&r_bh).inverse();
    let rows: Vec<TrackRow> = dev
        .poses
        .iter()
        .map(|p| {
            let (r_wb, t_wb) = b_in_w(p, &r_hb, &t_bh);
            let tick = clock.0 + clock.1 * p.time;
            let q = r_wb.quaternion();
            TrackRow {
                time: (tick - decoded.origin as f64) / DEVICE_CLOCK_HZ as f64,
                position: [t_wb.x, t_wb.y, t_wb.z],
                quaternion: [q.w, q.i, q.j, q.k],
                stations: String::new(),
                sensors: None,
                rms: None,
            }
        })
        .collect();
    Ok(track_csv::to_csv(&rows))
}

/// The pose of frame B in W from libsurvive's pose of the head frame.
fn b_in_w(p: &Pose7, r_hb: &UnitQuaternion<f64>, t_bh: &Vector3<f64>) -> (UnitQuaternion<f64>, Vector3<f64>) {
    let r_wh = rotation_of(&p.quaternion);
    let r_wb = r_wh * r_hb;
    let t_wb = Vector3::from(p.position) - r_wb * t_bh;
    (r_wb, t_wb)
}

/// A line `tick = a + b·wall` through the device's (receive time, rise tick) pairs, refitted
/// without the pairs more than three robust σ off (pulses buffered before they were printed).
fn wall_to_tick(dev: &Device) -> Option<(f64, f64)> {
    let pairs: Vec<(f64, f64)> = dev.pulses.iter().map(|p| (p.time, p.rise as f64)).collect();
    if pairs.len() < 10 {
        return None;
    }
    let fit = |pts: &[(f64, f64)]| -> Option<(f64, f64)> {
        let n = pts.len() as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
        let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
            (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx) * (p.0 - mx))
        });
        (sxx > 0.0).then(|| {
            let b = sxy / sxx;
            (my - b * mx, b)
        })
    };
    let (a, b) = fit(&pairs)?;
    let mut res: Vec<f64> = pairs.iter().map(|p| (p.1 - a - b * p.0).abs()).collect();
    res.sort_by(f64::total_cmp);
    let mad = res[res.len() / 2].max(1.0);
    let kept: Vec<(f64, f64)> = pairs
        .iter()
        .copied()
        .filter(|p| (p.1 - a - b * p.0).abs() <= 3.0 * 1.4826 * mad)
        .collect();
    fit(&kept)
}

/// `stations.toml` from libsurvive's `LH_POSE` records, with our slots and ids.
#[allow(clippy::useless_conversion)]
fn stations_of(rec: &Recording, slot_of: &HashMap<u8, Slot>, ids: &[Option<u32>; 2]) -> Result<StationsSpec> {
    let flip = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
    let mut stations = Vec::new();
    for (lh, pose) in &rec.stations {
        let Some(&slot) = slot_of.get(lh) else {
            bail!(
                "libsurvive's base station {lh} has a pose (LH_POSE) but none of its angles matched our \
                 decoding: cannot tell which slot it is"
            );
        };
        let r_wc = rotation_of(&pose.quaternion).to_rotation_matrix().into_inner() * flip;
        let rows = [0, 1, 2].map(|i| [r_wc[(i, 0)], r_wc[(i, 1)], r_wc[(i, 2)]]);
        stations.push(StationSpec {
            slot,
            id: ids[slot.index()],
            origin: pose.position.into(),
            rotation: rows.into(),
            fcal: None,
        });
    }
    stations.sort_by_key(|s| s.slot);
    let spec = StationsSpec { stations };
    spec.validate().context("libsurvive's base-station poses")?;
    Ok(spec)
}

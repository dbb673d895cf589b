//! The base stations: where they stand, what they broadcast, when they flash.

use lighthouse_lh1::{ootx, BaseStationInfo, WINDOW_S};
use nalgebra::{Matrix3, Vector3};
use rand::Rng;

use crate::error::SimError;
use crate::rng::{stream, Stream};
use crate::scene::Scene;

/// Flash delay of a slave station after the master when the scene does not say: 20,000 ticks
/// at 48 MHz (417 µs), the median of a real A/B recording (p1–p99 19,600–20,430 ticks;
/// `shared/spec/lighthouse-v1.md`, "Two base stations").
pub const DEFAULT_SYNC_DELAY: f64 = 20_000.0 / lighthouse_lh1::SYNC_CLOCK_HZ;

/// One base station in the table (world) frame.
#[derive(Clone, Debug)]
pub struct Station {
    /// What it sends over OOTX. `info.fcal` holds the values after the half-precision
    /// rounding of the payload, so the host's correction is the exact inverse of the
    /// distortion applied here.
    pub info: BaseStationInfo,
    /// Origin of frame C in the table frame.
    pub position: Vector3<f64>,
    /// Rows are the axes of frame C in the table frame: `p_C = R (p_W − position)`.
    pub rotation: Matrix3<f64>,
    /// Window length (sync to sync) in world seconds: the master's rotor clock sets it, a
    /// slave on a sync cable follows the master.
    pub window: f64,
    /// Flash delay after the master's flash (0 for the master).
    pub delay: f64,
    /// The OOTX bit stream of one frame; the station repeats it back to back.
    pub ootx_bits: Vec<bool>,
}

impl Station {
    /// A point of the table frame in frame C.
    pub fn to_c(&self, p_w: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * (p_w - self.position)
    }

    /// A direction of the table frame in frame C.
    pub fn dir_to_c(&self, v_w: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * v_w
    }
}

/// The stations of a scene, built deterministically from the seed.
pub fn build_stations(scene: &Scene, seed: u64) -> Result<Vec<Station>, SimError> {
    let mut rng = stream(seed, Stream::Stations, 0);
    // The swivel anchor, or a free path's centre.
    let anchor = Vector3::from(scene.reference_point());
    let master_window = WINDOW_S / (1.0 + scene.stations[0].clock_ppm * 1e-6);
    let mut out = Vec::with_capacity(scene.stations.len());
    for (i, s) in scene.stations.iter().enumerate() {
        let drawn_id: u32 = rng.gen();
        let az = s.azimuth_deg.to_radians();
        let position = anchor + Vector3::new(s.distance * az.cos(), s.distance * az.sin(), s.height);
        let target = s.look_at.map(Vector3::from).unwrap_or(anchor);
        let rotation = look_at(&position, &target, s.roll_deg.to_radians())
            .ok_or_else(|| SimError::Scene(format!("station {i} looks straight up or down, or at itself")))?;
        let wanted = BaseStationInfo {
            fw_version: s.fw_version,
            id: s.id.unwrap_or(drawn_id),
            fcal: s.fcal.into(),
            sys_unlock_count: 0,
            hw_version: s.hw_version,
            accel_dir: accel_dir(&rotation),
            mode_current: if scene.stations.len() == 1 { 0 } else { i as u8 + 1 },
            sys_faults: 0,
        };
        let payload = wanted.to_payload();
        let info = BaseStationInfo::from_payload(&payload)
            .map_err(|e| SimError::Scene(format!("station {i} info block does not round-trip: {e}")))?;
        let delay = if i == 0 {
            0.0
        } else {
            s.sync_delay.unwrap_or(DEFAULT_SYNC_DELAY * i as f64)
        };
        out.push(Station {
            info,
            position,
            rotation,
            window: master_window,
            delay,
            ootx_bits: ootx::encode_frame(&payload),
        });
    }
    Ok(out)
}

/// Frame C of a station at `position` whose front face (+z) aims at `target`, with +y as
/// close to the table's up as the aim allows (a station standing upright), then rolled.
fn look_at(position: &Vector3<f64>, target: &Vector3<f64>, roll: f64) -> Option<Matrix3<f64>> {
    let z = (target - position).try_normalize(1e-9)?;
    let up = Vector3::z();
    if z.dot(&up).abs() > 0.999 {
        return None;
    }
    let y = (up - z * z.dot(&up)).normalize();
    let x = y.cross(&z);
    let (sr, cr) = roll.sin_cos();
    let xr = x * cr + y * sr;
    let yr = y * cr - x * sr;
    Some(Matrix3::from_rows(&[
        xr.transpose(),
        yr.transpose(),
        z.transpose(),
    ]))
}

/// The accelerometer's view of gravity in frame C, as the info block's three signed bytes.
fn accel_dir(rotation: &Matrix3<f64>) -> [i8; 3] {
    let g = rotation * Vector3::z();
    [0, 1, 2].map(|k| (g[k] * 127.0).round().clamp(-127.0, 127.0) as i8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_is_a_rotation_aiming_at_the_target() {
        let p = Vector3::new(0.1, -0.85, 0.5);
        let t = Vector3::new(0.0, 0.0, 0.0);
        let r = look_at(&p, &t, 0.05).unwrap();
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        let tc = r * (t - p);
        assert!(tc.x.abs() < 1e-12 && tc.y.abs() < 1e-12 && tc.z > 0.0);
        let r0 = look_at(&p, &t, 0.0).unwrap();
        // Unrolled: frame C's y axis points up, its x axis is horizontal.
        assert!(r0.row(1)[2] > 0.0 && r0.row(0)[2].abs() < 1e-12);
        assert!(look_at(&p, &p, 0.0).is_none());
    }
}

//! The angle measurement model, written once for the filter, the joint pose and the survey.
//!
//! A sensor at `s_B` on an object at `(R_WB, p_WB)` is at `x_C = R_WCᵀ·(R_WB·s_B + p_WB − o)` in
//! a station's frame C; its ideal angles are `a0 = atan2(x, z)`, `a1 = atan2(y, z)`, and the
//! station reports `Fcal::distort([a0, a1])`. Solvers need one axis at a time (every sweep
//! angle is its own measurement), so the model returns one angle and its gradient.
//!
//! The Jacobian is analytic and chained, never differenced:
//!
//! ```text
//! ∂m/∂x_C = J_fcal[axis][0]·(z, 0, −x)/(x² + z²) + J_fcal[axis][1]·(0, z, −y)/(y² + z²)
//! ∂m/∂δp  = R_WC·∂m/∂x_C                    (δp: the object's position error in W)
//! ∂m/∂δθ  = s_B × (R_WBᵀ·∂m/∂δp)            (R_WB = R̂·exp([δθ]×), body frame)
//! ∂m/∂δo  = −∂m/∂δp                          (the station's origin)
//! ∂m/∂δφ  = ∂m/∂x_C × x_C                   (R_WC = R̂·exp([δφ]×), the station's frame)
//! ```
//!
//! with `J_fcal` from `Fcal::distort_with_jacobian` (∂measured/∂ideal). The factory calibration
//! is not small enough to be left out of the Jacobian: its phase terms shift angles by 23–62
//! mrad, and its tilt and curve terms couple the axes (∂m0/∂a1 ≈ tilt0 ≈ 10 mrad).
//!
//! Callers pass the sensor relative to whatever point they move the object about; the
//! rotation gradient is about that point (`s_B` above is the lever arm).

use super::Station;
use crate::frames::{BToW, Direction, Point, B, C, W};
use lighthouse_lh1::{Axis, Fcal};
use nalgebra::{Rotation3, Vector3};

/// One predicted angle and its gradient with respect to the object's error state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleJacobian {
    /// The measured angle the model predicts, radians.
    pub angle: f64,
    /// `∂m/∂δp`, the object's position error in W.
    pub d_position: Vector3<f64>,
    /// `∂m/∂δθ`, the object's rotation error in its own frame (`R = R̂·exp([δθ]×)`).
    pub d_rotation: Vector3<f64>,
}

/// [`AngleJacobian`] and the gradient with respect to the station's pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationJacobian {
    pub object: AngleJacobian,
    /// `∂m/∂δo`, the station's origin error in W.
    pub d_origin: Vector3<f64>,
    /// `∂m/∂δφ`, the station's rotation error in its own frame (`R_WC = R̂·exp([δφ]×)`).
    pub d_station_rotation: Vector3<f64>,
}

/// The measured angle of `axis` for a point `x_C` of the station's frame C and its gradient
/// `∂m/∂x_C`; `None` behind the station (`z ≤ 0`, where the angles are not the sweep's).
#[inline]
pub fn angle_in_station(fcal: Option<&Fcal>, x_c: &Point<C>, axis: Axis) -> Option<(f64, Vector3<f64>)> {
    let (x, y, z) = (x_c.x(), x_c.y(), x_c.z());
    if !(z > 0.0 && z.is_finite() && x.is_finite() && y.is_finite()) {
        return None;
    }
    let (rxz, ryz) = (1.0 / (x * x + z * z), 1.0 / (y * y + z * z));
    let d0 = Vector3::new(z * rxz, 0.0, -x * rxz);
    let d1 = Vector3::new(0.0, z * ryz, -y * ryz);
    // z > 0, so atan2(x, z) = atan(x/z) (to an ulp, at a third of atan2's cost).
    match fcal {
        None => Some(match axis {
            Axis::Theta => ((x / z).atan(), d0),
            Axis::Phi => ((y / z).atan(), d1),
        }),
        Some(f) => {
            let (m, [j0, j1]) = f.distort_axis([x / z, y / z], axis.index());
            Some((m, d0 * j0 + d1 * j1))
        }
    }
}

/// The measured angle of `axis` for a point of W.
pub fn angle_of_point(station: &Station, p_w: &Point<W>, axis: Axis) -> Option<f64> {
    angle_in_station(station.fcal.as_ref(), &station.to_station(p_w), axis).map(|(m, _)| m)
}

/// The measured angle of `axis` for the sensor at `sensor` (frame B) on an object at `pose`.
pub fn predict_angle(station: &Station, pose: &BToW, sensor: &Point<B>, axis: Axis) -> Option<f64> {
    angle_of_point(station, &pose.transform(sensor), axis)
}

/// [`predict_angle`] and its gradient with respect to the object's error state.
#[inline]
pub fn predict_angle_with_jacobian(
    station: &Station,
    pose: &BToW,
    sensor: &Point<B>,
    axis: Axis,
) -> Option<AngleJacobian> {
    jacobian_of_pose(station, pose, sensor, axis).map(|(j, _, _)| j)
}

/// [`jacobian_at`] for an object at `pose`, with the sensor's point in C and the angle's
/// gradient there (what the station's Jacobian is made of).
#[inline]
fn jacobian_of_pose(
    station: &Station,
    pose: &BToW,
    sensor: &Point<B>,
    axis: Axis,
) -> Option<(AngleJacobian, Vector3<f64>, Vector3<f64>)> {
    let lever_w = pose.matrix() * sensor.coords;
    jacobian_at(
        station,
        pose.rotation.rotation3(),
        &lever_w,
        &pose.translation,
        &sensor.coords,
        axis,
    )
}

/// The same with `R_WB·s_B` already computed (`lever_w`): the hot path of the filter and the
/// joint pose, on their own `Rotation3` and lever arms (their state is not a pose until one is
/// asked for).
#[inline]
pub(crate) fn jacobian_at(
    station: &Station,
    rotation: &Rotation3<f64>,
    lever_w: &Vector3<f64>,
    position: &Vector3<f64>,
    sensor: &Vector3<f64>,
    axis: Axis,
) -> Option<(AngleJacobian, Vector3<f64>, Vector3<f64>)> {
    let x_c = station.to_station(&Point::from_coords(lever_w + position));
    let (angle, g_c) = angle_in_station(station.fcal.as_ref(), &x_c, axis)?;
    let d_position = station.pose.matrix() * g_c;
    let d_rotation = sensor.cross(&rotation.inverse_transform_vector(&d_position));
    Some((
        AngleJacobian {
            angle,
            d_position,
            d_rotation,
        },
        x_c.coords,
        g_c,
    ))
}

/// [`predict_angle`] and its gradient with respect to the object's and the station's error
/// states (the survey's residual).
pub fn predict_angle_with_station_jacobian(
    station: &Station,
    pose: &BToW,
    sensor: &Point<B>,
    axis: Axis,
) -> Option<StationJacobian> {
    let (object, x_c, g_c) = jacobian_of_pose(station, pose, sensor, axis)?;
    Some(StationJacobian {
        d_origin: -object.d_position,
        d_station_rotation: g_c.cross(&x_c),
        object,
    })
}

/// Smallest cosine, between a sensor's normal and the direction to a station, at which the
/// sensor is taken to see the station. Photodiodes behind a diffuser see to about 80° off
/// their normal; the callers decide, [`DEFAULT_FACING_COSINE`] is the plain half-space.
pub const DEFAULT_FACING_COSINE: f64 = 0.0;

/// The cosine of the angle between the sensor's normal and the direction from the sensor to
/// the station's origin; 1 when facing it, negative when the normal points away (such a sensor
/// sees nothing of that station). The normal's length does not matter (one read from a file is
/// not checked to be unit, `crate::frames`).
pub fn facing_cosine(station: &Station, pose: &BToW, sensor: &Point<B>, normal: &Direction<B>) -> f64 {
    let to_station = station.pose.origin() - pose.transform(sensor);
    let n = pose.rotate(normal).coords;
    let d = to_station.norm() * n.norm();
    if d > 0.0 {
        to_station.dot(&n) / d
    } else {
        -1.0
    }
}

/// Whether the sensor faces the station at least as squarely as `min_cosine`.
pub fn is_facing(
    station: &Station,
    pose: &BToW,
    sensor: &Point<B>,
    normal: &Direction<B>,
    min_cosine: f64,
) -> bool {
    facing_cosine(station, pose, sensor, normal) > min_cosine
}

//! Planar pose start: IPPE (Collins & Bartoli, "Infinitesimal Plane-Based Pose Estimation",
//! IJCV 2014).
//!
//! IPPE works on plane coordinates: the sensors are first expressed in their own principal
//! frame (centroid origin, plane z = 0). Given sensors off z = 0 directly, IPPE-style solvers
//! return wrong poses (`shared/notes/geometry.md`). It yields the two poses that a plane's
//! homography cannot tell apart to first order (the "flip"); the caller refines both and keeps
//! the one with the smaller reprojection error.

use super::{homography, principal_frame, BToC, PoseError};
use crate::frames::{Point, B};
use crate::image::ImagePoint;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// The two IPPE rotations of the plane frame (plane z = 0) from the homography's Jacobian `j`
/// at the plane origin, whose image is `v`.
fn decompose(v: &Vector2<f64>, j: &Matrix2<f64>) -> Option<[Matrix3<f64>; 2]> {
    // R_v turns the optical axis onto the ray through v.
    let t = v.norm();
    let rv = if t < 1e-300 {
        Matrix3::identity()
    } else {
        let s = (v.norm_squared() + 1.0).sqrt();
        let costh = 1.0 / s;
        let sinth = (1.0 - 1.0 / (s * s)).max(0.0).sqrt();
        let k = Matrix3::new(0.0, 0.0, v.x, 0.0, 0.0, v.y, -v.x, -v.y, 0.0) / t;
        Matrix3::identity() + k * sinth + k * k * (1.0 - costh)
    };
    // B = [I₂ | −v] · R_v[:, 0..2]
    let b = Matrix2::new(
        rv[(0, 0)] - v.x * rv[(2, 0)],
        rv[(0, 1)] - v.x * rv[(2, 1)],
        rv[(1, 0)] - v.y * rv[(2, 0)],
        rv[(1, 1)] - v.y * rv[(2, 1)],
    );
    let a = b.try_inverse()? * j;
    let aat = a * a.transpose();
    let gamma = (0.5
        * (aat[(0, 0)]
            + aat[(1, 1)]
            + ((aat[(0, 0)] - aat[(1, 1)]).powi(2) + 4.0 * aat[(0, 1)].powi(2)).sqrt()))
    .sqrt();
    if !(gamma > 0.0 && gamma.is_finite()) {
        return None;
    }
    let r22 = a / gamma;
    let h = Matrix2::identity() - r22.transpose() * r22;
    let mut bb = Vector2::new(h[(0, 0)].max(0.0).sqrt(), h[(1, 1)].max(0.0).sqrt());
    if h[(0, 1)] < 0.0 {
        bb.y = -bb.y;
    }
    let d = Vector3::new(r22[(0, 0)], r22[(1, 0)], bb.x).cross(&Vector3::new(r22[(0, 1)], r22[(1, 1)], bb.y));
    let (c, a3) = (Vector2::new(d.x, d.y), d.z);
    let m1 = Matrix3::new(
        r22[(0, 0)],
        r22[(0, 1)],
        c.x,
        r22[(1, 0)],
        r22[(1, 1)],
        c.y,
        bb.x,
        bb.y,
        a3,
    );
    let m2 = Matrix3::new(
        r22[(0, 0)],
        r22[(0, 1)],
        -c.x,
        r22[(1, 0)],
        r22[(1, 1)],
        -c.y,
        -bb.x,
        -bb.y,
        a3,
    );
    Some([rv * m1, rv * m2])
}

/// Least-squares translation for a known rotation: `u (r₃·s + t_z) = r₁·s + t_x`, etc. is linear
/// in `t`.
///
/// Out of line: inlined into [`candidates_in`] (its only caller) it made the compiler build the
/// two candidates on the stack and copy them out, a net loss measured on the pose bench.
#[inline(never)]
pub(crate) fn translation_for(
    rotation: &Matrix3<f64>,
    object: &[Point<B>],
    image: &[ImagePoint],
) -> Option<Vector3<f64>> {
    // Rows `(1, 0, −x)` and `(0, 1, −y)` per sensor: `AᵀA` has four distinct sums, kept as
    // such rather than as two 3×3 outer products per sensor.
    let (mut sx, mut sy, mut s2) = (0.0, 0.0, 0.0);
    let mut atb = Vector3::zeros();
    for (s, m) in object.iter().zip(image) {
        let q = rotation * s.coords;
        let (e1, e2) = (m.x * q.z - q.x, m.y * q.z - q.y);
        atb += Vector3::new(e1, e2, -(m.x * e1) - m.y * e2);
        sx += m.x;
        sy += m.y;
        s2 += m.x * m.x + m.y * m.y;
    }
    let n = object.len() as f64;
    let ata = Matrix3::new(n, 0.0, -sx, 0.0, n, -sy, -sx, -sy, s2);
    ata.try_inverse().map(|inv| inv * atb)
}

/// Both IPPE poses of frame B for sensors that lie (nearly) in a plane; at least four sensors.
/// Sensors slightly off the plane are projected onto it for the start only.
pub fn candidates(object: &[Point<B>], image: &[ImagePoint]) -> Result<[BToC; 2], PoseError> {
    candidates_in(object, image, &principal_frame(object))
}

/// [`candidates`] with the sensors' principal frame (centroid, axes, extents) already known.
pub(crate) fn candidates_in(
    object: &[Point<B>],
    image: &[ImagePoint],
    frame: &(Vector3<f64>, Matrix3<f64>, Vector3<f64>),
) -> Result<[BToC; 2], PoseError> {
    if object.len() < 4 {
        return Err(PoseError::TooFewPoints(object.len()));
    }
    let (c, e) = (frame.0, frame.1);
    let et = e.transpose();
    let h =
        homography::fit_with(image, |i| (et * (object[i].coords - c)).xy()).ok_or(PoseError::Degenerate)?;
    // With H₃₃ = 1 the plane origin images at (h₁₃, h₂₃) and the Jacobian there is
    // J_ab = h_ab − h_3b h_a3.
    let v = Vector2::new(h[(0, 2)], h[(1, 2)]);
    let j = Matrix2::new(
        h[(0, 0)] - h[(2, 0)] * h[(0, 2)],
        h[(0, 1)] - h[(2, 1)] * h[(0, 2)],
        h[(1, 0)] - h[(2, 0)] * h[(1, 2)],
        h[(1, 1)] - h[(2, 1)] * h[(1, 2)],
    );
    let rots = decompose(&v, &j).ok_or(PoseError::Degenerate)?;
    let mut out = [BToC::identity(); 2];
    for (k, rp) in rots.iter().enumerate() {
        // Plane frame P: s = c + E (q, 0); so s_C = R_p Eᵀ (s − c) + t_p = R s + T.
        let r = rp * et;
        let t = translation_for(&r, object, image).ok_or(PoseError::Degenerate)?;
        // Products of rotations: rotations to rounding.
        out[k] = BToC::from_matrix_unchecked(r, t);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::testdata::*;
    use crate::so3;

    #[test]
    fn one_candidate_is_the_exact_pose_for_sensors_off_z0() {
        let mut rng = Lcg(17);
        let object = square_frame(); // the plane is z = 0.035, not z = 0
        for _ in 0..100 {
            let truth = random_pose(&mut rng);
            let image = images(&truth, &object);
            let c = candidates(&object, &image).unwrap();
            for p in &c {
                assert!(so3::is_rotation(p.matrix(), 1e-12));
            }
            let best = c
                .iter()
                .map(|p| pose_error(p, &truth))
                .fold(f64::INFINITY, f64::min);
            assert!(best < 1e-9, "{best}");
        }
    }
}

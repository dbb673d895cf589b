//! A circle in space from its perspective image (the seed paper, appendix B and equation 6).
//!
//! A circle's image determines the circle up to its size: every circle of the cone through the
//! lighthouse and the ellipse has its centre on one ray (two, in fact: the two planes that cut
//! the cone in circles), at a distance proportional to its radius. The paper's trick is that
//! one sensor swivelled about different legs traces circles with the *same* centre (the anchor
//! point, raised by the sensor's height), so the radius ratios follow from the distances of the
//! unit-circle centres alone: `ρ_ij = ‖ucc_i,max‖ / ‖ucc_ij‖` — with no need to know which of
//! the two solutions is the physical one, because both have the same `‖ucc‖`.
//!
//! Formulas: `shared/notes/geometry.md` (verified against Safaee-Rad et al. 1992, Kanatani & Liu
//! 1993, Chen et al. 2004).

use crate::conic::{Conic, ConicKind};
use crate::frames::{Direction, Point, C};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// The unit circle whose image is a given ellipse: both solutions (σ = +1, −1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitCircle {
    /// Centres of the unit circle, σ = +1 and σ = −1 (image z = 1 ahead).
    pub centres: [Point<C>; 2],
    /// Unit normals of its plane, σ = +1 and σ = −1.
    pub normals: [Direction<C>; 2],
    /// `‖centre‖`, the same for both: inversely proportional to the true circle's radius.
    pub centre_distance: f64,
    /// Distance of the circle's plane from the lighthouse (`n·C`, the same for both).
    pub plane_distance: f64,
    /// The sorted eigenvalues `λ1 ≥ λ2 > 0 > λ3` of the normalised conic matrix.
    pub eigenvalues: [f64; 3],
}

/// Why a conic is not the image of a circle in front of the lighthouse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CircleError {
    #[error("the conic is a {0:?}, not an ellipse: no circle in front of the lighthouse has this image")]
    NotAnEllipse(ConicKind),
    #[error("the conic's eigenvalues {0:?} lack the signs + + −")]
    BadSignature([f64; 3]),
    #[error("no radius ratios without circles")]
    Empty,
    #[error("unit-circle distance {0} is not a positive number")]
    BadDistance(f64),
}

/// The unit circle of the conic `(tan θ, tan φ, 1) Q (…)ᵀ = 0` (notes/geometry.md).
pub fn unit_circle(conic: &Conic) -> Result<UnitCircle, CircleError> {
    // A hyperbola has the same eigenvalue signs (the image of a circle that crosses the
    // lighthouse's plane z = 0), so the affine type is checked first.
    match conic.kind() {
        ConicKind::Ellipse => {}
        k => return Err(CircleError::NotAnEllipse(k)),
    }
    let mut q: Matrix3<f64> = conic.matrix();
    q /= q.norm();
    if q.determinant() > 0.0 {
        q = -q;
    }
    let eig = SymmetricEigen::new(q);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let [l1, l2, l3] = idx.map(|i| eig.eigenvalues[i]);
    if !(l2 > 0.0 && l3 < 0.0 && l1.is_finite()) {
        return Err(CircleError::BadSignature([l1, l2, l3]));
    }
    let e1: Vector3<f64> = eig.eigenvectors.column(idx[0]).into_owned();
    let mut e3: Vector3<f64> = eig.eigenvectors.column(idx[2]).into_owned();
    if e3.z < 0.0 {
        e3 = -e3;
    }
    let s = l1 - l3;
    let alpha = ((l1 - l2).max(0.0) / s).sqrt();
    let beta = ((l2 - l3) / s).sqrt();
    let k = 1.0 / (-l1 * l3).sqrt();
    let centre = |sigma: f64| Point::from_coords(k * (sigma * alpha * l3 * e1 + beta * l1 * e3));
    // α² + β² = 1 and e1 ⊥ e3: a unit vector.
    let normal = |sigma: f64| Direction::new_unchecked(sigma * alpha * e1 + beta * e3);
    let centres = [centre(1.0), centre(-1.0)];
    Ok(UnitCircle {
        centres,
        normals: [normal(1.0), normal(-1.0)],
        centre_distance: k * (alpha * alpha * l3 * l3 + beta * beta * l1 * l1).sqrt(),
        plane_distance: k * l2,
        eigenvalues: [l1, l2, l3],
    })
}

/// Radius ratios of one sensor's circles about several legs (equation 6).
#[derive(Debug, Clone, PartialEq)]
pub struct RadiusRatios {
    /// `ρ_j = r_j / r_max`, in the order of the input; 1 at `max`.
    pub ratios: Vec<f64>,
    /// Index of the largest circle (the smallest unit-circle distance).
    pub max: usize,
}

/// `ρ_j = ‖ucc_max‖ / ‖ucc_j‖` from the unit-circle centre distances of one sensor.
pub fn radius_ratios(centre_distances: &[f64]) -> Result<RadiusRatios, CircleError> {
    if centre_distances.is_empty() {
        return Err(CircleError::Empty);
    }
    if let Some(&d) = centre_distances.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
        return Err(CircleError::BadDistance(d));
    }
    let (max, &dmin) = centre_distances
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    Ok(RadiusRatios {
        ratios: centre_distances.iter().map(|d| dmin / d).collect(),
        max,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::{fit_scatter, fit_svd};
    use crate::image::ImagePoint;

    /// A circle in space and its projection `(x/z, y/z)`.
    pub(crate) fn circle_image(
        centre: Vector3<f64>,
        normal: Vector3<f64>,
        r: f64,
        n: usize,
    ) -> Vec<ImagePoint> {
        let nrm = normal.normalize();
        let u = nrm.cross(&Vector3::new(0.3, 1.0, 0.2)).normalize();
        let w = nrm.cross(&u);
        (0..n)
            .map(|k| {
                let t = k as f64 * 2.0 * std::f64::consts::PI / n as f64;
                let p = centre + r * (t.cos() * u + t.sin() * w);
                ImagePoint::new(p.x / p.z, p.y / p.z)
            })
            .collect()
    }

    fn check(centre: Vector3<f64>, normal: Vector3<f64>, r: f64, tol: f64) {
        let pts = circle_image(centre, normal, r, 1000);
        for fit in [fit_svd(&pts).unwrap(), fit_scatter(&pts).unwrap()] {
            let uc = unit_circle(&fit.original()).unwrap();
            let errs: Vec<f64> = uc
                .centres
                .iter()
                .map(|c| (r * c.coords - centre).norm() / centre.norm())
                .collect();
            let (best, e) = if errs[0] < errs[1] {
                (0, errs[0])
            } else {
                (1, errs[1])
            };
            assert!(e < tol, "centre error {e:e} (both: {errs:?})");
            let n = normal.normalize();
            let nb = uc.normals[best].coords;
            let dn = (nb - n).norm().min((nb + n).norm());
            assert!(dn < tol * 10.0, "normal error {dn:e}");
            assert!((r * uc.centre_distance - centre.norm()).abs() / centre.norm() < tol);
            assert!((r * uc.plane_distance - n.dot(&centre).abs()).abs() / centre.norm() < tol);
        }
    }

    #[test]
    fn recovers_circle_centres_from_noise_free_images() {
        // The paper's geometry: a table 0.5 m below, 0.9 m ahead; radii from 5 to 33 cm.
        let up = Vector3::new(0.05, -0.9, 0.43);
        check(Vector3::new(-0.03, 0.01, 0.98), up, 0.33, 1e-12);
        check(Vector3::new(-0.03, 0.01, 0.98), up, 0.058, 1e-12);
        check(
            Vector3::new(0.2, -0.3, 1.5),
            Vector3::new(0.0, 0.0, 1.0),
            0.1,
            1e-12,
        );
        check(
            Vector3::new(0.1, 0.2, 1.0),
            Vector3::new(1.0, 0.2, 0.3),
            0.2,
            1e-12,
        );
    }

    #[test]
    fn ratios_are_radius_ratios_for_a_common_centre() {
        let c = Vector3::new(0.02, -0.05, 1.1);
        let n = Vector3::new(0.0, -0.9, 0.4);
        let radii = [0.06, 0.25, 0.33, 0.24];
        let d: Vec<f64> = radii
            .iter()
            .map(|&r| {
                unit_circle(&fit_svd(&circle_image(c, n, r, 500)).unwrap().original())
                    .unwrap()
                    .centre_distance
            })
            .collect();
        let rr = radius_ratios(&d).unwrap();
        assert_eq!(rr.max, 2);
        for (rho, r) in rr.ratios.iter().zip(radii) {
            assert!((rho - r / 0.33).abs() < 1e-12, "{rho} vs {}", r / 0.33);
        }
    }

    #[test]
    fn refuses_non_ellipses() {
        assert!(matches!(
            unit_circle(&Conic::new([1.0, 0.0, -1.0, 0.0, 0.0, -1.0])),
            Err(CircleError::NotAnEllipse(_))
        ));
        assert!(matches!(
            unit_circle(&Conic::new([1.0, 0.0, 1.0, 0.0, 0.0, 1.0])),
            Err(CircleError::NotAnEllipse(_))
        ));
        assert_eq!(radius_ratios(&[]), Err(CircleError::Empty));
        assert_eq!(radius_ratios(&[1.0, 0.0]), Err(CircleError::BadDistance(0.0)));
    }
}

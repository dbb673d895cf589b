//! The conic as a curve, apart from how it was fitted.
//!
//! Coefficients are kept at unit norm, so the tolerances of [`Conic::kind`] are relative. The
//! matrix form is appendix B's, which the circle-from-its-image step (`circle`) works on; the
//! Sampson distance is what the outlier test of [`super::robust`] measures; the centre, axes
//! and angle are for the reports, the plots and the size check of a fit.

use super::ConicError;
use crate::image::ImagePoint;
use nalgebra::{Matrix2, Matrix3, SymmetricEigen};

/// A conic `a1 x² + a2 xy + a3 y² + a4 x + a5 y + a6 = 0`, coefficients of unit norm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conic {
    pub coeffs: [f64; 6],
}

/// What kind of curve a conic is; only a real ellipse is the image of a circle in front of the
/// lighthouse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConicKind {
    Ellipse,
    /// An ellipse with no real points (`x² + y² + 1 = 0`).
    Imaginary,
    Hyperbola,
    Parabola,
    /// A pair of lines or a point.
    Degenerate,
}

/// Centre, semi-axes (major first) and orientation of the major axis (radians from x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    pub centre: ImagePoint,
    pub semi_axes: [f64; 2],
    pub angle: f64,
}

impl Conic {
    /// A conic from any non-zero coefficients (scaled to unit norm).
    pub fn new(coeffs: [f64; 6]) -> Conic {
        let n = coeffs.iter().map(|c| c * c).sum::<f64>().sqrt();
        Conic {
            coeffs: coeffs.map(|c| c / n),
        }
    }

    /// The symmetric matrix `Q` with `(x, y, 1) Q (x, y, 1)ᵀ` = the conic's value (eq. B.4).
    pub fn matrix(&self) -> Matrix3<f64> {
        let [a1, a2, a3, a4, a5, a6] = self.coeffs;
        Matrix3::new(
            a1,
            a2 / 2.0,
            a4 / 2.0,
            a2 / 2.0,
            a3,
            a5 / 2.0,
            a4 / 2.0,
            a5 / 2.0,
            a6,
        )
    }

    /// The conic of a symmetric matrix (its upper triangle is read).
    pub fn from_matrix(q: &Matrix3<f64>) -> Conic {
        Conic::new([
            q[(0, 0)],
            2.0 * q[(0, 1)],
            q[(1, 1)],
            2.0 * q[(0, 2)],
            2.0 * q[(1, 2)],
            q[(2, 2)],
        ])
    }

    /// The conic in the coordinates `p` where `p' = T p` were its coordinates: `Q = Tᵀ Q' T`.
    pub fn pulled_back(&self, t: &Matrix3<f64>) -> Conic {
        Conic::from_matrix(&(t.transpose() * self.matrix() * t))
    }

    /// The algebraic value at `(x, y)`.
    pub fn value(&self, x: f64, y: f64) -> f64 {
        let [a1, a2, a3, a4, a5, a6] = self.coeffs;
        a1 * x * x + a2 * x * y + a3 * y * y + a4 * x + a5 * y + a6
    }

    /// The signed Sampson distance of `(x, y)`: value over gradient norm, the first-order
    /// distance to the curve.
    pub fn sampson(&self, x: f64, y: f64) -> f64 {
        let [a1, a2, a3, a4, a5, _] = self.coeffs;
        let gx = 2.0 * a1 * x + a2 * y + a4;
        let gy = a2 * x + 2.0 * a3 * y + a5;
        self.value(x, y) / (gx * gx + gy * gy).sqrt()
    }

    /// Classifies the conic; `tol` is relative to the coefficients' norm.
    pub fn kind(&self) -> ConicKind {
        let q = self.matrix();
        let [a1, a2, a3, ..] = self.coeffs;
        let tol = 1e-12;
        let det = q.determinant();
        let disc = a2 * a2 - 4.0 * a1 * a3;
        if det.abs() < tol * tol {
            return ConicKind::Degenerate;
        }
        if disc.abs() < tol {
            ConicKind::Parabola
        } else if disc > 0.0 {
            ConicKind::Hyperbola
        } else if (a1 + a3) * det < 0.0 {
            ConicKind::Ellipse
        } else {
            ConicKind::Imaginary
        }
    }

    /// Centre, axes and orientation, if the conic is a real ellipse.
    pub fn ellipse(&self) -> Result<Ellipse, ConicError> {
        match self.kind() {
            ConicKind::Ellipse => {}
            k => return Err(ConicError::NotAnEllipse(k)),
        }
        let [a1, a2, a3, a4, a5, _] = self.coeffs;
        let a = Matrix2::new(a1, a2 / 2.0, a2 / 2.0, a3);
        let c = a
            .lu()
            .solve(&nalgebra::Vector2::new(-a4 / 2.0, -a5 / 2.0))
            .ok_or(ConicError::Degenerate)?;
        let f0 = self.value(c.x, c.y);
        let eig = SymmetricEigen::new(a);
        // (p − c)ᵀ A (p − c) = −f0: semi-axis k is sqrt(−f0 / λk); the major axis has the
        // eigenvalue of smaller magnitude.
        let (i_major, i_minor) = if eig.eigenvalues[0].abs() <= eig.eigenvalues[1].abs() {
            (0, 1)
        } else {
            (1, 0)
        };
        let semi = |i: usize| (-f0 / eig.eigenvalues[i]).sqrt();
        let v = eig.eigenvectors.column(i_major);
        let mut angle = v[1].atan2(v[0]);
        if angle > std::f64::consts::FRAC_PI_2 {
            angle -= std::f64::consts::PI;
        } else if angle <= -std::f64::consts::FRAC_PI_2 {
            angle += std::f64::consts::PI;
        }
        Ok(Ellipse {
            centre: ImagePoint::new(c.x, c.y),
            semi_axes: [semi(i_major), semi(i_minor)],
            angle,
        })
    }
}

impl Ellipse {
    /// The point at parameter `t` (radians) on the ellipse.
    pub fn point(&self, t: f64) -> ImagePoint {
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (self.semi_axes[0] * t.cos(), self.semi_axes[1] * t.sin());
        ImagePoint::new(self.centre.x + c * x - s * y, self.centre.y + s * x + c * y)
    }
}

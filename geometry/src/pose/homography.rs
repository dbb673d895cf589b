//! Plane-to-image homography by the normalised DLT, for the planar pose start.
//!
//! Both point sets are normalised (centred, scaled to RMS radius √2) before the 8×8 normal
//! equations are solved with `h₃₃ = 1`; without that the tangent-sized image coordinates and
//! metre-sized plane coordinates lose several digits. `h₃₃ = 1` is safe because the plane's
//! centroid, which the normalisation puts at the origin, images at a finite point.

use crate::image::ImagePoint;
use nalgebra::{Matrix3, Vector2};

/// The similarity `x ↦ k (x − mean)` bringing points to mean 0 and RMS radius √2.
#[derive(Clone, Copy)]
struct Normaliser {
    mean: Vector2<f64>,
    k: f64,
}

impl Normaliser {
    fn of(n: usize, point: impl Fn(usize) -> Vector2<f64>) -> Option<Normaliser> {
        let nf = n as f64;
        let mean = (0..n).map(&point).sum::<Vector2<f64>>() / nf;
        let rms = ((0..n).map(|i| (point(i) - mean).norm_squared()).sum::<f64>() / nf).sqrt();
        if !(rms > 0.0 && rms.is_finite()) {
            return None;
        }
        Some(Normaliser {
            mean,
            k: std::f64::consts::SQRT_2 / rms,
        })
    }

    fn apply(&self, p: &Vector2<f64>) -> Vector2<f64> {
        (p - self.mean) * self.k
    }

    fn matrix(&self) -> Matrix3<f64> {
        let (k, m) = (self.k, self.mean);
        Matrix3::new(k, 0.0, -k * m.x, 0.0, k, -k * m.y, 0.0, 0.0, 1.0)
    }

    /// The inverse, written out (it is a similarity; no general inverse needed).
    fn inverse_matrix(&self) -> Matrix3<f64> {
        let (ik, m) = (1.0 / self.k, self.mean);
        Matrix3::new(ik, 0.0, m.x, 0.0, ik, m.y, 0.0, 0.0, 1.0)
    }
}

#[cfg(test)]
fn apply(h: &Matrix3<f64>, p: &Vector2<f64>) -> Vector2<f64> {
    let w = h[(2, 0)] * p.x + h[(2, 1)] * p.y + h[(2, 2)];
    Vector2::new(
        (h[(0, 0)] * p.x + h[(0, 1)] * p.y + h[(0, 2)]) / w,
        (h[(1, 0)] * p.x + h[(1, 1)] * p.y + h[(1, 2)]) / w,
    )
}

/// The homography `H` with `image ≃ H · [plane; 1]`, scaled so `H₃₃ = 1`; least squares for more
/// than four points. `None` when the points are degenerate (three collinear, or coincident).
pub fn fit(plane: &[Vector2<f64>], image: &[ImagePoint]) -> Option<Matrix3<f64>> {
    if plane.len() != image.len() {
        return None;
    }
    fit_with(image, |i| plane[i])
}

/// [`fit`] with the plane points given by index, so a caller holding them in another form (the
/// pose start's sensors in their principal frame) need not collect them into a `Vec` first.
pub(crate) fn fit_with(image: &[ImagePoint], plane: impl Fn(usize) -> Vector2<f64>) -> Option<Matrix3<f64>> {
    let n = image.len();
    if n < 4 {
        return None;
    }
    let tp = Normaliser::of(n, &plane)?;
    let ti = Normaliser::of(n, |i| image[i].vector())?;
    // Normal equations of the DLT, upper triangle only, solved by LDLᵀ (they are a Gram
    // matrix): a fraction of the cost of a pivoting LU at 8×8.
    let mut ata = [[0.0f64; 8]; 8];
    let mut atb = [0.0f64; 8];
    for (i, m) in image.iter().enumerate() {
        let p = tp.apply(&plane(i));
        let m = ti.apply(&m.vector());
        let r1 = [p.x, p.y, 1.0, 0.0, 0.0, 0.0, -p.x * m.x, -p.y * m.x];
        let r2 = [0.0, 0.0, 0.0, p.x, p.y, 1.0, -p.x * m.y, -p.y * m.y];
        for a in 0..8 {
            for b in a..8 {
                ata[a][b] += r1[a] * r1[b] + r2[a] * r2[b];
            }
            atb[a] += r1[a] * m.x + r2[a] * m.y;
        }
    }
    let h = super::spd::solve_upper(ata, &atb)?;
    if !h.iter().all(|x| x.is_finite()) {
        return None;
    }
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
    let full = ti.inverse_matrix() * hn * tp.matrix();
    let s = full[(2, 2)];
    if s.abs() < 1e-300 || !s.is_finite() {
        return None;
    }
    Some(full / s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_homography() {
        let h = Matrix3::new(0.9, -0.2, 0.03, 0.15, 1.1, -0.02, 0.3, -0.4, 1.0);
        let plane: Vec<_> = [(0.0, 0.0), (0.23, 0.0), (0.23, 0.23), (0.0, 0.23), (0.1, 0.05)]
            .iter()
            .map(|&(x, y)| Vector2::new(x - 0.11, y - 0.12))
            .collect();
        let image: Vec<ImagePoint> = plane.iter().map(|p| apply(&h, p).into()).collect();
        let fitted = fit(&plane[..4], &image[..4]).unwrap();
        assert!((fitted - h).norm() < 1e-12, "{fitted}");
        let fitted = fit(&plane, &image).unwrap();
        assert!((fitted - h).norm() < 1e-12);
        assert!(fit(&plane[..3], &image[..3]).is_none());
        let same = vec![Vector2::new(0.1, 0.1); 4];
        assert!(fit(&same, &image[..4]).is_none());
        let flat = vec![ImagePoint::new(0.1, 0.1); 4];
        assert!(fit(&plane[..4], &flat).is_none());
    }
}

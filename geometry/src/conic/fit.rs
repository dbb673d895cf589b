//! The two solvers of the paper's objective, both in normalised coordinates.
//!
//! * [`fit_svd`], the SVD of the N×6 design matrix: the reference, most accurate, slow;
//! * [`fit_scatter`], the smallest eigenvector of the 6×6 scatter matrix `XᵀX`, accumulated in
//!   one pass from the 15 moments of the centred points: the same minimiser (squaring the
//!   condition number costs little once the points are normalised), fast enough for every run.
//!
//! The scatter fit's one pass over the points is most of its cost on a run of 10,000
//! samples, hence the mean and the moments summed in independent lanes (which vectorise) and
//! the AVX2 path chosen at run time; every path does the same IEEE operations in the same
//! order, so they agree bit for bit.

use super::{Conic, ConicError};
use crate::image::ImagePoint;
use nalgebra::{DMatrix, Matrix3, Matrix6, SymmetricEigen, Vector6};

/// The similarity `p' = s (p − m)` that gives points mean 0 and mean distance √2 from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    pub mean: ImagePoint,
    pub scale: f64,
}

impl Normalisation {
    /// From the points (all finite, at least one).
    pub fn of(points: &[ImagePoint]) -> Result<Normalisation, ConicError> {
        let n = points.len() as f64;
        let mean = mean_of(points);
        let d: f64 = points
            .iter()
            .map(|p| (p.x - mean.x).hypot(p.y - mean.y))
            .sum::<f64>()
            / n;
        Normalisation::from_parts(mean, d)
    }

    fn from_parts(mean: ImagePoint, mean_distance: f64) -> Result<Normalisation, ConicError> {
        if !(mean.is_finite() && mean_distance.is_finite()) {
            return Err(ConicError::NotFinite);
        }
        if mean_distance <= f64::MIN_POSITIVE * 1e10 {
            return Err(ConicError::Degenerate);
        }
        Ok(Normalisation {
            mean,
            scale: std::f64::consts::SQRT_2 / mean_distance,
        })
    }

    /// `T` with `(p', 1) = T (p, 1)`.
    pub fn matrix(&self) -> Matrix3<f64> {
        let s = self.scale;
        Matrix3::new(s, 0.0, -s * self.mean.x, 0.0, s, -s * self.mean.y, 0.0, 0.0, 1.0)
    }

    /// The normalised coordinates of `p`.
    pub fn apply(&self, p: ImagePoint) -> [f64; 2] {
        [self.scale * (p.x - self.mean.x), self.scale * (p.y - self.mean.y)]
    }
}

/// A conic fitted in normalised coordinates, with its normalisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalisedConic {
    pub normalisation: Normalisation,
    /// The conic in normalised coordinates.
    pub conic: Conic,
}

impl NormalisedConic {
    /// The conic in the original coordinates.
    pub fn original(&self) -> Conic {
        self.conic.pulled_back(&self.normalisation.matrix())
    }

    /// Sampson distance in original units, computed where it is well conditioned (Sampson
    /// distance is covariant under similarities, so it is the normalised one over the scale).
    pub fn sampson(&self, p: ImagePoint) -> f64 {
        let q = self.normalisation.apply(p);
        self.conic.sampson(q[0], q[1]) / self.normalisation.scale
    }
}

/// At least five points, and a finite mean; only a non-finite mean sends us through the points
/// one by one to tell a non-finite point (`NotFinite`) from sums that overflowed (`Degenerate`).
fn checked_mean(points: &[ImagePoint]) -> Result<ImagePoint, ConicError> {
    if points.len() < 5 {
        return Err(ConicError::TooFewPoints(points.len()));
    }
    let mean = mean_of(points);
    if mean.is_finite() {
        return Ok(mean);
    }
    check_points(points)?;
    Err(ConicError::Degenerate)
}

pub(super) fn check_points(points: &[ImagePoint]) -> Result<(), ConicError> {
    if points.len() < 5 {
        return Err(ConicError::TooFewPoints(points.len()));
    }
    if points.iter().any(|p| !p.is_finite()) {
        return Err(ConicError::NotFinite);
    }
    Ok(())
}

/// The reference fit: the last right singular vector of the normalised N×6 design matrix.
pub fn fit_svd(points: &[ImagePoint]) -> Result<NormalisedConic, ConicError> {
    check_points(points)?;
    let norm = Normalisation::of(points)?;
    let x = DMatrix::from_fn(points.len(), 6, |r, c| {
        let [u, v] = norm.apply(points[r]);
        [u * u, u * v, v * v, u, v, 1.0][c]
    });
    let svd = x.svd(false, true);
    let vt = svd.v_t.as_ref().ok_or(ConicError::Degenerate)?;
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]));
    if svd.singular_values.len() < 6 {
        return Err(ConicError::Degenerate);
    }
    let (s_min2, s_max) = (svd.singular_values[order[1]], svd.singular_values[order[5]]);
    // A second (near) null vector means a family of conics fits: a line, or repeated points.
    if s_min2 <= 1e-10 * s_max {
        return Err(ConicError::Degenerate);
    }
    let row = vt.row(order[0]);
    let conic = Conic::new([row[0], row[1], row[2], row[3], row[4], row[5]]);
    Ok(NormalisedConic {
        normalisation: norm,
        conic,
    })
}

/// The centroid of the points, summed in independent lanes: a single running sum is a chain of
/// dependent additions (several cycles each) and took a third of the whole scatter fit on
/// 10,000 points; the lanes also vectorise, and their pairwise total rounds no worse.
///
/// A non-finite coordinate makes the mean non-finite, so callers that check the mean need no
/// separate (short-circuiting, hence scalar) pass over the points for that.
pub(super) fn mean_of(points: &[ImagePoint]) -> ImagePoint {
    const L: usize = 8;
    let mut sx = [0.0f64; L];
    let mut sy = [0.0f64; L];
    let chunks = points.chunks_exact(L);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..L {
            sx[l] += c[l].x;
            sy[l] += c[l].y;
        }
    }
    let (mut x, mut y) = (sx.iter().sum::<f64>(), sy.iter().sum::<f64>());
    for p in rest {
        x += p.x;
        y += p.y;
    }
    let n = points.len() as f64;
    ImagePoint::new(x / n, y / n)
}

/// The 15 moments `Σ u^i v^j`, `i + j ≤ 4`, of centred points, and their mean distance.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Moments {
    pub(super) m: [f64; 15],
    pub(super) dist: f64,
}

// Index of Σ u^i v^j in `Moments::m`.
pub(super) const fn moment_index(i: usize, j: usize) -> usize {
    let d = i + j;
    d * (d + 1) / 2 + j
}

/// The moments pass, on the widest vector unit the processor has. Every lane does the same
/// IEEE operations in the same order on every path (no fused multiply–add), so the result is
/// bit-for-bit the same with or without AVX2; only the number of lanes per instruction differs.
pub(super) fn moments(points: &[ImagePoint], mean: ImagePoint) -> Moments {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { moments_avx2(points, mean) };
    }
    moments_lanes(points, mean)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn moments_avx2(points: &[ImagePoint], mean: ImagePoint) -> Moments {
    moments_lanes(points, mean)
}

#[inline(always)]
pub(super) fn moments_lanes(points: &[ImagePoint], mean: ImagePoint) -> Moments {
    // Lanes of independent partial sums, laid out so that each moment's lanes are one short
    // vector: the compiler turns the inner loop into SIMD and keeps the additions in flight.
    const L: usize = 8;
    let mut acc = [[0.0f64; L]; 16];
    let chunks = points.chunks_exact(L);
    let rest = chunks.remainder();
    for c in chunks {
        let mut u = [0.0; L];
        let mut v = [0.0; L];
        for l in 0..L {
            u[l] = c[l].x - mean.x;
            v[l] = c[l].y - mean.y;
        }
        accumulate(&mut acc, &u, &v);
    }
    let mut tail = [[0.0f64; 1]; 16];
    for p in rest {
        accumulate(&mut tail, &[p.x - mean.x], &[p.y - mean.y]);
    }
    let mut m = [0.0; 15];
    m[0] = points.len() as f64;
    for k in 1..15 {
        m[k] = acc[k].iter().sum::<f64>() + tail[k][0];
    }
    let dist = (acc[15].iter().sum::<f64>() + tail[15][0]) / points.len() as f64;
    Moments { m, dist }
}

/// Adds the moments of the centred points `(u[l], v[l])` to `acc[moment_index][l]`, and their
/// distance from the mean to `acc[15][l]`.
#[inline(always)]
fn accumulate<const L: usize>(acc: &mut [[f64; L]; 16], u: &[f64; L], v: &[f64; L]) {
    for l in 0..L {
        let (uu, uv, vv) = (u[l] * u[l], u[l] * v[l], v[l] * v[l]);
        acc[1][l] += u[l];
        acc[2][l] += v[l];
        acc[3][l] += uu;
        acc[4][l] += uv;
        acc[5][l] += vv;
        acc[6][l] += uu * u[l];
        acc[7][l] += uu * v[l];
        acc[8][l] += u[l] * vv;
        acc[9][l] += vv * v[l];
        acc[10][l] += uu * uu;
        acc[11][l] += uu * uv;
        acc[12][l] += uu * vv;
        acc[13][l] += uv * vv;
        acc[14][l] += vv * vv;
        acc[15][l] += (uu + vv).sqrt();
    }
}

/// The fast fit: the smallest eigenvector of the normalised 6×6 scatter matrix. Minimises the
/// same `‖X a‖` as [`fit_svd`].
pub fn fit_scatter(points: &[ImagePoint]) -> Result<NormalisedConic, ConicError> {
    let mean = checked_mean(points)?;
    let mo = moments(points, mean);
    let norm = Normalisation::from_parts(mean, mo.dist)?;
    // Moments of the normalised points: scale^(i+j) times the centred ones.
    let s = norm.scale;
    let mut m = mo.m;
    for d in 0..=4usize {
        let f = s.powi(d as i32);
        for j in 0..=d {
            m[moment_index(d - j, j)] *= f;
        }
    }
    // Monomials of a design row: u², uv, v², u, v, 1 as exponents (i, j).
    const E: [(usize, usize); 6] = [(2, 0), (1, 1), (0, 2), (1, 0), (0, 1), (0, 0)];
    let scatter = Matrix6::from_fn(|r, c| m[moment_index(E[r].0 + E[c].0, E[r].1 + E[c].1)]);
    let eig = SymmetricEigen::new(scatter);
    let mut order: [usize; 6] = [0, 1, 2, 3, 4, 5];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (l_min2, l_max) = (eig.eigenvalues[order[1]], eig.eigenvalues[order[5]]);
    // Rounding leaves ~1e-16 λmax in a null direction of the scatter, so a second one can
    // only be told apart above that (singular-value ratio 1e-7).
    if l_min2 <= 1e-14 * l_max {
        return Err(ConicError::Degenerate);
    }
    let v: Vector6<f64> = eig.eigenvectors.column(order[0]).into_owned();
    let conic = Conic::new([v[0], v[1], v[2], v[3], v[4], v[5]]);
    Ok(NormalisedConic {
        normalisation: norm,
        conic,
    })
}

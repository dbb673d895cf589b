//! Fitting the ellipse a sensor traces in the image plane while its frame swivels (the seed
//! paper, equation 8 and appendix B).
//!
//! The image of a sensor is `(tan θ, tan φ)`; on one swivel run these points lie on a conic
//! `a1 x² + a2 xy + a3 y² + a4 x + a5 y + a6 = 0`. We minimise `‖X a‖` with `‖a‖ = 1` as the paper
//! does, but always in normalised coordinates (translated to the mean, scaled so the mean
//! distance from it is √2): a small ellipse far from the image centre otherwise loses about
//! seven digits (`shared/notes/geometry.md`).
//!
//! Two solvers minimise the same objective:
//! * [`fit_svd`], the SVD of the N×6 design matrix: the reference, most accurate, slow;
//! * [`fit_scatter`], the smallest eigenvector of the 6×6 scatter matrix `XᵀX`, accumulated in
//!   one pass from the 15 moments of the centred points: the same minimiser (squaring the
//!   condition number costs little once the points are normalised), fast enough for every run.
//!
//! [`fit_robust`] removes samples far from the fitted conic (reflections, a swapped sensor) by
//! their Sampson distance, a first-order geometric distance, with a threshold from the median
//! absolute deviation, and refits.

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix6, SymmetricEigen, Vector6};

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
    pub centre: [f64; 2],
    pub semi_axes: [f64; 2],
    pub angle: f64,
}

/// Why no conic could be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConicError {
    #[error("{0} points; at least 5 distinct points are needed to fit a conic")]
    TooFewPoints(usize),
    #[error("a point is not finite")]
    NotFinite,
    #[error("the points do not determine a conic (all equal, on a line, or too few distinct)")]
    Degenerate,
    #[error("the fitted conic is a {0:?}, not an ellipse")]
    NotAnEllipse(ConicKind),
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
            centre: [c.x, c.y],
            semi_axes: [semi(i_major), semi(i_minor)],
            angle,
        })
    }
}

impl Ellipse {
    /// The point at parameter `t` (radians) on the ellipse.
    pub fn point(&self, t: f64) -> [f64; 2] {
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (self.semi_axes[0] * t.cos(), self.semi_axes[1] * t.sin());
        [self.centre[0] + c * x - s * y, self.centre[1] + s * x + c * y]
    }
}

/// The similarity `p' = s (p − m)` that gives points mean 0 and mean distance √2 from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    pub mean: [f64; 2],
    pub scale: f64,
}

impl Normalisation {
    /// From the points (all finite, at least one).
    pub fn of(points: &[[f64; 2]]) -> Result<Normalisation, ConicError> {
        let n = points.len() as f64;
        let [mx, my] = mean_of(points);
        let d: f64 = points.iter().map(|p| (p[0] - mx).hypot(p[1] - my)).sum::<f64>() / n;
        Normalisation::from_parts([mx, my], d)
    }

    fn from_parts(mean: [f64; 2], mean_distance: f64) -> Result<Normalisation, ConicError> {
        if !(mean[0].is_finite() && mean[1].is_finite() && mean_distance.is_finite()) {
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
        Matrix3::new(
            s,
            0.0,
            -s * self.mean[0],
            0.0,
            s,
            -s * self.mean[1],
            0.0,
            0.0,
            1.0,
        )
    }

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.scale * (p[0] - self.mean[0]),
            self.scale * (p[1] - self.mean[1]),
        ]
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
    pub fn sampson(&self, p: [f64; 2]) -> f64 {
        let q = self.normalisation.apply(p);
        self.conic.sampson(q[0], q[1]) / self.normalisation.scale
    }
}

/// At least five points, and a finite mean; only a non-finite mean sends us through the points
/// one by one to tell a non-finite point (`NotFinite`) from sums that overflowed (`Degenerate`).
fn checked_mean(points: &[[f64; 2]]) -> Result<[f64; 2], ConicError> {
    if points.len() < 5 {
        return Err(ConicError::TooFewPoints(points.len()));
    }
    let mean = mean_of(points);
    if mean[0].is_finite() && mean[1].is_finite() {
        return Ok(mean);
    }
    check_points(points)?;
    Err(ConicError::Degenerate)
}

fn check_points(points: &[[f64; 2]]) -> Result<(), ConicError> {
    if points.len() < 5 {
        return Err(ConicError::TooFewPoints(points.len()));
    }
    if points.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(ConicError::NotFinite);
    }
    Ok(())
}

/// The reference fit: the last right singular vector of the normalised N×6 design matrix.
pub fn fit_svd(points: &[[f64; 2]]) -> Result<NormalisedConic, ConicError> {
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
fn mean_of(points: &[[f64; 2]]) -> [f64; 2] {
    const L: usize = 8;
    let mut sx = [0.0f64; L];
    let mut sy = [0.0f64; L];
    let chunks = points.chunks_exact(L);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..L {
            sx[l] += c[l][0];
            sy[l] += c[l][1];
        }
    }
    let (mut x, mut y) = (sx.iter().sum::<f64>(), sy.iter().sum::<f64>());
    for p in rest {
        x += p[0];
        y += p[1];
    }
    let n = points.len() as f64;
    [x / n, y / n]
}

/// The 15 moments `Σ u^i v^j`, `i + j ≤ 4`, of centred points, and their mean distance.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    m: [f64; 15],
    dist: f64,
}

// Index of Σ u^i v^j in `Moments::m`.
const fn moment_index(i: usize, j: usize) -> usize {
    let d = i + j;
    d * (d + 1) / 2 + j
}

/// The moments pass, on the widest vector unit the processor has. Every lane does the same
/// IEEE operations in the same order on every path (no fused multiply–add), so the result is
/// bit-for-bit the same with or without AVX2; only the number of lanes per instruction differs.
fn moments(points: &[[f64; 2]], mean: [f64; 2]) -> Moments {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { moments_avx2(points, mean) };
    }
    moments_lanes(points, mean)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn moments_avx2(points: &[[f64; 2]], mean: [f64; 2]) -> Moments {
    moments_lanes(points, mean)
}

#[inline(always)]
fn moments_lanes(points: &[[f64; 2]], mean: [f64; 2]) -> Moments {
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
            u[l] = c[l][0] - mean[0];
            v[l] = c[l][1] - mean[1];
        }
        accumulate(&mut acc, &u, &v);
    }
    let mut tail = [[0.0f64; 1]; 16];
    for p in rest {
        accumulate(&mut tail, &[p[0] - mean[0]], &[p[1] - mean[1]]);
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
pub fn fit_scatter(points: &[[f64; 2]]) -> Result<NormalisedConic, ConicError> {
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

/// Which solver [`fit_robust`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    Svd,
    #[default]
    Scatter,
}

/// Settings of the outlier rejection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustOptions {
    pub solver: Solver,
    /// A sample is an outlier beyond this many robust standard deviations (1.4826 MAD).
    pub sigmas: f64,
    /// ... but never below this distance (image units, ≈ rad): exact data has a MAD of
    /// rounding noise, and throwing away samples for 1e-15 would be silly.
    pub floor: f64,
    /// Refits at most this often.
    pub max_rounds: usize,
}

impl Default for RobustOptions {
    fn default() -> Self {
        RobustOptions {
            solver: Solver::Scatter,
            sigmas: 5.0,
            floor: 1e-9,
            max_rounds: 5,
        }
    }
}

/// A robust conic fit and how well the samples fit it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConicFit {
    pub fit: NormalisedConic,
    /// The conic in the original image coordinates.
    pub conic: Conic,
    /// Samples given.
    pub points: usize,
    /// Samples kept.
    pub inliers: usize,
    /// Indices of the samples rejected.
    pub outliers: Vec<usize>,
    /// RMS Sampson distance of the inliers, image units (≈ rad near the image centre).
    pub rms: f64,
    /// The rejection threshold used in the last round.
    pub threshold: f64,
}

fn fit_with(points: &[[f64; 2]], solver: Solver) -> Result<NormalisedConic, ConicError> {
    match solver {
        Solver::Svd => fit_svd(points),
        Solver::Scatter => fit_scatter(points),
    }
}

fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let (_, m, _) = v.select_nth_unstable_by(n / 2, |a, b| a.total_cmp(b));
    let hi = *m;
    if n % 2 == 1 {
        hi
    } else {
        let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    }
}

/// Fits, rejects samples beyond `sigmas` robust deviations of the Sampson distance, refits,
/// until the inlier set stops changing. Fails if the result is not a real ellipse.
pub fn fit_robust(points: &[[f64; 2]], opts: &RobustOptions) -> Result<ConicFit, ConicError> {
    check_points(points)?;
    let mut fit = fit_with(points, opts.solver)?;
    let mut inlier = vec![true; points.len()];
    let mut kept: Vec<[f64; 2]> = Vec::with_capacity(points.len());
    let mut d = vec![0.0; points.len()];
    let mut threshold = f64::INFINITY;
    for _ in 0..opts.max_rounds.max(1) {
        for (di, p) in d.iter_mut().zip(points) {
            *di = fit.sampson(*p);
        }
        let mut tmp = d.clone();
        let med = median(&mut tmp);
        for t in tmp.iter_mut() {
            *t = (*t - med).abs();
        }
        // The deviations are taken from the samples' median; the threshold from their MAD.
        let mad = median(&mut tmp);
        threshold = (opts.sigmas * 1.4826 * mad).max(opts.floor);
        let next: Vec<bool> = d.iter().map(|&di| (di - med).abs() <= threshold).collect();
        if next == inlier {
            break;
        }
        inlier = next;
        kept.clear();
        kept.extend(points.iter().zip(&inlier).filter(|(_, &k)| k).map(|(p, _)| *p));
        fit = fit_with(&kept, opts.solver)?;
    }
    let conic = fit.original();
    match conic.kind() {
        ConicKind::Ellipse => {}
        k => return Err(ConicError::NotAnEllipse(k)),
    }
    // Also from the final conic, so `rms` describes what is reported.
    let mut sum = 0.0;
    let mut inliers = 0;
    for (p, &k) in points.iter().zip(&inlier) {
        if k {
            let s = fit.sampson(*p);
            sum += s * s;
            inliers += 1;
        }
    }
    let outliers = inlier
        .iter()
        .enumerate()
        .filter(|(_, &k)| !k)
        .map(|(i, _)| i)
        .collect();
    Ok(ConicFit {
        fit,
        conic,
        points: points.len(),
        inliers,
        outliers,
        rms: (sum / inliers.max(1) as f64).sqrt(),
        threshold,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Points of the ellipse with centre c, semi-axes (a, b), angle t0, at n parameters.
    pub fn ellipse_points(c: [f64; 2], a: f64, b: f64, rot: f64, n: usize) -> Vec<[f64; 2]> {
        let e = Ellipse {
            centre: c,
            semi_axes: [a, b],
            angle: rot,
        };
        (0..n)
            .map(|k| e.point(k as f64 * 2.0 * std::f64::consts::PI / n as f64 + 0.1))
            .collect()
    }

    /// Deterministic pseudo-random numbers in (−1, 1) (xorshift), so tests need no rand crate.
    pub fn noise(seed: &mut u64) -> f64 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        (*seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn same_conic(a: &Conic, b: &Conic) -> f64 {
        let s = if a.coeffs.iter().zip(&b.coeffs).map(|(x, y)| x * y).sum::<f64>() < 0.0 {
            -1.0
        } else {
            1.0
        };
        a.coeffs
            .iter()
            .zip(&b.coeffs)
            .map(|(x, y)| (x - s * y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn exact_ellipse_is_recovered_by_both_solvers() {
        let pts = ellipse_points([0.31, -0.42], 0.05, 0.012, 0.7, 400);
        for fit in [fit_svd(&pts).unwrap(), fit_scatter(&pts).unwrap()] {
            let e = fit.original().ellipse().unwrap();
            assert!(
                (e.centre[0] - 0.31).abs() < 1e-13 && (e.centre[1] + 0.42).abs() < 1e-13,
                "{e:?}"
            );
            assert!(
                (e.semi_axes[0] - 0.05).abs() < 1e-13 && (e.semi_axes[1] - 0.012).abs() < 1e-13,
                "{e:?}"
            );
            assert!((e.angle - 0.7).abs() < 1e-11, "{e:?}");
            let worst = pts.iter().map(|p| fit.sampson(*p).abs()).fold(0.0, f64::max);
            assert!(worst < 1e-14, "{worst}");
        }
    }

    #[test]
    fn solvers_agree_on_noisy_data() {
        let mut seed = 0x1234_5678_9abc_def0;
        let pts: Vec<[f64; 2]> = ellipse_points([-0.1, 0.25], 0.2, 0.08, -0.3, 10_000)
            .into_iter()
            .map(|[x, y]| [x + 2e-5 * noise(&mut seed), y + 2e-5 * noise(&mut seed)])
            .collect();
        let a = fit_svd(&pts).unwrap().original();
        let b = fit_scatter(&pts).unwrap().original();
        assert!(same_conic(&a, &b) < 1e-10, "{a:?} {b:?}");
    }

    #[test]
    fn outliers_are_rejected() {
        let mut seed = 42;
        let mut pts: Vec<[f64; 2]> = ellipse_points([0.05, 0.1], 0.1, 0.04, 0.2, 2000)
            .into_iter()
            .map(|[x, y]| [x + 1e-5 * noise(&mut seed), y + 1e-5 * noise(&mut seed)])
            .collect();
        let bad = [3usize, 500, 1200, 1999];
        for &i in &bad {
            pts[i][0] += 0.02;
        }
        let fit = fit_robust(&pts, &RobustOptions::default()).unwrap();
        for &i in &bad {
            assert!(fit.outliers.contains(&i), "{:?}", fit.outliers);
        }
        assert!(fit.outliers.len() < 10, "{}", fit.outliers.len());
        assert!(fit.rms < 1e-5 && fit.rms > 1e-6, "{}", fit.rms);
        let e = fit.conic.ellipse().unwrap();
        assert!(
            (e.centre[0] - 0.05).abs() < 1e-5 && (e.semi_axes[0] - 0.1).abs() < 1e-5,
            "{e:?}"
        );
        let plain = fit_svd(&pts).unwrap().original().ellipse().unwrap();
        assert!((plain.centre[0] - 0.05).abs() > (e.centre[0] - 0.05).abs());
    }

    #[test]
    fn bad_input_gives_errors() {
        assert_eq!(fit_svd(&[[0.0, 0.0]; 3]), Err(ConicError::TooFewPoints(3)));
        assert_eq!(fit_scatter(&[[1.0, 1.0]; 20]), Err(ConicError::Degenerate));
        assert_eq!(fit_svd(&[[1.0, 1.0]; 20]), Err(ConicError::Degenerate));
        let line: Vec<[f64; 2]> = (0..50).map(|k| [k as f64, 2.0 * k as f64 + 1.0]).collect();
        assert_eq!(fit_scatter(&line), Err(ConicError::Degenerate));
        assert_eq!(fit_svd(&line), Err(ConicError::Degenerate));
        let mut p = ellipse_points([0.0, 0.0], 1.0, 0.5, 0.0, 20);
        p[4][1] = f64::NAN;
        assert_eq!(fit_scatter(&p), Err(ConicError::NotFinite));
        // A hyperbola branch: x y = 1.
        let hyp: Vec<[f64; 2]> = (1..40)
            .map(|k| [k as f64 * 0.1, 1.0 / (k as f64 * 0.1)])
            .collect();
        assert!(matches!(
            fit_robust(&hyp, &RobustOptions::default()),
            Err(ConicError::NotAnEllipse(_))
        ));
    }

    /// The AVX2 moments pass (where the processor has it) is the portable one bit for bit, and
    /// a remainder that is not a whole chunk of lanes is counted.
    #[test]
    fn moments_are_the_same_on_every_path() {
        let mut seed = 77;
        let pts: Vec<[f64; 2]> = ellipse_points([0.2, -0.1], 0.07, 0.03, 0.4, 1003)
            .into_iter()
            .map(|[x, y]| [x + 1e-5 * noise(&mut seed), y + 1e-5 * noise(&mut seed)])
            .collect();
        let mean = mean_of(&pts);
        let (a, b) = (moments(&pts, mean), moments_lanes(&pts, mean));
        assert_eq!(a.m, b.m);
        assert_eq!(a.dist, b.dist);
        // Σ u² against a plain loop.
        let plain: f64 = pts.iter().map(|p| (p[0] - mean[0]).powi(2)).sum();
        assert!((a.m[moment_index(2, 0)] - plain).abs() < 1e-14 * plain);
        assert_eq!(a.m[0], 1003.0);
    }

    #[test]
    fn overflowing_sums_are_degenerate_not_nan() {
        let big: Vec<[f64; 2]> = (0..10).map(|k| [1.7e308, k as f64]).collect();
        assert_eq!(fit_scatter(&big), Err(ConicError::Degenerate));
        let mut inf = ellipse_points([0.0, 0.0], 1.0, 0.5, 0.0, 20);
        inf[7][0] = f64::INFINITY;
        assert_eq!(fit_scatter(&inf), Err(ConicError::NotFinite));
    }

    #[test]
    fn kinds_and_sampson() {
        assert_eq!(
            Conic::new([1.0, 0.0, 1.0, 0.0, 0.0, -1.0]).kind(),
            ConicKind::Ellipse
        );
        assert_eq!(
            Conic::new([1.0, 0.0, 1.0, 0.0, 0.0, 1.0]).kind(),
            ConicKind::Imaginary
        );
        assert_eq!(
            Conic::new([1.0, 0.0, -1.0, 0.0, 0.0, -1.0]).kind(),
            ConicKind::Hyperbola
        );
        assert_eq!(
            Conic::new([1.0, 0.0, 0.0, 0.0, -1.0, 0.0]).kind(),
            ConicKind::Parabola
        );
        assert_eq!(
            Conic::new([1.0, 0.0, -1.0, 0.0, 0.0, 0.0]).kind(),
            ConicKind::Degenerate
        );
        // Unit circle: Sampson distance of (1 + d, 0) is ≈ d.
        let c = Conic::new([1.0, 0.0, 1.0, 0.0, 0.0, -1.0]);
        assert!((c.sampson(1.001, 0.0) - 0.001).abs() < 1e-6);
    }
}

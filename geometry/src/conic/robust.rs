//! The robust fit: samples far from the fitted conic (reflections, a swapped sensor) removed,
//! and the conic refitted until the inliers stop changing.
//!
//! Far is measured by the Sampson distance, a first-order geometric distance (the algebraic
//! value depends on where the point is on the conic); the threshold is a multiple of the
//! median absolute deviation, which the outliers being looked for do not inflate, with a floor
//! so that exact data keep their rounding noise.

use super::fit::check_points;
use super::{fit_scatter, fit_svd, Conic, ConicError, ConicKind, NormalisedConic};
use crate::image::ImagePoint;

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

fn fit_with(points: &[ImagePoint], solver: Solver) -> Result<NormalisedConic, ConicError> {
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
pub fn fit_robust(points: &[ImagePoint], opts: &RobustOptions) -> Result<ConicFit, ConicError> {
    check_points(points)?;
    let mut fit = fit_with(points, opts.solver)?;
    let mut inlier = vec![true; points.len()];
    let mut kept: Vec<ImagePoint> = Vec::with_capacity(points.len());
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

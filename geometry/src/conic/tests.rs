//! Tests of the conic fits, and the ellipse points and noise other tests use.

use super::fit::{mean_of, moment_index, moments, moments_lanes};
use super::*;
use crate::image::ImagePoint;

fn points(v: impl IntoIterator<Item = [f64; 2]>) -> Vec<ImagePoint> {
    v.into_iter().map(ImagePoint::from).collect()
}

/// Points of the ellipse with centre c, semi-axes (a, b), angle t0, at n parameters.
pub fn ellipse_points(c: [f64; 2], a: f64, b: f64, rot: f64, n: usize) -> Vec<ImagePoint> {
    let e = Ellipse {
        centre: c.into(),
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
            (e.centre.x - 0.31).abs() < 1e-13 && (e.centre.y + 0.42).abs() < 1e-13,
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
    let pts: Vec<ImagePoint> = ellipse_points([-0.1, 0.25], 0.2, 0.08, -0.3, 10_000)
        .into_iter()
        .map(|p| ImagePoint::new(p.x + 2e-5 * noise(&mut seed), p.y + 2e-5 * noise(&mut seed)))
        .collect();
    let a = fit_svd(&pts).unwrap().original();
    let b = fit_scatter(&pts).unwrap().original();
    assert!(same_conic(&a, &b) < 1e-10, "{a:?} {b:?}");
}

#[test]
fn outliers_are_rejected() {
    let mut seed = 42;
    let mut pts: Vec<ImagePoint> = ellipse_points([0.05, 0.1], 0.1, 0.04, 0.2, 2000)
        .into_iter()
        .map(|p| ImagePoint::new(p.x + 1e-5 * noise(&mut seed), p.y + 1e-5 * noise(&mut seed)))
        .collect();
    let bad = [3usize, 500, 1200, 1999];
    for &i in &bad {
        pts[i].x += 0.02;
    }
    let fit = fit_robust(&pts, &RobustOptions::default()).unwrap();
    for &i in &bad {
        assert!(fit.outliers.contains(&i), "{:?}", fit.outliers);
    }
    assert!(fit.outliers.len() < 10, "{}", fit.outliers.len());
    assert!(fit.rms < 1e-5 && fit.rms > 1e-6, "{}", fit.rms);
    let e = fit.conic.ellipse().unwrap();
    assert!(
        (e.centre.x - 0.05).abs() < 1e-5 && (e.semi_axes[0] - 0.1).abs() < 1e-5,
        "{e:?}"
    );
    let plain = fit_svd(&pts).unwrap().original().ellipse().unwrap();
    assert!((plain.centre.x - 0.05).abs() > (e.centre.x - 0.05).abs());
}

#[test]
fn bad_input_gives_errors() {
    assert_eq!(
        fit_svd(&[ImagePoint::new(0.0, 0.0); 3]),
        Err(ConicError::TooFewPoints(3))
    );
    assert_eq!(
        fit_scatter(&[ImagePoint::new(1.0, 1.0); 20]),
        Err(ConicError::Degenerate)
    );
    assert_eq!(
        fit_svd(&[ImagePoint::new(1.0, 1.0); 20]),
        Err(ConicError::Degenerate)
    );
    let line = points((0..50).map(|k| [k as f64, 2.0 * k as f64 + 1.0]));
    assert_eq!(fit_scatter(&line), Err(ConicError::Degenerate));
    assert_eq!(fit_svd(&line), Err(ConicError::Degenerate));
    let mut p = ellipse_points([0.0, 0.0], 1.0, 0.5, 0.0, 20);
    p[4].y = f64::NAN;
    assert_eq!(fit_scatter(&p), Err(ConicError::NotFinite));
    // A hyperbola branch: x y = 1.
    let hyp = points((1..40).map(|k| [k as f64 * 0.1, 1.0 / (k as f64 * 0.1)]));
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
    let pts: Vec<ImagePoint> = ellipse_points([0.2, -0.1], 0.07, 0.03, 0.4, 1003)
        .into_iter()
        .map(|p| ImagePoint::new(p.x + 1e-5 * noise(&mut seed), p.y + 1e-5 * noise(&mut seed)))
        .collect();
    let mean = mean_of(&pts);
    let (a, b) = (moments(&pts, mean), moments_lanes(&pts, mean));
    assert_eq!(a.m, b.m);
    assert_eq!(a.dist, b.dist);
    // Σ u² against a plain loop.
    let plain: f64 = pts.iter().map(|p| (p.x - mean.x).powi(2)).sum();
    assert!((a.m[moment_index(2, 0)] - plain).abs() < 1e-14 * plain);
    assert_eq!(a.m[0], 1003.0);
}

#[test]
fn overflowing_sums_are_degenerate_not_nan() {
    let big = points((0..10).map(|k| [1.7e308, k as f64]));
    assert_eq!(fit_scatter(&big), Err(ConicError::Degenerate));
    let mut inf = ellipse_points([0.0, 0.0], 1.0, 0.5, 0.0, 20);
    inf[7].x = f64::INFINITY;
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

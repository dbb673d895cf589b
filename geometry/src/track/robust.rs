//! Robust weights shared by the joint pose and the survey.
//!
//! A real tracker has a sensor whose angles from one station stay ~1 mrad off (shadowed or
//! damaged; `data/real/libsurvive-lh1`), against 20–60 µrad of honest noise. Least squares
//! would spread that error over the pose. The solvers therefore iterate with Huber weights
//! (quadratic within `k·σ`, linear outside: the bad angle's pull is bounded, the good angles
//! keep their full weight and the problem stays convex near the solution), and then reject
//! angles beyond a multiple of a robust residual scale and solve again, so the final pose and
//! its covariance come from the inliers alone.

/// Huber weight of a residual `r` at scale `sigma`: 1 within `k·σ`, `k·σ/|r|` outside.
#[inline]
pub fn huber_weight(r: f64, sigma: f64, k: f64) -> f64 {
    let a = r.abs();
    let t = k * sigma;
    if a <= t {
        1.0
    } else {
        t / a
    }
}

/// Huber cost `ρ(r)` (in the units of `r²`): `r²` within `k·σ`, `2kσ|r| − (kσ)²` outside.
#[inline]
pub fn huber_cost(r: f64, sigma: f64, k: f64) -> f64 {
    let a = r.abs();
    let t = k * sigma;
    if a <= t {
        r * r
    } else {
        2.0 * t * a - t * t
    }
}

/// The robust scale of residuals: `1.4826 · median |r|` (the standard deviation for Gaussian
/// residuals), never below `floor` (with a dozen angles the median is itself noisy, and an
/// exact fit would otherwise reject everything but the best).
pub fn scale(residuals: impl Iterator<Item = f64>, floor: f64) -> f64 {
    let mut a: Vec<f64> = residuals.map(f64::abs).filter(|x| x.is_finite()).collect();
    if a.is_empty() {
        return floor;
    }
    let mid = a.len() / 2;
    let (_, m, _) = a.select_nth_unstable_by(mid, f64::total_cmp);
    (1.4826 * *m).max(floor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_costs_and_scale() {
        assert_eq!(huber_weight(1e-5, 1e-5, 2.0), 1.0);
        assert!((huber_weight(1e-3, 1e-5, 2.0) - 0.02).abs() < 1e-15);
        // Continuous at the knee, and its derivative is 2·w·r.
        let (s, k) = (3e-5, 2.0);
        assert!((huber_cost(6e-5, s, k) - 3.6e-9).abs() < 1e-20);
        let r = 1e-3;
        let h = 1e-9;
        let d = (huber_cost(r + h, s, k) - huber_cost(r - h, s, k)) / (2.0 * h);
        assert!((d - 2.0 * huber_weight(r, s, k) * r).abs() < 1e-9);
        let rs = [1.0, -2.0, 3.0, -100.0, 0.5];
        assert!((scale(rs.into_iter(), 0.0) - 1.4826 * 2.0).abs() < 1e-12);
        assert_eq!(scale([0.0; 5].into_iter(), 1e-5), 1e-5);
        assert_eq!(scale(std::iter::empty(), 7.0), 7.0);
    }
}

//! Tests of the tracking core on the synthetic scene of [`super::synthetic`]: the model's
//! Jacobians against finite differences, the filter (convergence, tracking error, NEES,
//! gating, reinitialisation), the joint pose and the station survey.

mod ekf;
mod joint;
mod model;
mod survey;

/// RMS of a series.
pub(super) fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

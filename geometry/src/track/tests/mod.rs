//! Tests of the tracking core on the synthetic scene of [`super::synthetic`]: the model's
//! Jacobians against finite differences, the filter (convergence, tracking error, NEES,
//! gating, reinitialisation), the joint pose and the station survey.

mod model;

use super::{BodyPose, Observation};

/// RMS of a series.
pub(super) fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// The observations of one window each, in time order.
pub(super) fn by_window(obs: &[Observation]) -> Vec<&[Observation]> {
    obs.chunk_by(|a, b| a.window == b.window).collect()
}

/// Position error (m) and rotation error (rad) of `a` against `b`.
pub(super) fn errors(a: &BodyPose, b: &BodyPose) -> (f64, f64) {
    a.error_to(b)
}

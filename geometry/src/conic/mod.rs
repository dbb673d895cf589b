//! Fitting the ellipse a sensor traces in the image plane while its frame swivels (the seed
//! paper, equation 8 and appendix B).
//!
//! The image of a sensor is `(tan θ, tan φ)`; on one swivel run these points lie on a conic
//! `a1 x² + a2 xy + a3 y² + a4 x + a5 y + a6 = 0`. We minimise `‖X a‖` with `‖a‖ = 1` as the paper
//! does, but always in normalised coordinates (translated to the mean, scaled so the mean
//! distance from it is √2): a small ellipse far from the image centre otherwise loses about
//! seven digits (`shared/notes/geometry.md`).
//!
//! * [`curve`]: the conic as a curve — its matrix, value, Sampson distance, kind, and the
//!   ellipse's centre, axes and angle;
//! * [`fit`]: the two solvers of that objective, [`fit_svd`] (the reference) and
//!   [`fit_scatter`] (the fast one), in normalised coordinates;
//! * [`robust`]: [`fit_robust`], which drops samples far from the fitted conic and refits.

pub mod curve;
pub mod fit;
pub mod robust;
#[cfg(test)]
pub(crate) mod tests;

pub use curve::{Conic, ConicKind, Ellipse};
pub use fit::{fit_scatter, fit_svd, Normalisation, NormalisedConic};
pub use robust::{fit_robust, ConicFit, RobustOptions, Solver};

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

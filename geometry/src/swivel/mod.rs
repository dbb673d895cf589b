//! Sensor positions from radius ratios (the seed paper, equation 7), with the radius measured
//! about the swivel axis.
//!
//! The frame stands flat on the table and turns about the vertical line through the leg tip in
//! the washer. A sensor at `s = (x, y, z)` therefore moves on a circle of radius
//! `r_j = √((x − x_j)² + (y − y_j)²)` about leg `j` — its distance from the *axis*, not from the
//! leg tip. The paper's equation 7 writes `‖p_j − s_i‖`, the distance from the tip, which is
//! `√(r_j² + z²)`; with the paper's sensors 35 mm above the tips, solving that model with
//! exact axis ratios puts each sensor about 9 mm off (6.5 mm in x and in y; see the test
//! `the_papers_tip_distance_model_is_millimetres_off`). We minimise, per sensor,
//!
//! `Σ_j (r_j(s) − ρ_j r_max(s))²`, `ρ_j = r_j / r_max` from the unit-circle distances,
//!
//! over `x, y` only. The height `z` does not enter any radius, so no swivel data can measure it:
//! the design (or frame-file) `z` is kept. For the same reason the paper's joint solve for
//! coplanar sensors (one common `z` plus every `x, y`) splits into independent per-sensor solves
//! — there is nothing left to couple them — so [`solve_sensors`] is just the per-sensor solve
//! for each sensor, and serves both the paper's case and the general one.
//!
//! What does couple the sensors is the legs: [`solve_joint`] adjusts the leg positions and all
//! sensors together from the hand-measured distances and the ratios, which on the independent
//! test vectors cuts the worst sensor-to-leg error by a third. Hence two solves:
//!
//! * [`sensor`]: one sensor from its ratios, legs given ([`solve_sensor`], [`solve_sensors`]);
//! * [`joint`]: legs and sensors adjusted together ([`solve_joint`]).

pub mod joint;
pub mod sensor;
#[cfg(test)]
mod tests;

use crate::frames::{Point, B};

pub use joint::{solve_joint, JointInput, JointSolution};
pub use sensor::{axis_ratios, solve_sensor, solve_sensors};

/// Radius ratio of one sensor about one leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegRatio {
    /// Index into the leg positions.
    pub leg: usize,
    /// `ρ = r_leg / r_max` (1 for the leg with the largest circle).
    pub rho: f64,
}

/// A solved sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSolution {
    /// Measured x, y; z as given.
    pub position: Point<B>,
    /// Index of the leg with the largest circle (the reference of the ratios).
    pub max_leg: usize,
    /// Per ratio given: `r_j − ρ_j r_max` at the solution, metres (0 for the reference leg).
    pub residuals: Vec<f64>,
    /// RMS of the residuals of the non-reference legs, metres.
    pub rms: f64,
    /// Radii about each leg given, at the solution, metres.
    pub radii: Vec<f64>,
}

/// Why a sensor could not be placed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwivelError {
    #[error("ratios from {0} legs; at least 3 legs with data are needed")]
    TooFewLegs(usize),
    #[error("leg index {0} is out of range")]
    BadLeg(usize),
    #[error("leg {0} appears twice")]
    DuplicateLeg(usize),
    #[error("ratio {rho} for leg {leg} is not in (0, 1]")]
    BadRatio { leg: usize, rho: f64 },
    #[error("no ratio is the reference 1 (the largest circle)")]
    NoReference,
    #[error(
        "the sensor ends up {distance:.2e} m from the axis of leg {leg}: too close to measure its radius"
    )]
    OnAxis { leg: usize, distance: f64 },
    #[error("the solve did not converge ({0})")]
    NoConvergence(String),
}

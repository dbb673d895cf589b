//! Structured bundle adjustment of the swivel experiment: sensor and leg positions from every
//! image point of every swivel run, not only from the radius ratios of the fitted ellipses.
//!
//! Model (frame B = the mobile frame, C = the lighthouse). During run `j` leg `j` stands still on
//! the table and the frame turns about the table normal through the leg tip `p_j`; a frame that
//! does not sit flat is tilted by `T ∈ SO(3)` (the same in every run), so the table normal in B
//! is `Tᵀ e_z`. A sensor `s` of sample `n` is at
//!
//! `q = A_j · Rz(ψ) · T · (s − p_j) + c_j`   and images at `(q.x / q.z, q.y / q.z)`,
//!
//! with `A_j ∈ SO(3)` the run's tilt, `c_j` the swivel point in C and `ψ` the heading. The
//! sensors of one sample are not struck at the same instant (θ and φ of each sensor carry their
//! own hit times, up to ~0.6 ms apart): the heading of an observation is `ψ_n + ω_n · dt`, with
//! `ψ_n` the sample's heading (a parameter) and `ω_n` its turning rate, estimated by the caller
//! from neighbouring samples and held fixed (it is barely observable within one sample).
//!
//! Unknowns: x, y, z of every sensor, x, y of every leg (the tips are the contact points, at
//! z = 0 in B), optionally `T` (two parameters), per run `A_j` (two) and `c_j` (three), per
//! sample `ψ_n`.
//!
//! One module per job, each saying why it is built as it is:
//!
//! * [`model`]: the projection of one image point and its analytic Jacobian (why each rotation
//!   is perturbed on the side it is);
//! * [`start`]: which samples start the adjustment, and the runs' start values from their
//!   per-sample poses ([`run_starts`]);
//! * [`priors`]: the residuals beside the images — the measured leg distances, the only source
//!   of scale, and the gauge conditions that pin what the images cannot see;
//! * [`solver`]: Levenberg–Marquardt with the headings eliminated by a Schur complement;
//! * [`outliers`]: the passes that drop outlying image points and solve again.
//!
//! [`adjust`] runs it: one solve, then the outlier passes when asked.
//!
//! The public types carry their frames (`crate::frames`): sensor and leg positions are
//! [`Point<B>`]s, a run's swivel point a [`Point<C>`], its tilt `A_j` a [`Rotation<Table, C>`]
//! and the frame's tilt `T` a [`Rotation<B, Table>`], so `q = A_j Rz(ψ) T (s − p_j) + c_j`
//! reads off the types. Inside, the solver works on plain nalgebra values in centred
//! coordinates ([`solver`]); the projection and its Jacobian ([`model`]) are the solver's own
//! business and not public.

pub(crate) mod model;
pub mod outliers;
pub mod priors;
pub mod solver;
pub mod start;
#[cfg(test)]
mod tests;

pub(crate) use model::{point_jacobian, PointInputs};
pub use outliers::{MAX_REJECT_PASSES, REJECT_SIGMAS};
pub use start::{run_start, run_starts, start_run, NoStart, RunSample, RunStart};

use crate::frames::{Direction, Point, Rotation, Table, B, C};
use crate::image::ImagePoint;

/// One image point of one sensor in a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Index into the sensors.
    pub sensor: usize,
    /// `(tan θ, tan φ)`.
    pub image: ImagePoint,
    /// Time of the θ and of the φ hit relative to the sample time, seconds.
    pub dt: [f64; 2],
}

/// One sample of a run: its observations and the start heading.
#[derive(Debug, Clone, PartialEq)]
pub struct SwivelSample {
    pub observations: Vec<Observation>,
    /// Start value of `ψ_n`, radians.
    pub heading: f64,
    /// Turning rate `ω_n` (rad/s), held fixed.
    pub rate: f64,
}

/// One swivel run with its start values.
#[derive(Debug, Clone, PartialEq)]
pub struct SwivelRun {
    /// Index into the legs of the leg standing still.
    pub leg: usize,
    /// Start value of `A_j` (the swivel axis in C is its third column).
    pub tilt: Rotation<Table, C>,
    /// Start value of the swivel point `c_j`.
    pub anchor: Point<C>,
    pub samples: Vec<SwivelSample>,
}

/// What the adjustment needs.
#[derive(Debug, Clone, Copy)]
pub struct BundleInput<'a> {
    /// Start sensor positions (their mean z is kept: see the gauge in [`priors`]).
    pub sensors: &'a [Point<B>],
    /// Start leg positions (z is kept: the tips are the contact points).
    pub legs: &'a [Point<B>],
    /// Hand-measured leg distances `(leg a, leg b, length)`.
    pub distances: &'a [(usize, usize, f64)],
    pub runs: &'a [SwivelRun],
    /// Uncertainty of an image coordinate (tangent units ≈ rad).
    pub sigma_image: f64,
    /// Uncertainty of a measured leg distance, metres.
    pub sigma_distance: f64,
    pub max_iterations: usize,
    /// Also estimate `T`, the frame's tilt on the table (a frame that does not sit flat);
    /// otherwise `T = I`.
    pub frame_tilt: bool,
    /// After a first solution, drop image points whose residual exceeds this many robust
    /// standard deviations (reflections, mis-paired hits) and solve again; `None`: keep all.
    pub reject_sigmas: Option<f64>,
}

/// One run after the adjustment.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSolution {
    pub tilt: Rotation<Table, C>,
    pub anchor: Point<C>,
    pub headings: Vec<f64>,
    /// RMS image residual (per coordinate) of this run at the solution.
    pub rms: f64,
}

/// The adjusted frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BundleSolution {
    pub sensors: Vec<Point<B>>,
    pub legs: Vec<Point<B>>,
    /// `T`: the frame's tilt on the table, the swivel axis in B being `Tᵀ e_z` (identity unless
    /// [`BundleInput::frame_tilt`]; its turn about z is arbitrary).
    pub frame_tilt: Rotation<B, Table>,
    pub runs: Vec<RunSolution>,
    /// RMS image residual per coordinate at the start and at the solution.
    pub rms_before: f64,
    pub rms_after: f64,
    /// Residual of each distance at the solution (fitted − measured), metres.
    pub distance_residuals: Vec<f64>,
    /// Image points used.
    pub observations: usize,
    pub iterations: usize,
    /// Image points dropped as outliers (see [`BundleInput::reject_sigmas`]).
    pub rejected: usize,
}

impl BundleSolution {
    /// The swivel axis in B, `Tᵀ e_z` (B's z unless the frame tilt was estimated).
    pub fn swivel_axis(&self) -> Direction<B> {
        self.frame_tilt.inverse().rotate(&Direction::z_axis())
    }
}

/// Why the adjustment could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BundleError {
    #[error("no swivel run has samples")]
    NoData,
    #[error("a run refers to leg {0}, but there are {1} legs")]
    BadLeg(usize, usize),
    #[error("an observation refers to sensor {0}, but there are {1} sensors")]
    BadSensor(usize, usize),
    #[error("an input value is not finite or a σ is not positive")]
    NotFinite,
    #[error("no leg distance: the scale of the frame is not defined")]
    NoScale,
    #[error("sensor {0} is seen in no run")]
    Unseen(usize),
    #[error("a sensor went behind the lighthouse during the adjustment")]
    Behind,
    #[error("the normal equations are singular (too few runs or distances for the unknowns)")]
    Singular,
    #[error("fewer than two usable poses to start a run from")]
    TooFewPoses,
    #[error("no run has ten samples with a pose of four or more sensors over 30° of its turn")]
    NoStart,
}

/// Adjusts sensors, legs, tilts, anchors and headings together by Levenberg–Marquardt, then,
/// when asked, again without the outlying image points: the outliers are judged on every
/// point at the latest solution (so a good point that a gross outlier pushed off the first fit
/// comes back), until the set of kept points stops changing (at most [`MAX_REJECT_PASSES`]).
pub fn adjust(input: &BundleInput) -> Result<BundleSolution, BundleError> {
    let first = solver::solve(input, nalgebra::Matrix3::identity(), input.sensors)?;
    match input.reject_sigmas {
        None => Ok(first),
        Some(k) => outliers::reject(input, first, k),
    }
}

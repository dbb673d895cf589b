//! Geometry of the swivel calibration (the seed paper, sections 3–7 and appendices A–B).
//!
//! Pure functions on `f64`: nothing here knows about files, serial ports or the terminal.
//!
//! * [`frames`]: the typed values every signature uses — points in frame B, C and W, directions,
//!   rotations and poses that say which way they map ([`frames::BToC`], [`frames::CToW`], …).
//! * [`rig`]: the mobile frame as the user describes it (sensors, legs, measured distances).
//! * [`stations`]: the base stations' poses in one world frame, as the stations file gives them.
//! * [`conic`], [`circle`], [`legs`], [`swivel`]: the calibration — ellipse fit (the curve in
//!   [`conic::curve`], the solvers in [`conic::fit`], outlier rejection in [`conic::robust`]),
//!   circle from its image and radius ratios, leg positions from distances, sensor positions
//!   from ratios (one by one in [`swivel::sensor`], with the legs in [`swivel::joint`]).
//! * [`bundle`]: bundle adjustment of the swivel runs (every image point, not only the ratios):
//!   - `bundle::model`: the projection of one image point and its analytic Jacobian;
//!   - [`bundle::start`]: which samples start it, and the runs' start values from their poses;
//!   - [`bundle::priors`]: the measured leg distances and the gauge conditions;
//!   - [`bundle::solver`]: Levenberg–Marquardt, the headings eliminated by a Schur complement;
//!   - [`bundle::outliers`]: the passes that drop outlying image points and solve again;
//!   - `bundle::tests`: a simulated frame, the Jacobians against finite differences, the Schur
//!     step against the full solve, recovery of the true frame.
//! * [`image`]: measured angles → the [`image::ImagePoint`] `(tan θ, tan φ)` every solver uses.
//! * [`so3`], [`pose`]: rotations on SO(3); the pose of frame B in frame C from image points.
//! * [`consistency`]: sensors whose angles stay far from the others' pose (a damaged sensor).
//! * [`track`]: tracking an object of known sensors from single sweep angles (the angle model
//!   with the factory calibration forward, an error-state Kalman filter, the joint pose of
//!   several stations) and solving the second base station's pose from such an object.
//! * [`kappa`]: relative condition number of the sensor positions (section 4, appendix A).
//! * [`validation`]: the swivel point's reconstructed path and its spread (section 7).
//! * [`bench_inputs`]: the deterministic inputs (and truth) of the pose and conic benches.
//! * [`parallel`]: independent pieces of a job (recordings, runs, legs) on the machine's cores,
//!   results in input order.

pub mod rig;
// calib: conic fit, circle from its image, leg positions, sensor solve.
pub mod bundle;
pub mod circle;
pub mod conic;
pub mod consistency;
pub mod frames;
pub mod image;
pub mod kappa;
pub mod legs;
pub mod parallel;
pub mod pose;
pub mod so3;
pub mod stations;
pub mod swivel;
pub mod track;
pub mod validation;
// The benches' inputs, shared with the exporter of `bench/compare_opencv.py`.
pub mod bench_inputs;

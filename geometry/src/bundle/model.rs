//! The projection of one image point and its analytic Jacobian.
//!
//! Each rotation is perturbed on the side where its redundant direction is a plain turn about
//! an axis some other unknown already carries, so that direction can simply be left out:
//!
//! * the run's tilt on the right, `A ← A · exp([δx, δy, 0]×)`: a turn about the run's own axis
//!   (`δz`) is the same as adding a constant to every `ψ_n` of the run, so every run has five
//!   parameters (two for the axis direction, three for `c_j`);
//! * the frame's tilt on the left, `T ← exp([δx, δy, 0]×) T`: its turn about the table normal is
//!   again a constant added to every heading, so it has two.
//!
//! The Jacobian is analytic because it is evaluated for every image point in every iteration,
//! which is the whole cost of the adjustment; the tests hold it against finite differences.
//!
//! It works on plain nalgebra values in the solver's centred coordinates (B with its origin at
//! the legs' centroid): the typed positions and rotations of the public API are unwrapped once,
//! where the solver takes its input, not once per image point.

use super::Observation;
use crate::so3::hat;
use nalgebra::{Matrix3, Vector3};

/// Rotation about z.
pub(super) fn rz(psi: f64) -> Matrix3<f64> {
    let (s, c) = psi.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Derivatives of one image point: the residual (2) and its Jacobian with respect to sensor
/// x, y, z (3), leg x, y (2), the frame's tilt on the table δx, δy (2, `T ← exp([δx, δy, 0]×) T`),
/// run tilt δx, δy and anchor (5), heading (1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PointJacobian {
    pub residual: [f64; 2],
    pub d_sensor: [[f64; 3]; 2],
    pub d_leg: [[f64; 2]; 2],
    pub d_frame: [[f64; 2]; 2],
    pub d_run: [[f64; 5]; 2],
    pub d_heading: [f64; 2],
}

/// Where one image point is evaluated: the unknowns its projection depends on and the
/// observation itself. B's origin is free (the solver puts it at the legs' centroid): moving it
/// moves `s` and `p_j` alike, and only `s − p_j` enters.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PointInputs<'a> {
    /// `s`: the observed sensor's position in B.
    pub sensor: &'a Vector3<f64>,
    /// `p_j`: the tip of the leg that stands still during the run, in B.
    pub leg: &'a Vector3<f64>,
    /// `T`: the frame's tilt on the table (see [`BundleSolution::frame_tilt`]).
    ///
    /// [`BundleSolution::frame_tilt`]: super::BundleSolution::frame_tilt
    pub frame: &'a Matrix3<f64>,
    /// `A_j`: the run's tilt (B's swivel axis in C is its third column).
    pub tilt: &'a Matrix3<f64>,
    /// `c_j`: the run's swivel point in C.
    pub anchor: &'a Vector3<f64>,
    /// `ψ_n`: the sample's heading, radians.
    pub heading: f64,
    /// `ω_n`: the sample's turning rate, rad/s (held fixed).
    pub rate: f64,
    /// The image point, and the time offsets `dt` of its θ and φ hits from the sample time:
    /// coordinate `k` is seen at heading `ψ_n + ω_n · dt[k]`.
    pub obs: &'a Observation,
}

/// The residual `project(q) − image` of one observation and its analytic Jacobian. `None`
/// when the point is not in front of the lighthouse.
pub(crate) fn point_jacobian(at: &PointInputs) -> Option<PointJacobian> {
    let PointInputs {
        sensor: s,
        leg: p,
        frame,
        tilt,
        anchor,
        heading: psi,
        rate,
        obs,
    } = *at;
    let u = frame * (s - p);
    let image = [obs.image.x, obs.image.y];
    let mut out = PointJacobian {
        residual: [0.0; 2],
        d_sensor: [[0.0; 3]; 2],
        d_leg: [[0.0; 2]; 2],
        d_frame: [[0.0; 2]; 2],
        d_run: [[0.0; 5]; 2],
        d_heading: [0.0; 2],
    };
    // θ (k = 0) and φ (k = 1) may refer to different instants: each coordinate has its heading.
    for k in 0..2 {
        let a = psi + rate * obs.dt[k];
        let rot = rz(a);
        let w = rot * u;
        let q = tilt * w + anchor;
        // Also catches NaN.
        if q.z.is_nan() || q.z <= 1e-9 {
            return None;
        }
        let proj = q[k] / q.z;
        out.residual[k] = proj - image[k];
        // d proj / d q
        let mut g = Vector3::zeros();
        g[k] = 1.0 / q.z;
        g.z = -proj / q.z;
        let ar = tilt * rot;
        let gs = (ar * frame).transpose() * g; // d proj / d s
        out.d_sensor[k] = [gs.x, gs.y, gs.z];
        out.d_leg[k] = [-gs.x, -gs.y];
        // u = exp([δ]×) T (s − p) ≈ u − [u]× δ
        let gf = -(ar * hat(&u)).transpose() * g;
        out.d_frame[k] = [gf.x, gf.y];
        // q = A exp([δ]×) w + c ≈ A w − A [w]× δ
        let gd = -(tilt * hat(&w)).transpose() * g;
        out.d_run[k] = [gd.x, gd.y, g.x, g.y, g.z];
        let dw = Vector3::new(-w.y, w.x, 0.0);
        out.d_heading[k] = g.dot(&(tilt * dw));
    }
    Some(out)
}

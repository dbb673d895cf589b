//! Start values of a run, from the per-sample poses of the frame.
//!
//! The adjustment is non-linear in every rotation and must start near its solution. The caller
//! already has a pose of the frame for every sample with enough sensors (`pose::solve` on the
//! ratio solution), each one close but each with its own axis and swivel point; the run's model
//! has a single axis, a single swivel point and one heading per sample. So the start is that
//! model fitted to the poses in closed form, with no iteration to fail: the mean axis, the
//! least-squares swivel point, and the heading of each pose about that axis — unwrapped along
//! the samples, since a run can turn the frame through more than one branch of `atan2`.

use super::RefineError;
use crate::frames::{BToC, Point, Rotation, Table, B, C};
use crate::so3::{exp, nearest_rotation};
use nalgebra::{Matrix3, Vector3};

/// Start values of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStart {
    /// `A_j`: the swivel axis in C is its third column.
    pub tilt: Rotation<Table, C>,
    /// `c_j`: where the leg tip stays.
    pub anchor: Point<C>,
    /// `ψ_n` per pose, unwrapped.
    pub headings: Vec<f64>,
}

/// `A_j`, `c_j` and the headings of a run from per-sample poses `(R_n, T_n)` of the frame and
/// the leg position: B's z axis in C is the same for every sample (`R_n e_z`), the swivel point
/// is where the leg tip stays (`R_n p + T_n`, averaged: the linear least-squares solution), and
/// `A^T R_n` is a turn about z whose angle is the heading, unwrapped along the samples.
pub fn start_run(poses: &[BToC], leg: &Point<B>) -> Result<RunStart, RefineError> {
    if poses.len() < 2 {
        return Err(RefineError::TooFewPoses);
    }
    let p = leg.coords;
    let axis_sum: Vector3<f64> = poses.iter().map(|q| q.matrix().column(2).into_owned()).sum();
    let axis = axis_sum.try_normalize(1e-12).ok_or(RefineError::TooFewPoses)?;
    let anchor = poses
        .iter()
        .map(|q| q.matrix() * p + q.translation)
        .sum::<Vector3<f64>>()
        / poses.len() as f64;
    // A: the first pose turned so that its z column lies on the mean axis.
    let r0 = *poses[0].matrix();
    let z0 = r0.column(2).into_owned();
    let w = z0.cross(&axis);
    let angle = w.norm().atan2(z0.dot(&axis));
    let turn = match w.try_normalize(1e-15) {
        Some(u) => exp(&(u * angle)),
        None => Matrix3::identity(),
    };
    let tilt = nearest_rotation(&(turn * r0));
    let mut headings = Vec::with_capacity(poses.len());
    let mut prev: Option<f64> = None;
    for q in poses {
        let m = tilt.transpose() * q.matrix();
        let mut psi = (m[(1, 0)] - m[(0, 1)]).atan2(m[(0, 0)] + m[(1, 1)]);
        if let Some(q) = prev {
            psi += ((q - psi) / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        }
        prev = Some(psi);
        headings.push(psi);
    }
    Ok(RunStart {
        // The nearest rotation of a matrix: a rotation.
        tilt: Rotation::from_matrix_unchecked(tilt),
        anchor: Point::from_coords(anchor),
        headings,
    })
}

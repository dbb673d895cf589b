//! One sensor from its radius ratios, the legs given: the paper's order, and the start of the
//! joint adjustment.
//!
//! Two unknowns (x, y) per sensor and one equation per leg other than the reference, solved by
//! Levenberg–Marquardt with an analytic Jacobian. So each sensor needs data from at least three
//! legs (two independent ratios for two unknowns), and starting from the design position picks
//! the right one of the mirror solutions.

use super::{LegRatio, SensorSolution, SwivelError};
use crate::frames::{Point, B};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DVector, Dyn, Vector2};

#[derive(Debug, Clone)]
pub(super) struct SensorProblem {
    pub(super) legs: Vec<[f64; 2]>,
    pub(super) rho: Vec<f64>,
    pub(super) max: usize,
    pub(super) p: Vector2<f64>,
}

impl SensorProblem {
    fn radius(&self, j: usize) -> (f64, [f64; 2]) {
        let (dx, dy) = (self.p.x - self.legs[j][0], self.p.y - self.legs[j][1]);
        (dx.hypot(dy), [dx, dy])
    }

    /// Rows: every non-reference leg.
    fn rows(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.legs.len()).filter(move |&j| j != self.max)
    }
}

impl LeastSquaresProblem<f64, Dyn, nalgebra::U2> for SensorProblem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, nalgebra::U2>;
    type ParameterStorage = Owned<f64, nalgebra::U2>;

    fn set_params(&mut self, x: &Vector2<f64>) {
        self.p = *x;
    }

    fn params(&self) -> Vector2<f64> {
        self.p
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let (rmax, _) = self.radius(self.max);
        Some(DVector::from_iterator(
            self.legs.len() - 1,
            self.rows().map(|j| self.radius(j).0 - self.rho[j] * rmax),
        ))
    }

    fn jacobian(&self) -> Option<nalgebra::OMatrix<f64, Dyn, nalgebra::U2>> {
        let (rmax, dmax) = self.radius(self.max);
        if rmax == 0.0 {
            return None;
        }
        let mut jac = nalgebra::OMatrix::<f64, Dyn, nalgebra::U2>::zeros(self.legs.len() - 1);
        for (row, j) in self.rows().enumerate() {
            let (r, d) = self.radius(j);
            if r == 0.0 {
                return None;
            }
            for k in 0..2 {
                // ∂r/∂x = (x − x_j)/r
                jac[(row, k)] = d[k] / r - self.rho[j] * dmax[k] / rmax;
            }
        }
        Some(jac)
    }
}

/// Places one sensor from its ratios about `legs` (x, y used; legs stand at z = 0), starting
/// from `start` (whose z is kept).
pub fn solve_sensor(
    legs: &[Point<B>],
    ratios: &[LegRatio],
    start: Point<B>,
) -> Result<SensorSolution, SwivelError> {
    if ratios.len() < 3 {
        return Err(SwivelError::TooFewLegs(ratios.len()));
    }
    let mut seen = vec![false; legs.len()];
    for r in ratios {
        if r.leg >= legs.len() {
            return Err(SwivelError::BadLeg(r.leg));
        }
        if std::mem::replace(&mut seen[r.leg], true) {
            return Err(SwivelError::DuplicateLeg(r.leg));
        }
        if !(r.rho.is_finite() && r.rho > 0.0 && r.rho <= 1.0 + 1e-12) {
            return Err(SwivelError::BadRatio {
                leg: r.leg,
                rho: r.rho,
            });
        }
    }
    // The reference is a leg of ratio exactly 1 (as `radius_ratios` makes it); with a tie
    // (a sensor equidistant from two axes) either serves.
    let Some(reference) = ratios.iter().position(|r| r.rho == 1.0) else {
        return Err(SwivelError::NoReference);
    };
    let problem = SensorProblem {
        legs: ratios.iter().map(|r| legs[r.leg].xy()).collect(),
        rho: ratios.iter().map(|r| r.rho).collect(),
        max: reference,
        p: Vector2::new(start.x(), start.y()),
    };
    let (solved, rep) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if !rep.termination.was_successful() {
        return Err(SwivelError::NoConvergence(format!("{:?}", rep.termination)));
    }
    let radii: Vec<f64> = (0..ratios.len()).map(|j| solved.radius(j).0).collect();
    // One millimetre from an axis the circle is too small to give a useful ratio, and the
    // radius is not differentiable on the axis.
    if let Some((j, &r)) = radii.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) {
        if r < 1e-3 {
            return Err(SwivelError::OnAxis {
                leg: ratios[j].leg,
                distance: r,
            });
        }
    }
    let rmax = radii[solved.max];
    let residuals: Vec<f64> = (0..ratios.len())
        .map(|j| radii[j] - solved.rho[j] * rmax)
        .collect();
    let rms = (residuals.iter().map(|r| r * r).sum::<f64>() / (ratios.len() - 1) as f64).sqrt();
    Ok(SensorSolution {
        position: Point::new(solved.p.x, solved.p.y, start.z()),
        max_leg: ratios[solved.max].leg,
        residuals,
        rms,
        radii,
    })
}

/// Places every sensor (see the module notes: under the axis model the sensors do not couple,
/// so this is the per-sensor solve, whether or not the sensors share a plane).
pub fn solve_sensors(
    legs: &[Point<B>],
    ratios: &[Vec<LegRatio>],
    starts: &[Point<B>],
) -> Vec<Result<SensorSolution, SwivelError>> {
    ratios
        .iter()
        .zip(starts)
        .map(|(r, s)| solve_sensor(legs, r, *s))
        .collect()
}

/// Ratios `r_j / r_max` of a sensor at `s` about `legs` (axis model): for tests and simulation.
pub fn axis_ratios(legs: &[Point<B>], s: Point<B>) -> Vec<LegRatio> {
    let r: Vec<f64> = legs.iter().map(|l| s.distance_xy(l)).collect();
    let rmax = r.iter().copied().fold(0.0, f64::max);
    r.iter()
        .enumerate()
        .map(|(leg, &rj)| LegRatio {
            leg,
            rho: if rj == rmax { 1.0 } else { rj / rmax },
        })
        .collect()
}

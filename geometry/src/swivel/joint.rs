//! Legs and sensors adjusted together, from the hand-measured distances and the ratios.
//!
//! The ratios of one sensor over-determine it (three equations, two unknowns with four legs),
//! and what is left over is information about the *shape* of the leg set — precise
//! information, since the ratios come from thousands of samples, while a hand-measured distance
//! carries a fraction of a millimetre of error. Solving the legs from the distances alone and
//! then the sensors (the paper's order) lets every distance error pass into the sensors; the
//! joint least squares, weighted by the two uncertainties, lets the ratios correct the shape
//! and the distances fix the scale, which ratios cannot.

use super::{LegRatio, SensorSolution, SwivelError};
use crate::frames::{Point, B};
use crate::legs::Gauge;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};

/// Everything the joint adjustment uses.
#[derive(Debug, Clone, PartialEq)]
pub struct JointInput<'a> {
    /// Starting leg positions (e.g. from `legs::solve_legs`); z kept.
    pub legs: &'a [Point<B>],
    /// Design leg positions: the result is placed onto them by a rigid fit.
    pub design_legs: &'a [Point<B>],
    /// Measured distances (leg a, leg b, length).
    pub distances: &'a [(usize, usize, f64)],
    /// Per sensor, its ratios.
    pub ratios: &'a [Vec<LegRatio>],
    /// Per sensor, the starting position (z kept).
    pub starts: &'a [Point<B>],
    /// Uncertainty of a hand-measured distance, metres.
    pub sigma_distance: f64,
    /// Uncertainty of a radius residual `r_j − ρ_j r_max`, metres.
    pub sigma_radius: f64,
}

/// Legs and sensors adjusted together.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSolution {
    pub legs: Vec<Point<B>>,
    pub sensors: Vec<SensorSolution>,
}
/// Legs and sensors from the distances and the ratios together (see the module notes for
/// why), placed onto the design legs by a rigid fit.
pub fn solve_joint(input: &JointInput) -> Result<JointSolution, SwivelError> {
    let m = input.legs.len();
    if m < 3 {
        return Err(SwivelError::TooFewLegs(m));
    }
    for (r, _) in input.ratios.iter().zip(input.starts) {
        if r.len() < 3 {
            return Err(SwivelError::TooFewLegs(r.len()));
        }
        for x in r {
            if x.leg >= m {
                return Err(SwivelError::BadLeg(x.leg));
            }
            if !(x.rho.is_finite() && x.rho > 0.0 && x.rho <= 1.0 + 1e-12) {
                return Err(SwivelError::BadRatio {
                    leg: x.leg,
                    rho: x.rho,
                });
            }
        }
    }
    let start2: Vec<[f64; 2]> = input.legs.iter().map(Point::xy).collect();
    let gauge = Gauge::through(&start2).ok_or(SwivelError::BadLeg(1))?;
    let mut params = gauge.params_of(&start2);
    for s in input.starts {
        params.extend_from_slice(&s.xy());
    }
    let mut refs = Vec::with_capacity(input.ratios.len());
    for r in input.ratios {
        refs.push(
            r.iter()
                .position(|x| x.rho == 1.0)
                .ok_or(SwivelError::NoReference)?,
        );
    }
    let problem = JointProblem {
        gauge: gauge.clone(),
        distances: input.distances.to_vec(),
        ratios: input.ratios.to_vec(),
        refs,
        wd: 1.0 / input.sigma_distance,
        wr: 1.0 / input.sigma_radius,
        p: DVector::from_vec(params),
    };
    let (solved, rep) = LevenbergMarquardt::new().with_patience(500).minimize(problem);
    if !rep.termination.was_successful() {
        return Err(SwivelError::NoConvergence(format!("{:?}", rep.termination)));
    }
    let (legs2, sensors2) = solved.unpack(solved.p.as_slice());
    let design2: Vec<[f64; 2]> = input.design_legs.iter().map(Point::xy).collect();
    let place = crate::legs::Rigid2::fit(&legs2, &design2);
    let legs: Vec<Point<B>> = legs2
        .iter()
        .zip(input.legs)
        .map(|(p, l)| {
            let q = place.apply(*p);
            Point::new(q[0], q[1], l.z())
        })
        .collect();
    let mut sensors = Vec::with_capacity(sensors2.len());
    for ((s, r), start) in sensors2.iter().zip(input.ratios).zip(input.starts) {
        let q = place.apply(*s);
        sensors.push(evaluate(&legs, r, Point::new(q[0], q[1], start.z()))?);
    }
    Ok(JointSolution { legs, sensors })
}

/// The solution record of a sensor at `position` (radii, residuals about the reference leg).
fn evaluate(
    legs: &[Point<B>],
    ratios: &[LegRatio],
    position: Point<B>,
) -> Result<SensorSolution, SwivelError> {
    let reference = ratios
        .iter()
        .position(|r| r.rho == 1.0)
        .ok_or(SwivelError::NoReference)?;
    let radii: Vec<f64> = ratios
        .iter()
        .map(|r| position.distance_xy(&legs[r.leg]))
        .collect();
    if let Some((j, &r)) = radii.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) {
        if r < 1e-3 {
            return Err(SwivelError::OnAxis {
                leg: ratios[j].leg,
                distance: r,
            });
        }
    }
    let rmax = radii[reference];
    let residuals: Vec<f64> = ratios.iter().zip(&radii).map(|(x, r)| r - x.rho * rmax).collect();
    let rms = (residuals.iter().map(|r| r * r).sum::<f64>() / (ratios.len() - 1).max(1) as f64).sqrt();
    Ok(SensorSolution {
        position,
        max_leg: ratios[reference].leg,
        residuals,
        rms,
        radii,
    })
}

#[derive(Debug, Clone)]
pub(super) struct JointProblem {
    pub(super) gauge: Gauge,
    pub(super) distances: Vec<(usize, usize, f64)>,
    pub(super) ratios: Vec<Vec<LegRatio>>,
    pub(super) refs: Vec<usize>,
    pub(super) wd: f64,
    pub(super) wr: f64,
    pub(super) p: DVector<f64>,
}

impl JointProblem {
    fn unpack(&self, p: &[f64]) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let g = self.gauge.len();
        let legs = self.gauge.positions(&p[..g]);
        let sensors = p[g..].chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        (legs, sensors)
    }

    fn rows(&self) -> usize {
        self.distances.len() + self.ratios.iter().map(|r| r.len() - 1).sum::<usize>()
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for JointProblem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.p.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let (legs, sensors) = self.unpack(self.p.as_slice());
        let h = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let mut out = Vec::with_capacity(self.rows());
        for &(a, b, d) in &self.distances {
            out.push(self.wd * (h(legs[a], legs[b]) - d));
        }
        for ((r, &k), s) in self.ratios.iter().zip(&self.refs).zip(&sensors) {
            let rmax = h(*s, legs[r[k].leg]);
            for (j, x) in r.iter().enumerate() {
                if j != k {
                    out.push(self.wr * (h(*s, legs[x.leg]) - x.rho * rmax));
                }
            }
        }
        Some(DVector::from_vec(out))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let (legs, sensors) = self.unpack(self.p.as_slice());
        let g = self.gauge.len();
        let n = self.p.len();
        let mut jac = DMatrix::zeros(self.rows(), n);
        let mut row = vec![0.0; n];
        let unit = |a: [f64; 2], b: [f64; 2]| -> Option<[f64; 2]> {
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            let l = dx.hypot(dy);
            (l > 0.0).then(|| [dx / l, dy / l])
        };
        let mut ri = 0;
        for &(a, b, _) in &self.distances {
            row.iter_mut().for_each(|x| *x = 0.0);
            let u = unit(legs[a], legs[b])?;
            self.gauge
                .add_gradient(&mut row, 0, a, [self.wd * u[0], self.wd * u[1]]);
            self.gauge
                .add_gradient(&mut row, 0, b, [-self.wd * u[0], -self.wd * u[1]]);
            jac.row_mut(ri).copy_from_slice(&row);
            ri += 1;
        }
        for (i, ((r, &k), s)) in self.ratios.iter().zip(&self.refs).zip(&sensors).enumerate() {
            let um = unit(*s, legs[r[k].leg])?;
            for (j, x) in r.iter().enumerate() {
                if j == k {
                    continue;
                }
                row.iter_mut().for_each(|x| *x = 0.0);
                let uj = unit(*s, legs[x.leg])?;
                let w = self.wr;
                // ∂/∂s of h(s, p_j) − ρ h(s, p_max); the legs get the opposite signs.
                let ds = [w * (uj[0] - x.rho * um[0]), w * (uj[1] - x.rho * um[1])];
                row[g + 2 * i] += ds[0];
                row[g + 2 * i + 1] += ds[1];
                self.gauge
                    .add_gradient(&mut row, 0, x.leg, [-w * uj[0], -w * uj[1]]);
                self.gauge
                    .add_gradient(&mut row, 0, r[k].leg, [w * x.rho * um[0], w * x.rho * um[1]]);
                jac.row_mut(ri).copy_from_slice(&row);
                ri += 1;
            }
        }
        Some(jac)
    }
}

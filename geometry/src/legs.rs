//! Leg (swivel-point) positions from hand-measured distances (the seed paper, section 6.1 and
//! Table 1).
//!
//! Distances fix the legs only up to a rigid motion of the table plane. The paper removes that
//! freedom by pinning leg 1 at the origin and leg 4 on the x axis, which puts all the measuring
//! error of those three coordinates onto the others. We instead solve with an internal gauge
//! (first leg at its design position, second leg on its design bearing from the first) and then
//! place the result by a rigid least-squares fit (2-D Kabsch/Procrustes) onto the design
//! positions: the fitted legs sit where the design says they should, as well as they can, so a
//! calibrated frame stays in the same coordinates as its CAD model.
//!
//! Legs are points in the plane z = 0 (the frame stands on them); the z of each design
//! position is kept as it is.

use crate::frames::{Point, B};
use crate::rig::FrameSpec;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};

/// One measured distance and how well the solution meets it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DistanceFit {
    pub between: [String; 2],
    /// Indices of the two legs in `FrameSpec::legs`.
    #[serde(skip)]
    pub legs: [usize; 2],
    pub measured: f64,
    pub fitted: f64,
    /// `fitted − measured`, metres.
    pub residual: f64,
}

/// Where the leg positions came from.
#[derive(Debug, Clone, PartialEq)]
pub enum LegSource {
    /// Least squares on the measured distances.
    Fitted,
    /// Least squares on the distances and the swivel radius ratios together
    /// (`swivel::solve_joint`).
    Joint,
    /// The design positions, because the distances do not fix the legs; the reason says why.
    Design(String),
}

/// The legs of a frame, in the order of `FrameSpec::legs`.
#[derive(Debug, Clone, PartialEq)]
pub struct LegSolution {
    pub positions: Vec<Point<B>>,
    pub design: Vec<Point<B>>,
    pub distances: Vec<DistanceFit>,
    /// RMS of the distance residuals, metres.
    pub rms: f64,
    /// RMS distance of the fitted legs from their design positions after the rigid fit.
    pub design_rms: f64,
    pub source: LegSource,
}

/// Why the legs could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LegsError {
    #[error("legs \"{0}\" and \"{1}\" have the same design position; the gauge needs them apart")]
    CoincidentDesign(String, String),
    #[error("distance names leg \"{0}\", which the frame does not have")]
    UnknownLeg(String),
    #[error("the leg fit did not converge ({0})")]
    NoConvergence(String),
}

/// The gauge: leg 0 fixed at `origin`, leg 1 at `origin + t·bearing`, the others free in x, y.
#[derive(Debug, Clone)]
struct LegProblem {
    gauge: Gauge,
    /// (leg a, leg b, measured length)
    pairs: Vec<(usize, usize, f64)>,
    params: DVector<f64>,
}

impl LegProblem {
    fn positions(&self, p: &DVector<f64>) -> Vec<[f64; 2]> {
        self.gauge.positions(p.as_slice())
    }

    fn params_of(&self, pos: &[[f64; 2]]) -> DVector<f64> {
        DVector::from_vec(self.gauge.params_of(pos))
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for LegProblem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.params.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.params.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let pos = self.positions(&self.params);
        Some(DVector::from_iterator(
            self.pairs.len(),
            self.pairs
                .iter()
                .map(|&(a, b, d)| (pos[a][0] - pos[b][0]).hypot(pos[a][1] - pos[b][1]) - d),
        ))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let pos = self.positions(&self.params);
        let mut j = DMatrix::zeros(self.pairs.len(), self.params.len());
        for (row, &(a, b, _)) in self.pairs.iter().enumerate() {
            let (dx, dy) = (pos[a][0] - pos[b][0], pos[a][1] - pos[b][1]);
            let len = dx.hypot(dy);
            if len == 0.0 {
                return None;
            }
            let g = [dx / len, dy / len];
            // ∂r/∂p_a = g, ∂r/∂p_b = −g, chained through the gauge.
            for (leg, sign) in [(a, 1.0), (b, -1.0)] {
                match leg {
                    0 => {}
                    1 => j[(row, 0)] += sign * (g[0] * self.gauge.bearing[0] + g[1] * self.gauge.bearing[1]),
                    k => {
                        j[(row, 2 * k - 3)] += sign * g[0];
                        j[(row, 2 * k - 2)] += sign * g[1];
                    }
                }
            }
        }
        Some(j)
    }
}

/// The gauge of a planar leg set: leg 0 fixed at `origin`, leg 1 at `origin + t·bearing`, the
/// others free — `2m − 3` parameters, what distances (and ratios) can determine.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Gauge {
    pub origin: [f64; 2],
    pub bearing: [f64; 2],
    pub legs: usize,
}

impl Gauge {
    /// The gauge through the first two of `start` (which must be apart).
    pub fn through(start: &[[f64; 2]]) -> Option<Gauge> {
        let (o, p1) = (start[0], start[1]);
        let len = (p1[0] - o[0]).hypot(p1[1] - o[1]);
        (len > 1e-9).then(|| Gauge {
            origin: o,
            bearing: [(p1[0] - o[0]) / len, (p1[1] - o[1]) / len],
            legs: start.len(),
        })
    }

    pub fn len(&self) -> usize {
        2 * self.legs - 3
    }

    pub fn positions(&self, p: &[f64]) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(self.legs);
        out.push(self.origin);
        out.push([
            self.origin[0] + p[0] * self.bearing[0],
            self.origin[1] + p[0] * self.bearing[1],
        ]);
        for k in 2..self.legs {
            out.push([p[2 * k - 3], p[2 * k - 2]]);
        }
        out
    }

    pub fn params_of(&self, pos: &[[f64; 2]]) -> Vec<f64> {
        let mut p = vec![0.0; self.len()];
        p[0] =
            (pos[1][0] - self.origin[0]) * self.bearing[0] + (pos[1][1] - self.origin[1]) * self.bearing[1];
        for k in 2..self.legs {
            p[2 * k - 3] = pos[k][0];
            p[2 * k - 2] = pos[k][1];
        }
        p
    }

    /// Adds `g · ∂p_leg/∂params` to `row` (columns from `col0`).
    pub fn add_gradient(&self, row: &mut [f64], col0: usize, leg: usize, g: [f64; 2]) {
        match leg {
            0 => {}
            1 => row[col0] += g[0] * self.bearing[0] + g[1] * self.bearing[1],
            k => {
                row[col0 + 2 * k - 3] += g[0];
                row[col0 + 2 * k - 2] += g[1];
            }
        }
    }
}

/// Solves the leg positions of `frame` from its distances; falls back to the design positions
/// (saying why in [`LegSolution::source`]) when the distances do not fix every leg.
pub fn solve_legs(frame: &FrameSpec) -> Result<LegSolution, LegsError> {
    let design: Vec<Point<B>> = frame
        .legs
        .iter()
        .map(|l| l.design.unwrap_or(l.position))
        .collect();
    let names: Vec<&str> = frame.legs.iter().map(|l| l.name.as_str()).collect();
    let m = design.len();
    let mut pairs = Vec::with_capacity(frame.distances.len());
    for d in &frame.distances {
        let idx = |n: &String| frame.leg_index(n).ok_or_else(|| LegsError::UnknownLeg(n.clone()));
        pairs.push((idx(&d.between[0])?, idx(&d.between[1])?, d.length));
    }
    let report = |pos: &[Point<B>], source: LegSource| {
        let distances: Vec<DistanceFit> = frame
            .distances
            .iter()
            .zip(&pairs)
            .map(|(d, &(a, b, len))| {
                let fitted = pos[a].distance_xy(&pos[b]);
                DistanceFit {
                    between: d.between.clone(),
                    legs: [a, b],
                    measured: len,
                    fitted,
                    residual: fitted - len,
                }
            })
            .collect();
        let design_rms = rms(pos.iter().zip(&design).map(|(p, q)| p.distance_xy(q)));
        let rms = rms(distances.iter().map(|d| d.residual));
        LegSolution {
            positions: pos.to_vec(),
            design: design.clone(),
            distances,
            rms,
            design_rms,
            source,
        }
    };
    let unknowns = 2 * m.max(2) - 3;
    if m < 2 || pairs.len() < unknowns {
        let why = format!(
            "{} distances measured; {} legs need at least {} (and a rigid set of them)",
            pairs.len(),
            m,
            unknowns
        );
        return Ok(report(&design, LegSource::Design(why)));
    }
    let (o, p1) = (design[0].xy(), design[1].xy());
    let len01 = (p1[0] - o[0]).hypot(p1[1] - o[1]);
    if len01 < 1e-9 {
        return Err(LegsError::CoincidentDesign(
            names[0].to_string(),
            names[1].to_string(),
        ));
    }
    let mut problem = LegProblem {
        gauge: Gauge {
            origin: o,
            bearing: [(p1[0] - o[0]) / len01, (p1[1] - o[1]) / len01],
            legs: m,
        },
        pairs: pairs.clone(),
        params: DVector::zeros(unknowns),
    };
    let start: Vec<[f64; 2]> = design.iter().map(Point::xy).collect();
    problem.params = problem.params_of(&start);
    // Rigid iff the Jacobian has full column rank (at a generic configuration like the design).
    let jac = problem
        .jacobian()
        .ok_or(LegsError::CoincidentDesign(names[0].into(), names[1].into()))?;
    let sv = jac.svd(false, false).singular_values;
    let (smin, smax) = sv
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &s| (lo.min(s), hi.max(s)));
    if sv.len() < unknowns || smin <= 1e-8 * smax {
        let why = format!(
            "the {} measured distances do not fix all {} legs (the set is not rigid)",
            pairs.len(),
            m
        );
        return Ok(report(&design, LegSource::Design(why)));
    }
    let (solved, rep) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if !rep.termination.was_successful() {
        return Err(LegsError::NoConvergence(format!("{:?}", rep.termination)));
    }
    let fitted = solved.positions(&solved.params);
    let placed = procrustes_onto(&fitted, &start);
    let pos: Vec<Point<B>> = placed
        .iter()
        .zip(&design)
        .map(|(p, d)| Point::new(p[0], p[1], d.z()))
        .collect();
    Ok(report(&pos, LegSource::Fitted))
}

/// A proper rigid motion of the plane: `p ↦ to + R(angle) (p − from)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid2 {
    pub angle: f64,
    pub from: [f64; 2],
    pub to: [f64; 2],
}

impl Rigid2 {
    /// The motion that brings `points` closest (least squares) to `target` (2-D Kabsch).
    pub fn fit(points: &[[f64; 2]], target: &[[f64; 2]]) -> Rigid2 {
        let n = points.len().max(1) as f64;
        let c = |v: &[[f64; 2]]| {
            let s = v.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
            [s[0] / n, s[1] / n]
        };
        let (cp, ct) = (c(points), c(target));
        let (mut dot, mut cross) = (0.0, 0.0);
        for (p, t) in points.iter().zip(target) {
            let (px, py) = (p[0] - cp[0], p[1] - cp[1]);
            let (tx, ty) = (t[0] - ct[0], t[1] - ct[1]);
            dot += tx * px + ty * py;
            cross += ty * px - tx * py;
        }
        Rigid2 {
            angle: cross.atan2(dot),
            from: cp,
            to: ct,
        }
    }

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.angle.sin_cos();
        let (px, py) = (p[0] - self.from[0], p[1] - self.from[1]);
        [self.to[0] + c * px - s * py, self.to[1] + s * px + c * py]
    }
}

/// Moves `points` by the proper rigid motion of the plane that brings them closest (least
/// squares) to `target`.
pub fn procrustes_onto(points: &[[f64; 2]], target: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let m = Rigid2::fit(points, target);
    points.iter().map(|p| m.apply(*p)).collect()
}

impl LegSolution {
    /// The same report for other leg positions (e.g. after a joint adjustment).
    pub fn with_positions(&self, positions: &[Point<B>], source: LegSource) -> LegSolution {
        let mut out = self.clone();
        out.positions = positions.to_vec();
        for d in &mut out.distances {
            d.fitted = positions[d.legs[0]].distance_xy(&positions[d.legs[1]]);
            d.residual = d.fitted - d.measured;
        }
        out.rms = rms(out.distances.iter().map(|d| d.residual));
        out.design_rms = rms(positions.iter().zip(&self.design).map(|(p, q)| p.distance_xy(q)));
        out.source = source;
        out
    }
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x * x;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{DistanceSpec, LegSpec, SensorSpec};

    fn frame(design: &[[f64; 2]], truth: &[[f64; 2]], pairs: &[(usize, usize)]) -> FrameSpec {
        let names = ["l1", "l2", "l3", "l4", "l5"];
        FrameSpec {
            name: None,
            sensors: (0..3)
                .map(|c| SensorSpec {
                    channel: c,
                    name: None,
                    position: Point::new(0.1, 0.1, 0.03),
                    design: None,
                    normal: None,
                })
                .collect(),
            legs: design
                .iter()
                .enumerate()
                .map(|(i, p)| LegSpec {
                    name: names[i].into(),
                    position: Point::new(p[0], p[1], 0.0),
                    design: None,
                })
                .collect(),
            distances: pairs
                .iter()
                .map(|&(a, b)| DistanceSpec {
                    between: [names[a].into(), names[b].into()],
                    length: (truth[a][0] - truth[b][0]).hypot(truth[a][1] - truth[b][1]),
                })
                .collect(),
        }
    }

    const DESIGN: [[f64; 2]; 4] = [[0.0, 0.0], [0.0, 0.314], [0.314, 0.314], [0.314, 0.0]];
    const ALL: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

    #[test]
    fn exact_distances_give_the_true_shape() {
        let truth = [[0.0, 0.0], [-0.0015, 0.3159], [0.3151, 0.3130], [0.3140, -0.0012]];
        let sol = solve_legs(&frame(&DESIGN, &truth, &ALL)).unwrap();
        assert_eq!(sol.source, LegSource::Fitted);
        assert!(sol.rms < 1e-12, "{}", sol.rms);
        // Same shape as the truth: all pairwise distances agree.
        for a in 0..4 {
            for b in 0..4 {
                let d = |p: &[f64; 2], q: &[f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
                let got = d(&sol.positions[a].xy(), &sol.positions[b].xy());
                assert!((got - d(&truth[a], &truth[b])).abs() < 1e-12);
            }
        }
        // Placed on the design: the centroid matches.
        let cx: f64 = sol.positions.iter().map(|p| p.x()).sum::<f64>() / 4.0;
        assert!((cx - 0.157).abs() < 1e-12, "{cx}");
        assert!(sol.design_rms > 0.0 && sol.design_rms < 0.002);
    }

    #[test]
    fn too_few_or_non_rigid_distances_fall_back_to_design() {
        let sol = solve_legs(&frame(&DESIGN, &DESIGN, &ALL[..4])).unwrap();
        assert!(
            matches!(&sol.source, LegSource::Design(w) if w.contains("4 distances")),
            "{:?}",
            sol.source
        );
        assert_eq!(sol.positions[2], Point::new(0.314, 0.314, 0.0));
        // Five distances, but l1–l2 twice and l4 attached by one: not rigid.
        let sol = solve_legs(&frame(
            &DESIGN,
            &DESIGN,
            &[(0, 1), (0, 2), (1, 2), (0, 1), (2, 3)],
        ))
        .unwrap();
        assert!(
            matches!(&sol.source, LegSource::Design(w) if w.contains("not rigid")),
            "{:?}",
            sol.source
        );
    }

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let truth = [[0.0, 0.0], [-0.0015, 0.3159], [0.3151, 0.3130], [0.3140, -0.0012]];
        let mut p = LegProblem {
            gauge: Gauge {
                origin: [0.01, -0.02],
                bearing: [0.6, 0.8],
                legs: 4,
            },
            pairs: vec![
                (0, 1, 0.3),
                (0, 2, 0.44),
                (0, 3, 0.31),
                (1, 2, 0.31),
                (1, 3, 0.45),
                (2, 3, 0.32),
            ],
            params: DVector::zeros(5),
        };
        p.params = p.params_of(&truth);
        let analytic = p.jacobian().unwrap();
        let numeric = levenberg_marquardt::differentiate_numerically(&mut p).unwrap();
        assert!((analytic - numeric).amax() < 1e-7);
    }

    #[test]
    fn procrustes_undoes_a_rigid_motion() {
        let (s, c) = 0.3f64.sin_cos();
        let moved: Vec<[f64; 2]> = DESIGN
            .iter()
            .map(|p| [c * p[0] - s * p[1] + 1.0, s * p[0] + c * p[1] - 2.0])
            .collect();
        let back = procrustes_onto(&moved, &DESIGN);
        for (b, d) in back.iter().zip(&DESIGN) {
            assert!((b[0] - d[0]).abs() < 1e-14 && (b[1] - d[1]).abs() < 1e-14);
        }
    }
}

//! Levenberg–Marquardt on the whole bundle, the headings eliminated by a Schur complement.
//!
//! Every sample has a heading of its own, so a recording brings thousands of unknowns; but a
//! heading touches only its own sample's image points, so its row and column of the normal
//! equations are zero outside one diagonal entry and the shared unknowns. Eliminating the
//! headings (a Schur complement, then back-substitution) leaves every step a dense system of
//! `3 · sensors + 2 · legs + 5 · runs` unknowns (two more with the frame tilt), whatever the
//! number of samples; the damping is applied before the elimination, so the step is the one of
//! the full damped system.
//!
//! Coordinates are centred on the legs' start centroid while solving, so a frame file with a
//! far-away origin conditions the same as one centred on the frame.

use super::priors::Gauge;
use super::{
    point_jacobian, BundleError, BundleInput, BundleSolution, Observation, PointInputs, RunSolution,
    SwivelRun,
};
use crate::frames::{Point, Rotation, B};
use crate::so3::{exp, nearest_rotation};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Relative cost decrease below which the adjustment has converged: the cost is a sum of
/// thousands of squares, whose rounding is ~1e-13 of it, so smaller decreases are noise.
const CONVERGED: f64 = 1e-12;

/// Largest step entry (m or rad) below which a step only moves the unknowns by rounding
/// (1e-10 m at a metre is ~1e-10 relative).
const ROUNDING_STEP: f64 = 1e-10;

/// The unknowns in the solver's (centred) coordinates.
#[derive(Debug, Clone)]
pub(super) struct State {
    pub(super) sensors: Vec<Vector3<f64>>,
    pub(super) frame: Matrix3<f64>,
    pub(super) legs: Vec<Vector3<f64>>,
    pub(super) tilts: Vec<Matrix3<f64>>,
    pub(super) anchors: Vec<Vector3<f64>>,
    pub(super) headings: Vec<Vec<f64>>,
}

impl State {
    /// Where observation `obs` of sample `n` of run `j` is evaluated.
    pub(super) fn point<'a>(
        &'a self,
        j: usize,
        run: &SwivelRun,
        n: usize,
        obs: &'a Observation,
    ) -> PointInputs<'a> {
        PointInputs {
            sensor: &self.sensors[obs.sensor],
            leg: &self.legs[run.leg],
            frame: &self.frame,
            tilt: &self.tilts[j],
            anchor: &self.anchors[j],
            heading: self.headings[j][n],
            rate: run.samples[n].rate,
            obs,
        }
    }
}

/// One run's part of a step's normal equations ([`Problem::run_normal`]).
struct RunNormal {
    h: DMatrix<f64>,
    g: DVector<f64>,
    /// What eliminating the run's headings subtracts from `h` and `g`.
    schur: DMatrix<f64>,
    schur_g: DVector<f64>,
    /// Per sample: its heading's damped diagonal entry, its column over the reduced unknowns
    /// (nonzero entries), and its gradient entry.
    headings: Vec<HeadingColumn>,
}

/// A heading's damped diagonal entry, its nonzero entries `(row, value)` in the reduced
/// unknowns' columns, and its gradient entry: what recovers its step after the reduced solve.
type HeadingColumn = (f64, Vec<(usize, f64)>, f64);

/// A sum of squares and the number of its terms.
pub(super) type SumCount = (f64, usize);

/// One adjustment's constants and the layout of its reduced unknowns: per sensor x, y, z, per
/// leg x, y, the frame tilt's two (when estimated), then five per run.
pub(super) struct Problem<'a> {
    pub(super) input: &'a BundleInput<'a>,
    /// Centre subtracted from every B coordinate (x, y only).
    pub(super) centre: Vector3<f64>,
    /// What the gauge conditions hold (see [`super::priors`]).
    pub(super) gauge: Gauge,
    pub(super) n_sensors: usize,
    pub(super) n_legs: usize,
    /// Columns of the frame tilt: 2 when estimated, else 0.
    pub(super) n_frame: usize,
}

impl<'a> Problem<'a> {
    /// The problem and its start state, the frame tilt starting at `frame0`, the heights' gauge
    /// referring to `heights_ref` (see [`solve`]).
    pub(super) fn new(
        input: &'a BundleInput<'a>,
        frame0: Matrix3<f64>,
        heights_ref: &[Point<B>],
    ) -> (Problem<'a>, State) {
        let nl = input.legs.len();
        let mut centre = input.legs.iter().map(|p| p.coords).sum::<Vector3<f64>>() / nl as f64;
        centre.z = 0.0;
        // The runs' anchors are in C; moving B's origin by `centre` moves p_j by −centre and leaves
        // `c_j` (the leg tip in C) where it is.
        let st0 = State {
            sensors: input.sensors.iter().map(|p| p.coords - centre).collect(),
            legs: input.legs.iter().map(|p| p.coords - centre).collect(),
            frame: if input.frame_tilt {
                nearest_rotation(&frame0)
            } else {
                Matrix3::identity()
            },
            tilts: input
                .runs
                .iter()
                .map(|r| nearest_rotation(r.tilt.matrix()))
                .collect(),
            anchors: input.runs.iter().map(|r| r.anchor.coords).collect(),
            headings: input
                .runs
                .iter()
                .map(|r| r.samples.iter().map(|s| s.heading).collect())
                .collect(),
        };
        let pb = Problem {
            input,
            centre,
            gauge: Gauge::new(st0.legs.clone(), heights_ref),
            n_sensors: input.sensors.len(),
            n_legs: nl,
            n_frame: if input.frame_tilt { 2 } else { 0 },
        };
        (pb, st0)
    }
}

impl Problem<'_> {
    pub(super) fn n_shared(&self) -> usize {
        3 * self.n_sensors + 2 * self.n_legs + self.n_frame
    }

    pub(super) fn leg_col(&self, l: usize) -> usize {
        3 * self.n_sensors + 2 * l
    }

    pub(super) fn frame_col(&self) -> usize {
        3 * self.n_sensors + 2 * self.n_legs
    }

    pub(super) fn n_reduced(&self) -> usize {
        self.n_shared() + 5 * self.input.runs.len()
    }

    /// Sum of squared image residuals and their count, in total and per run (the runs on the
    /// machine's cores, summed in run order: the same bits as one after the other).
    pub(super) fn image_cost(&self, st: &State) -> Option<(f64, usize, Vec<SumCount>)> {
        let runs: Vec<(usize, &SwivelRun)> = self.input.runs.iter().enumerate().collect();
        let per_run = crate::parallel::in_parallel(&runs, |&(j, run)| {
            let (mut c, mut m) = (0.0, 0);
            for (n, smp) in run.samples.iter().enumerate() {
                for o in &smp.observations {
                    let pj = point_jacobian(&st.point(j, run, n, o))?;
                    c += pj.residual[0].powi(2) + pj.residual[1].powi(2);
                    m += 2;
                }
            }
            Some((c, m))
        })
        .into_iter()
        .collect::<Option<Vec<SumCount>>>()?;
        let mut total = 0.0;
        let mut count = 0;
        for &(c, m) in &per_run {
            total += c;
            count += m;
        }
        Some((total, count, per_run))
    }

    pub(super) fn cost(&self, st: &State) -> Option<f64> {
        let (img, _, _) = self.image_cost(st)?;
        let w = 1.0 / self.input.sigma_image.powi(2);
        let pri: f64 = self.priors(st).iter().map(|(r, _)| r * r).sum();
        Some(img * w + pri)
    }

    /// Run `j`'s part of the reduced normal equations with damping `lambda`: its image points'
    /// `JᵀJ` and `Jᵀr` over the reduced unknowns, and the Schur complement of its headings
    /// (what their elimination subtracts from both, each sample's heading step damped by
    /// `1 + lambda`), with the pieces to recover those heading steps.
    fn run_normal(
        &self,
        st: &State,
        j: usize,
        run: &SwivelRun,
        lambda: f64,
    ) -> Result<RunNormal, BundleError> {
        let nr = self.n_reduced();
        let ns = self.n_shared();
        let wi = 1.0 / self.input.sigma_image;
        let mut h = DMatrix::<f64>::zeros(nr, nr);
        let mut g = DVector::<f64>::zeros(nr);
        let mut schur = DMatrix::<f64>::zeros(nr, nr);
        let mut schur_g = DVector::<f64>::zeros(nr);
        let mut headings = Vec::with_capacity(run.samples.len());
        // One observation's row over the reduced unknowns: 3 sensor + 2 leg + ≤ 2 frame + 5 run
        // columns, on the stack (a heap row per observation cost more than filling it).
        let mut row = [(0usize, 0.0f64); 12];
        // One sample's merged heading column and its nonzero rows, reused from sample to sample
        // (only the entries a sample touched are cleared after it).
        let mut col = DVector::<f64>::zeros(nr);
        let mut nz: Vec<usize> = Vec::with_capacity(nr);
        let mut hbp: Vec<(usize, f64)> = Vec::new();
        for (n, smp) in run.samples.iter().enumerate() {
            // The sample's rows over the reduced unknowns, and its heading's entries.
            let mut hpp = 0.0;
            let mut gp = 0.0;
            hbp.clear();
            for o in &smp.observations {
                let pj = point_jacobian(&st.point(j, run, n, o)).ok_or(BundleError::Behind)?;
                for k in 0..2 {
                    let mut len = 0;
                    let mut put = |col: usize, v: f64| {
                        row[len] = (col, v);
                        len += 1;
                    };
                    for c in 0..3 {
                        put(3 * o.sensor + c, pj.d_sensor[k][c] * wi);
                    }
                    let lc = self.leg_col(run.leg);
                    put(lc, pj.d_leg[k][0] * wi);
                    put(lc + 1, pj.d_leg[k][1] * wi);
                    for c in 0..self.n_frame {
                        put(self.frame_col() + c, pj.d_frame[k][c] * wi);
                    }
                    for q in 0..5 {
                        put(ns + 5 * j + q, pj.d_run[k][q] * wi);
                    }
                    let row = &row[..len];
                    let r = pj.residual[k] * wi;
                    let jp = pj.d_heading[k] * wi;
                    for &(a, va) in row {
                        g[a] += va * r;
                        for &(b, vb) in row {
                            h[(a, b)] += va * vb;
                        }
                        hbp.push((a, va * jp));
                    }
                    hpp += jp * jp;
                    gp += jp * r;
                }
            }
            // The heading's elimination: a rank-one term over the columns it couples to.
            let d = hpp * (1.0 + lambda) + 1e-300;
            for &(a, x) in &hbp {
                col[a] += x;
            }
            nz.clear();
            nz.extend((0..nr).filter(|&a| col[a] != 0.0));
            for &a in &nz {
                schur_g[a] += col[a] * gp / d;
                for &b in &nz {
                    schur[(a, b)] += col[a] * col[b] / d;
                }
            }
            headings.push((d, nz.iter().map(|&a| (a, col[a])).collect::<Vec<_>>(), gp));
            for &(a, _) in &hbp {
                col[a] = 0.0;
            }
        }
        Ok(RunNormal {
            h,
            g,
            schur,
            schur_g,
            headings,
        })
    }

    /// The reduced normal equations (headings eliminated) with damping `lambda`, and the
    /// pieces to recover the heading steps. Each run's part is computed on one of the
    /// machine's cores ([`Problem::run_normal`]) and the parts are summed in run order, so the
    /// step does not depend on the number of cores.
    #[allow(clippy::type_complexity)]
    pub(super) fn step(&self, st: &State, lambda: f64) -> Result<(DVector<f64>, Vec<Vec<f64>>), BundleError> {
        let nr = self.n_reduced();
        let runs: Vec<(usize, &SwivelRun)> = self.input.runs.iter().enumerate().collect();
        let parts = crate::parallel::in_parallel(&runs, |&(j, run)| self.run_normal(st, j, run, lambda))
            .into_iter()
            .collect::<Result<Vec<RunNormal>, BundleError>>()?;
        let mut h = DMatrix::<f64>::zeros(nr, nr);
        let mut g = DVector::<f64>::zeros(nr);
        for p in &parts {
            h += &p.h;
            g += &p.g;
        }
        for (r, grad) in self.priors(st) {
            for &(a, va) in &grad {
                g[a] += va * r;
                for &(b, vb) in &grad {
                    h[(a, b)] += va * vb;
                }
            }
        }
        // Marquardt damping on the diagonal, then the Schur complement of the headings.
        let max_diag = (0..nr).map(|i| h[(i, i)]).fold(0.0, f64::max).max(1e-300);
        for i in 0..nr {
            let d = h[(i, i)].max(1e-12 * max_diag);
            h[(i, i)] += lambda * d;
        }
        for p in &parts {
            h -= &p.schur;
            g -= &p.schur_g;
        }
        let chol = h.cholesky().ok_or(BundleError::Singular)?;
        let db = -chol.solve(&g);
        if !db.iter().all(|x| x.is_finite()) {
            return Err(BundleError::Singular);
        }
        let dpsi: Vec<Vec<f64>> = parts
            .iter()
            .map(|p| {
                p.headings
                    .iter()
                    .map(|(d, col, gp)| {
                        let coupling: f64 = col.iter().map(|&(a, x)| x * db[a]).sum();
                        -(gp + coupling) / d
                    })
                    .collect()
            })
            .collect();
        Ok((db, dpsi))
    }

    pub(super) fn apply(&self, st: &State, db: &DVector<f64>, dpsi: &[Vec<f64>]) -> State {
        let mut out = st.clone();
        for (i, s) in out.sensors.iter_mut().enumerate() {
            for c in 0..3 {
                s[c] += db[3 * i + c];
            }
        }
        for (l, p) in out.legs.iter_mut().enumerate() {
            p.x += db[self.leg_col(l)];
            p.y += db[self.leg_col(l) + 1];
        }
        if self.n_frame > 0 {
            let f = self.frame_col();
            let d = Vector3::new(db[f], db[f + 1], 0.0);
            out.frame = nearest_rotation(&(exp(&d) * out.frame));
        }
        let ns = self.n_shared();
        for j in 0..self.input.runs.len() {
            let d = Vector3::new(db[ns + 5 * j], db[ns + 5 * j + 1], 0.0);
            out.tilts[j] = nearest_rotation(&(out.tilts[j] * exp(&d)));
            out.anchors[j] += Vector3::new(db[ns + 5 * j + 2], db[ns + 5 * j + 3], db[ns + 5 * j + 4]);
            for (psi, dp) in out.headings[j].iter_mut().zip(&dpsi[j]) {
                *psi += dp;
            }
        }
        out
    }
}

fn check(input: &BundleInput) -> Result<(), BundleError> {
    let (ns, nl) = (input.sensors.len(), input.legs.len());
    let finite3 = |v: &[Point<B>]| v.iter().all(Point::is_finite);
    let positive = |x: f64| x > 0.0 && x.is_finite();
    let ok = finite3(input.sensors)
        && finite3(input.legs)
        && positive(input.sigma_image)
        && positive(input.sigma_distance);
    if !ok {
        return Err(BundleError::NotFinite);
    }
    if input.distances.is_empty() {
        return Err(BundleError::NoScale);
    }
    for &(a, b, len) in input.distances {
        if a >= nl || b >= nl {
            return Err(BundleError::BadLeg(a.max(b), nl));
        }
        if !len.is_finite() {
            return Err(BundleError::NotFinite);
        }
    }
    if input.runs.iter().all(|r| r.samples.is_empty()) {
        return Err(BundleError::NoData);
    }
    let mut seen = vec![false; ns];
    for r in input.runs {
        if r.leg >= nl {
            return Err(BundleError::BadLeg(r.leg, nl));
        }
        if !(r.tilt.matrix().iter().all(|x| x.is_finite()) && r.anchor.is_finite()) {
            return Err(BundleError::NotFinite);
        }
        for s in &r.samples {
            if !(s.heading.is_finite() && s.rate.is_finite()) {
                return Err(BundleError::NotFinite);
            }
            for o in &s.observations {
                if o.sensor >= ns {
                    return Err(BundleError::BadSensor(o.sensor, ns));
                }
                if !(o.image.is_finite() && o.dt.iter().all(|x| x.is_finite())) {
                    return Err(BundleError::NotFinite);
                }
                seen[o.sensor] = true;
            }
        }
    }
    if let Some(i) = seen.iter().position(|&x| !x) {
        return Err(BundleError::Unseen(i));
    }
    Ok(())
}

/// One adjustment, the frame tilt starting at `frame0`, the heights' gauge (mean, and slope
/// with the tilt) referring to `heights_ref` (one per sensor).
pub(super) fn solve(
    input: &BundleInput,
    frame0: Matrix3<f64>,
    heights_ref: &[Point<B>],
) -> Result<BundleSolution, BundleError> {
    check(input)?;
    let (pb, st0) = Problem::new(input, frame0, heights_ref);
    let (img0, count, _) = pb.image_cost(&st0).ok_or(BundleError::Behind)?;
    let rms_before = (img0 / count.max(1) as f64).sqrt();
    let mut st = st0;
    let mut cost = pb.cost(&st).ok_or(BundleError::Behind)?;
    let mut lambda = 1e-6;
    let mut iterations = 0;
    while iterations < input.max_iterations {
        iterations += 1;
        let (db, dpsi) = match pb.step(&st, lambda) {
            Ok(x) => x,
            Err(BundleError::Singular) if lambda < 1e6 => {
                lambda *= 10.0;
                continue;
            }
            Err(e) => return Err(e),
        };
        let step = dpsi.iter().flatten().fold(db.amax(), |m, x| m.max(x.abs()));
        let trial = pb.apply(&st, &db, &dpsi);
        match pb.cost(&trial) {
            Some(c) if c <= cost => {
                let decrease = cost - c;
                st = trial;
                cost = c;
                lambda = (lambda / 10.0).max(1e-12);
                if decrease <= CONVERGED * cost.max(1e-300) || step < ROUNDING_STEP {
                    break;
                }
            }
            // A step this small that raises the cost is rounding at the minimum, not a sign
            // that more damping would help: raising λ to its cap would only repeat it.
            _ if step < ROUNDING_STEP => break,
            _ => {
                lambda *= 10.0;
                if lambda > 1e8 {
                    break;
                }
            }
        }
    }
    let (img, _, per_run) = pb.image_cost(&st).ok_or(BundleError::Behind)?;
    let back = |v: &Vector3<f64>| Point::from_coords(v + pb.centre);
    let distance_residuals = input
        .distances
        .iter()
        .map(|&(a, b, len)| (st.legs[a] - st.legs[b]).xy().norm() - len)
        .collect();
    Ok(BundleSolution {
        sensors: st.sensors.iter().map(back).collect(),
        legs: st.legs.iter().map(back).collect(),
        // Every update goes through `nearest_rotation`: rotations.
        frame_tilt: Rotation::from_matrix_unchecked(st.frame),
        runs: (0..input.runs.len())
            .map(|j| RunSolution {
                tilt: Rotation::from_matrix_unchecked(st.tilts[j]),
                anchor: Point::from_coords(st.anchors[j]),
                headings: st.headings[j].clone(),
                rms: (per_run[j].0 / per_run[j].1.max(1) as f64).sqrt(),
            })
            .collect(),
        rms_before,
        rms_after: (img / count.max(1) as f64).sqrt(),
        distance_residuals,
        observations: count / 2,
        iterations,
        rejected: 0,
    })
}

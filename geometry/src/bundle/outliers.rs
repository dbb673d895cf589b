//! The outlier passes: image points far off the solution (reflections, mis-paired hits) are
//! dropped and the adjustment repeated, when the caller asks ([`BundleInput::reject_sigmas`]);
//! plain least squares otherwise.
//!
//! Every pass judges every point — the dropped ones too — at the latest solution, so a good
//! point that a gross outlier pushed off the first fit comes back; and it stops when the kept
//! set stops changing. The σ the threshold is a multiple of is robust (from the median residual
//! norm), so the outliers being looked for do not inflate it.

use super::solver::solve;
use super::{
    point_jacobian, BundleError, BundleInput, BundleSolution, Observation, PointInputs, SwivelRun,
    SwivelSample,
};

/// Passes of outlier rejection at most.
pub const MAX_REJECT_PASSES: usize = 4;

/// The threshold calibrations use ([`BundleInput::reject_sigmas`]): image points further off
/// than this many robust σ after a first solution are dropped (reflections); for Gaussian noise
/// that is about four in a million.
pub const REJECT_SIGMAS: f64 = 5.0;

/// The passes after the `first` solution, points beyond `k` robust σ dropped (see the module
/// notes); `rms_before` stays the first solution's.
pub(super) fn reject(
    input: &BundleInput,
    first: BundleSolution,
    k: f64,
) -> Result<BundleSolution, BundleError> {
    let rms_before = first.rms_before;
    let mut current = first;
    let mut kept_before: Option<Vec<bool>> = None;
    for _ in 0..MAX_REJECT_PASSES {
        let keep = inliers(input, &current, k, kept_before.as_deref())?;
        if kept_before.as_ref() == Some(&keep) || (kept_before.is_none() && keep.iter().all(|&x| x)) {
            break;
        }
        let mut flags = keep.iter();
        let runs: Vec<SwivelRun> = input
            .runs
            .iter()
            .zip(&current.runs)
            .map(|(run, sol)| SwivelRun {
                leg: run.leg,
                tilt: sol.tilt,
                anchor: sol.anchor,
                // A sample may lose all its points: its heading then stays put (no Jacobian).
                samples: run
                    .samples
                    .iter()
                    .zip(&sol.headings)
                    .map(|(smp, &heading)| SwivelSample {
                        observations: smp
                            .observations
                            .iter()
                            .filter(|_| *flags.next().unwrap_or(&true))
                            .copied()
                            .collect(),
                        heading,
                        rate: smp.rate,
                    })
                    .collect(),
            })
            .collect();
        // Each pass starts from the latest solution, whose legs keep the start's gauge.
        let iterations = current.iterations;
        current = solve(
            &BundleInput {
                sensors: &current.sensors,
                legs: &current.legs,
                runs: &runs,
                ..*input
            },
            *current.frame_tilt.matrix(),
            // The heights' gauge stays the input's: it is not a pure gauge for the distances
            // between sensors and legs, so it must not follow an outlier-pulled first pass.
            input.sensors,
        )?;
        current.iterations += iterations;
        current.rejected = keep.iter().filter(|&&x| !x).count();
        kept_before = Some(keep);
    }
    current.rms_before = rms_before;
    Ok(current)
}

/// Which image points (in input order) lie within `k` robust σ at `sol`. The σ comes from the
/// median residual norm (for a 2-D Gaussian residual the median norm is σ·√(2 ln 2)), so the
/// outliers do not inflate it.
///
/// A sample whose points were all dropped last time (`kept`) has a stale heading; it gets a
/// fresh one from all its points first, so that its good points can come back.
fn inliers(
    input: &BundleInput,
    sol: &BundleSolution,
    k: f64,
    kept: Option<&[bool]>,
) -> Result<Vec<bool>, BundleError> {
    let mut norms = Vec::new();
    let mut flag = 0;
    for (run, rs) in input.runs.iter().zip(&sol.runs) {
        let p = sol.legs[run.leg].coords;
        for (smp, &psi0) in run.samples.iter().zip(&rs.headings) {
            let m = smp.observations.len();
            let stale = kept.is_some_and(|f| f[flag..flag + m].iter().all(|&x| !x));
            flag += m;
            // One point's residual and Jacobian at a heading.
            let at = |o: &Observation, heading: f64| {
                point_jacobian(&PointInputs {
                    sensor: &sol.sensors[o.sensor].coords,
                    leg: &p,
                    frame: sol.frame_tilt.matrix(),
                    tilt: rs.tilt.matrix(),
                    anchor: &rs.anchor.coords,
                    heading,
                    rate: smp.rate,
                    obs: o,
                })
                .ok_or(BundleError::Behind)
            };
            let mut psi = psi0;
            if stale {
                // The heading from each point alone (Gauss–Newton), then their median: one
                // outlier among the sample's points does not move it.
                let mut each = Vec::with_capacity(m);
                for o in &smp.observations {
                    let mut a = psi0;
                    for _ in 0..10 {
                        let pj = at(o, a)?;
                        let jj = pj.d_heading[0].powi(2) + pj.d_heading[1].powi(2);
                        if jj > 0.0 {
                            a -= (pj.d_heading[0] * pj.residual[0] + pj.d_heading[1] * pj.residual[1]) / jj;
                        }
                    }
                    each.push(a);
                }
                each.sort_by(f64::total_cmp);
                if m > 0 {
                    psi = 0.5 * (each[(m - 1) / 2] + each[m / 2]);
                }
            }
            for o in &smp.observations {
                let pj = at(o, psi)?;
                norms.push(pj.residual[0].hypot(pj.residual[1]));
            }
        }
    }
    let mut sorted = norms.clone();
    sorted.sort_by(f64::total_cmp);
    let sigma = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0) / (2.0 * std::f64::consts::LN_2).sqrt();
    // The floor (1 nrad ≈ 1 nm at a metre) keeps exact data from rejecting their rounding.
    let limit = (k * sigma).max(1e-9);
    Ok(norms.iter().map(|&r| r <= limit).collect())
}

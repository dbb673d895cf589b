//! The residuals beside the images: the hand-measured leg distances and the gauge conditions.
//!
//! The images cannot tell the frame from a copy of it turned about z, shifted in the plane or
//! scaled (scaling moves the sensor plane along the swivel axis, which nothing sees). So:
//!
//! * the scale comes only from the measured leg distances, residuals with their σ;
//! * turn and shift are pinned by three residuals that hold the legs' centroid and mean bearing
//!   at the start values — pure gauge conditions, zero at the optimum, so they bias nothing;
//! * the sensors' mean height is a shift along the swivel axis, which the anchors absorb: it is
//!   held at the start;
//! * a tilt `T` of the frame on the table images exactly like sensor positions `T s` with the
//!   legs' height differences absorbed by the anchors, i.e. like a common slope of the sensors'
//!   heights: with `T` estimated, the heights keep the start's slope (two more residuals) and
//!   `T` takes the rest. Which one is true the images cannot tell.
//!
//! Without the gauge conditions the normal equations are singular in those directions.

use super::solver::{Problem, State};
use crate::frames::{Point, B};
use nalgebra::Vector3;

/// What the gauge conditions hold the solution to, in the solver's coordinates.
#[derive(Debug, Clone)]
pub(super) struct Gauge {
    /// Start legs, their centroid and their spread (sum of squared distances from it).
    legs0: Vec<Vector3<f64>>,
    legs0_centroid: Vector3<f64>,
    legs0_spread: f64,
    /// Start sensor z, and per sensor the weights of the height-slope gauge (x and y).
    sensors0_z: Vec<f64>,
    slope_weights: Vec<[f64; 2]>,
}

impl Gauge {
    /// From the start legs and the sensors whose heights' mean and slope are to be kept.
    pub(super) fn new(legs0: Vec<Vector3<f64>>, heights_ref: &[Point<B>]) -> Gauge {
        let nl = legs0.len();
        let legs0_centroid = legs0.iter().sum::<Vector3<f64>>() / nl as f64;
        let legs0_spread = (legs0
            .iter()
            .map(|p| (p - legs0_centroid).xy().norm_squared())
            .sum::<f64>())
        .max(1e-12);
        // Height-slope gauge weights: the sensors' start x and y about their mean, each scaled to
        // unit norm (so a slope residual is a height, weighted like the distances).
        let ns = heights_ref.len();
        let reference: Vec<Vector3<f64>> = heights_ref.iter().map(|p| p.coords).collect();
        let s_mean = reference.iter().sum::<Vector3<f64>>() / ns as f64;
        let mut slope_weights = vec![[0.0; 2]; ns];
        for k in 0..2 {
            let norm = reference
                .iter()
                .map(|s| (s[k] - s_mean[k]).powi(2))
                .sum::<f64>()
                .sqrt()
                .max(1e-12);
            for (w, s) in slope_weights.iter_mut().zip(&reference) {
                w[k] = (s[k] - s_mean[k]) / norm;
            }
        }
        Gauge {
            legs0,
            legs0_centroid,
            legs0_spread,
            sensors0_z: reference.iter().map(|s| s.z).collect(),
            slope_weights,
        }
    }
}

impl Problem<'_> {
    /// Prior residuals (already weighted) with their gradients over the shared unknowns.
    pub(super) fn priors(&self, st: &State) -> Vec<(f64, Vec<(usize, f64)>)> {
        let leg_col = |l: usize, k: usize| self.leg_col(l) + k;
        let gauge = &self.gauge;
        let mut out = Vec::new();
        let sd = self.input.sigma_distance;
        for &(a, b, len) in self.input.distances {
            let d = st.legs[a] - st.legs[b];
            // In the plane, as `legs` measures them (leg tips may differ in height).
            let dxy = Vector3::new(d.x, d.y, 0.0);
            let r = dxy.norm();
            let u = if r > 0.0 { dxy / r } else { Vector3::zeros() };
            out.push((
                (r - len) / sd,
                vec![
                    (leg_col(a, 0), u.x / sd),
                    (leg_col(a, 1), u.y / sd),
                    (leg_col(b, 0), -u.x / sd),
                    (leg_col(b, 1), -u.y / sd),
                ],
            ));
        }
        // Gauge: centroid and mean bearing of the legs held at the start (pure gauge conditions,
        // zero at the optimum; the σ only sets their numerical weight).
        let nl = self.n_legs as f64;
        let centroid = st.legs.iter().sum::<Vector3<f64>>() / nl;
        for k in 0..2 {
            let g: Vec<(usize, f64)> = (0..self.n_legs).map(|l| (leg_col(l, k), 1.0 / nl / sd)).collect();
            out.push(((centroid[k] - gauge.legs0_centroid[k]) / sd, g));
        }
        let mut bearing = 0.0;
        let mut g = Vec::new();
        for (l, (p, p0)) in st.legs.iter().zip(&gauge.legs0).enumerate() {
            let a = p0 - gauge.legs0_centroid;
            let b = p - gauge.legs0_centroid;
            bearing += (a.x * b.y - a.y * b.x) / gauge.legs0_spread;
            g.push((
                leg_col(l, 0),
                -a.y / gauge.legs0_spread / sd * gauge.legs0_spread.sqrt(),
            ));
            g.push((
                leg_col(l, 1),
                a.x / gauge.legs0_spread / sd * gauge.legs0_spread.sqrt(),
            ));
        }
        // Bearing (rad) times the legs' RMS radius: a length, weighted like the distances.
        out.push((bearing * gauge.legs0_spread.sqrt() / sd, g));
        // Gauge: the sensors' mean height (a shift along the swivel axis, which the anchors
        // absorb) held at the start.
        let ns = self.n_sensors as f64;
        let mean_dz = (0..self.n_sensors)
            .map(|i| st.sensors[i].z - gauge.sensors0_z[i])
            .sum::<f64>()
            / ns;
        out.push((
            mean_dz / sd,
            (0..self.n_sensors).map(|i| (3 * i + 2, 1.0 / ns / sd)).collect(),
        ));
        // Gauge, with the frame tilt: a tilt of B on the table and a common slope of the
        // sensors' heights image the same to first order, so the heights keep the frame
        // file's slope and the tilt takes the rest.
        if self.n_frame > 0 {
            for k in 0..2 {
                let r: f64 = (0..self.n_sensors)
                    .map(|i| (st.sensors[i].z - gauge.sensors0_z[i]) * gauge.slope_weights[i][k])
                    .sum();
                out.push((
                    r / sd,
                    (0..self.n_sensors)
                        .map(|i| (3 * i + 2, gauge.slope_weights[i][k] / sd))
                        .collect(),
                ));
            }
        }
        out
    }
}

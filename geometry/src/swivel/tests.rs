//! Tests of the sensor solve and the joint adjustment, on the seed paper's square frame.

use super::joint::JointProblem;
use super::sensor::SensorProblem;
use super::*;
use crate::frames::{Point, B};
use crate::legs::Gauge;
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Dyn, Vector2};

fn dense(m: &nalgebra::OMatrix<f64, Dyn, nalgebra::U2>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), 2, |r, c| m[(r, c)])
}

const LEGS: [Point<B>; 4] = [
    Point::new(0.0, 0.0, 0.0),
    Point::new(-0.0015, 0.3159, 0.0),
    Point::new(0.3151, 0.3130, 0.0),
    Point::new(0.3140, -0.0012, 0.0),
];

fn pts<const N: usize>(v: [[f64; 3]; N]) -> [Point<B>; N] {
    v.map(Point::from)
}

#[test]
fn exact_ratios_give_exact_positions() {
    let truth = pts([
        [0.0418, 0.0400, 0.035],
        [0.0406, 0.2736, 0.035],
        [0.2712, 0.2716, 0.05],
        [0.2729, 0.0403, 0.0],
    ]);
    let design = pts([
        [0.0415, 0.0415, 0.035],
        [0.0415, 0.2725, 0.035],
        [0.2725, 0.2725, 0.05],
        [0.2725, 0.0415, 0.0],
    ]);
    let ratios: Vec<Vec<LegRatio>> = truth.iter().map(|s| axis_ratios(&LEGS, *s)).collect();
    for (k, sol) in solve_sensors(&LEGS, &ratios, &design).into_iter().enumerate() {
        let sol = sol.unwrap();
        for c in 0..3 {
            assert!(
                (sol.position.coords[c] - truth[k].coords[c]).abs() < 1e-12,
                "{k}: {:?} vs {:?}",
                sol.position,
                truth[k]
            );
        }
        assert!(sol.rms < 1e-12);
    }
    // Three legs suffice.
    let three: Vec<LegRatio> = axis_ratios(&LEGS[..3], truth[0]);
    let sol = solve_sensor(&LEGS[..3], &three, design[0]).unwrap();
    assert!(
        (sol.position.x() - truth[0].x()).abs() < 1e-10 && (sol.position.y() - truth[0].y()).abs() < 1e-10
    );
}

#[test]
fn analytic_jacobian_matches_finite_differences() {
    let mut p = SensorProblem {
        legs: LEGS.iter().map(Point::xy).collect(),
        rho: vec![0.18, 0.7, 1.0, 0.72],
        max: 2,
        p: Vector2::new(0.05, 0.03),
    };
    let analytic = p.jacobian().unwrap();
    let numeric = levenberg_marquardt::differentiate_numerically(&mut p).unwrap();
    assert!((dense(&analytic) - dense(&numeric)).amax() < 1e-7);
}

#[test]
fn degenerate_cases_are_errors() {
    let s = Point::new(0.05, 0.05, 0.03);
    let r = axis_ratios(&LEGS, s);
    assert_eq!(solve_sensor(&LEGS, &r[..2], s), Err(SwivelError::TooFewLegs(2)));
    let mut bad = r.clone();
    bad[0].rho = 1.5;
    assert!(matches!(
        solve_sensor(&LEGS, &bad, s),
        Err(SwivelError::BadRatio { leg: 0, .. })
    ));
    let mut dup = r.clone();
    dup[1].leg = 0;
    assert_eq!(solve_sensor(&LEGS, &dup, s), Err(SwivelError::DuplicateLeg(0)));
    let mut noref = r.clone();
    for x in noref.iter_mut() {
        x.rho *= 0.9;
    }
    assert_eq!(solve_sensor(&LEGS, &noref, s), Err(SwivelError::NoReference));
    // A sensor right above leg 0.
    let on = Point::new(0.0001, 0.0, 0.03);
    let r = axis_ratios(&LEGS, on);
    assert!(matches!(
        solve_sensor(&LEGS, &r, Point::new(0.01, 0.01, 0.03)),
        Err(SwivelError::OnAxis { leg: 0, .. })
    ));
}

/// Measured distances (leg a, leg b, length), ratios per sensor, true sensor positions.
type JointCase = (Vec<(usize, usize, f64)>, Vec<Vec<LegRatio>>, [Point<B>; 4]);

fn joint_case(noise: [f64; 6]) -> JointCase {
    let truth = pts([
        [0.0418, 0.0400, 0.035],
        [0.0406, 0.2736, 0.035],
        [0.2712, 0.2716, 0.035],
        [0.2729, 0.0403, 0.035],
    ]);
    let pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    let d = pairs
        .iter()
        .zip(noise)
        .map(|(&(a, b), e)| (a, b, LEGS[a].distance_xy(&LEGS[b]) + e))
        .collect();
    (d, truth.iter().map(|s| axis_ratios(&LEGS, *s)).collect(), truth)
}

#[test]
fn joint_jacobian_matches_finite_differences() {
    let (d, r, truth) = joint_case([0.0; 6]);
    let legs2: Vec<[f64; 2]> = LEGS.iter().map(|p| [p.x() + 0.001, p.y() - 0.002]).collect();
    let gauge = Gauge::through(&legs2).unwrap();
    let mut params = gauge.params_of(&legs2);
    params[2] += 0.003;
    for s in &truth {
        params.extend_from_slice(&[s.x() + 0.002, s.y() - 0.001]);
    }
    let refs = r
        .iter()
        .map(|x| x.iter().position(|y| y.rho == 1.0).unwrap())
        .collect();
    let mut p = JointProblem {
        gauge,
        distances: d,
        ratios: r,
        refs,
        wd: 5000.0,
        wr: 20000.0,
        p: DVector::from_vec(params),
    };
    let analytic = p.jacobian().unwrap();
    let numeric = levenberg_marquardt::differentiate_numerically(&mut p).unwrap();
    let scale = analytic.amax();
    assert!((analytic - numeric).amax() < 1e-6 * scale);
}

#[test]
fn joint_adjustment_recovers_exact_data_and_beats_noisy_distances() {
    // Exact data, started from a distorted leg set: exact recovery (up to the gauge).
    let (d, r, truth) = joint_case([0.0; 6]);
    let start_legs: Vec<Point<B>> = LEGS
        .iter()
        .map(|p| Point::new(p.x() + 0.001, p.y() - 0.0005, 0.0))
        .collect();
    let design = pts([
        [0.0, 0.0, 0.0],
        [0.0, 0.314, 0.0],
        [0.314, 0.314, 0.0],
        [0.314, 0.0, 0.0],
    ]);
    let starts = pts([
        [0.0415, 0.0415, 0.035],
        [0.0415, 0.2725, 0.035],
        [0.2725, 0.2725, 0.035],
        [0.2725, 0.0415, 0.035],
    ]);
    let input = JointInput {
        legs: &start_legs,
        design_legs: &design,
        distances: &d,
        ratios: &r,
        starts: &starts,
        sigma_distance: 2e-4,
        sigma_radius: 2e-5,
    };
    let sol = solve_joint(&input).unwrap();
    let h = |a: Point<B>, b: Point<B>| a.distance_xy(&b);
    for (i, s) in sol.sensors.iter().enumerate() {
        for (leg, true_leg) in sol.legs.iter().zip(&LEGS) {
            assert!((h(s.position, *leg) - h(truth[i], *true_leg)).abs() < 1e-10);
        }
    }
    // Distances with 0.2 mm errors: the joint solve is closer to the truth than legs from
    // distances followed by the per-sensor solve.
    let (d, r, truth) = joint_case([2e-4, -1.5e-4, 1e-4, -2.5e-4, 1.8e-4, -1e-4]);
    let joint = solve_joint(&JointInput {
        distances: &d,
        ratios: &r,
        ..input.clone()
    })
    .unwrap();
    let frame = crate::rig::FrameSpec {
        name: None,
        sensors: vec![],
        legs: (0..4)
            .map(|k| crate::rig::LegSpec {
                name: format!("l{k}"),
                position: design[k],
                design: None,
            })
            .collect(),
        distances: d
            .iter()
            .map(|&(a, b, len)| crate::rig::DistanceSpec {
                between: [format!("l{a}"), format!("l{b}")],
                length: len,
            })
            .collect(),
    };
    let legs = crate::legs::solve_legs(&frame).unwrap().positions;
    let worst = |legs: &[Point<B>], sensors: &[Point<B>]| {
        let mut w = 0.0f64;
        for (i, s) in sensors.iter().enumerate() {
            for j in 0..4 {
                w = w.max((h(*s, legs[j]) - h(truth[i], LEGS[j])).abs());
            }
        }
        w
    };
    let seq: Vec<Point<B>> = solve_sensors(&legs, &r, &starts)
        .into_iter()
        .map(|x| x.unwrap().position)
        .collect();
    let jp: Vec<Point<B>> = joint.sensors.iter().map(|x| x.position).collect();
    let (ws, wj) = (worst(&legs, &seq), worst(&joint.legs, &jp));
    assert!(wj < ws, "joint {wj:e} vs sequential {ws:e}");
}

/// Eq. 7 taken literally (distance from the leg tip, z included), solved by Gauss–Newton
/// with a numeric Jacobian: only here to measure how far it is from the physics.
fn solve_tip_model(rho: &[LegRatio], z: f64, start: [f64; 2]) -> [f64; 2] {
    let k = rho.iter().position(|r| r.rho == 1.0).unwrap();
    let f = |p: [f64; 2]| -> Vec<f64> {
        let d = |j: usize| ((p[0] - LEGS[j].x()).powi(2) + (p[1] - LEGS[j].y()).powi(2) + z * z).sqrt();
        (0..4)
            .filter(|&j| j != k)
            .map(|j| d(j) - rho[j].rho * d(k))
            .collect()
    };
    let mut p = start;
    for _ in 0..50 {
        let f0 = f(p);
        let h = 1e-7;
        let col = |c: usize| -> Vec<f64> {
            let mut q = p;
            q[c] += h;
            f(q).iter().zip(&f0).map(|(a, b)| (a - b) / h).collect()
        };
        let (j0, j1) = (col(0), col(1));
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let (a, b, c) = (dot(&j0, &j0), dot(&j0, &j1), dot(&j1, &j1));
        let (g0, g1) = (dot(&j0, &f0), dot(&j1, &f0));
        let det = a * c - b * b;
        p = [p[0] - (c * g0 - b * g1) / det, p[1] - (a * g1 - b * g0) / det];
    }
    p
}

#[test]
fn the_papers_tip_distance_model_is_millimetres_off() {
    let truth = Point::new(0.0418, 0.0400, 0.035);
    let r = axis_ratios(&LEGS, truth);
    let tip = solve_tip_model(&r, truth.z(), [truth.x() + 0.001, truth.y() - 0.001]);
    let off = (tip[0] - truth.x()).hypot(tip[1] - truth.y());
    assert!(off > 8e-3 && off < 11e-3, "tip model off by {off}");
    let axis = solve_sensor(&LEGS, &r, Point::new(0.0415, 0.0415, 0.035))
        .unwrap()
        .position;
    assert!(axis.distance_xy(&truth) < 1e-12);
}

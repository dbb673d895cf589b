//! Tests of the bundle adjustment, on a simulated square frame swivelled about each leg.

use super::model::rz;
use super::solver::{Problem, State};
use super::*;
use crate::frames::{BToC, Point, Rotation, B};
use crate::pose::testdata::Lcg;
use crate::so3::exp;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

struct World {
    sensors: Vec<Point<B>>,
    legs: Vec<Point<B>>,
    distances: Vec<(usize, usize, f64)>,
    runs: Vec<SwivelRun>,
}

fn dist(a: &Point<B>, b: &Point<B>) -> f64 {
    a.distance(b)
}

/// A rotation from a matrix the test made of rotations.
fn rot<F, T>(m: Matrix3<f64>) -> Rotation<F, T> {
    Rotation::from_matrix_unchecked(m)
}

/// The seed paper's square frame, each leg swivelled in front of a lighthouse 1 m away,
/// observations with θ and φ struck up to 0.6 ms after the sample time.
fn world(rng: &mut Lcg, samples: usize) -> World {
    world_with(rng, samples, &[0.035; 4], &Matrix3::identity())
}

/// [`world`] with the sensors at `heights` and the frame tilted by `frame` on the table.
fn world_with(rng: &mut Lcg, samples: usize, heights: &[f64; 4], frame: &Matrix3<f64>) -> World {
    let sensors = vec![
        Point::new(0.0418, 0.0400, heights[0]),
        Point::new(0.0406, 0.2736, heights[1]),
        Point::new(0.2712, 0.2716, heights[2]),
        Point::new(0.2729, 0.0403, heights[3]),
    ];
    let legs = vec![
        Point::new(0.0, 0.0, 0.0),
        Point::new(-0.0015, 0.3159, 0.0),
        Point::new(0.3151, 0.3130, 0.0),
        Point::new(0.3140, -0.0012, 0.0),
    ];
    let mut distances = Vec::new();
    for a in 0..4 {
        for b in a + 1..4 {
            distances.push((a, b, dist(&legs[a], &legs[b])));
        }
    }
    let mut runs = Vec::new();
    for (leg, leg_pos) in legs.iter().enumerate() {
        // Looking down at the table ~60° from its normal, the table normal roughly −y_C.
        let tilt = exp(&Vector3::new(
            -2.0 + rng.range(-0.1, 0.1),
            rng.range(-0.2, 0.2),
            rng.range(-0.3, 0.3),
        ));
        let anchor = Vector3::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), rng.range(0.9, 1.1));
        let mut smp = Vec::new();
        for n in 0..samples {
            let t = n as f64 / 60.0;
            let heading = 1.2 * (0.4 * t).sin() + 0.3;
            let rate = 1.2 * 0.4 * (0.4 * t).cos();
            let observations = (0..4)
                .map(|i| {
                    let dt = [rng.range(-3e-4, 3e-4), rng.range(-3e-4, 3e-4)];
                    let mut image = [0.0; 2];
                    for k in 0..2 {
                        let a = heading + rate * dt[k];
                        let q = tilt * rz(a) * frame * (sensors[i] - *leg_pos) + anchor;
                        image[k] = q[k] / q.z;
                    }
                    Observation {
                        sensor: i,
                        image: image.into(),
                        dt,
                    }
                })
                .collect();
            smp.push(SwivelSample {
                observations,
                heading,
                rate,
            });
        }
        runs.push(SwivelRun {
            leg,
            tilt: rot(tilt),
            anchor: Point::from_coords(anchor),
            samples: smp,
        });
    }
    World {
        sensors,
        legs,
        distances,
        runs,
    }
}

fn perturb(v: &[Point<B>], rng: &mut Lcg, by: f64) -> Vec<Point<B>> {
    v.iter()
        .map(|p| {
            let x = p.x() + rng.range(-by, by);
            let y = p.y() + rng.range(-by, by);
            Point::new(x, y, p.z())
        })
        .collect()
}

#[test]
fn jacobian_matches_finite_differences() {
    let mut rng = Lcg(7);
    let w = world(&mut rng, 3);
    let run = &w.runs[2];
    let smp = &run.samples[1];
    let o = &smp.observations[3];
    let s = w.sensors[3].coords;
    let p = w.legs[2].coords;
    let (tilt, anchor) = (*run.tilt.matrix(), run.anchor.coords);
    let frame = exp(&Vector3::new(0.01, -0.02, 0.3));
    let eval_f =
        |f: Matrix3<f64>, s: Vector3<f64>, p: Vector3<f64>, a: Matrix3<f64>, c: Vector3<f64>, psi: f64| {
            point_jacobian(&PointInputs {
                sensor: &s,
                leg: &p,
                frame: &f,
                tilt: &a,
                anchor: &c,
                heading: psi,
                rate: smp.rate,
                obs: o,
            })
            .unwrap()
            .residual
        };
    let eval = |s, p, a, c, psi| eval_f(frame, s, p, a, c, psi);
    let j = point_jacobian(&PointInputs {
        sensor: &s,
        leg: &p,
        frame: &frame,
        tilt: &tilt,
        anchor: &anchor,
        heading: smp.heading + 0.1,
        rate: smp.rate,
        obs: o,
    })
    .unwrap();
    let h = 1e-6;
    let psi = smp.heading + 0.1;
    let fd = |plus: [f64; 2], minus: [f64; 2], k: usize| (plus[k] - minus[k]) / (2.0 * h);
    for k in 0..2 {
        for (c, e) in [Vector3::x(), Vector3::y(), Vector3::z()].iter().enumerate() {
            let ds = fd(
                eval(s + e * h, p, tilt, anchor, psi),
                eval(s - e * h, p, tilt, anchor, psi),
                k,
            );
            assert!(
                (ds - j.d_sensor[k][c]).abs() < 1e-7,
                "sensor {k} {c}: {ds} {}",
                j.d_sensor[k][c]
            );
            let dl = fd(
                eval(s, p + e * h, tilt, anchor, psi),
                eval(s, p - e * h, tilt, anchor, psi),
                k,
            );
            if c < 2 {
                assert!((dl - j.d_leg[k][c]).abs() < 1e-7);
            }
        }
        assert!(j.d_sensor[k][2].abs() > 1e-3, "the height matters");
        for c in 0..2 {
            let mut d = Vector3::zeros();
            d[c] = h;
            let df = fd(
                eval_f(exp(&d) * frame, s, p, tilt, anchor, psi),
                eval_f(exp(&-d) * frame, s, p, tilt, anchor, psi),
                k,
            );
            assert!(
                (df - j.d_frame[k][c]).abs() < 1e-7,
                "frame {k} {c}: {df} {}",
                j.d_frame[k][c]
            );
            assert!(j.d_frame[k][c].abs() > 1e-4, "the frame tilt matters");
        }
        for c in 0..2 {
            let mut d = Vector3::zeros();
            d[c] = h;
            let dd = fd(
                eval(s, p, tilt * exp(&d), anchor, psi),
                eval(s, p, tilt * exp(&-d), anchor, psi),
                k,
            );
            assert!((dd - j.d_run[k][c]).abs() < 1e-7, "tilt {k} {c}");
        }
        for c in 0..3 {
            let mut d = Vector3::zeros();
            d[c] = h;
            let dc = fd(
                eval(s, p, tilt, anchor + d, psi),
                eval(s, p, tilt, anchor - d, psi),
                k,
            );
            assert!((dc - j.d_run[k][2 + c]).abs() < 1e-7, "anchor {k} {c}");
        }
        let dp = fd(
            eval(s, p, tilt, anchor, psi + h),
            eval(s, p, tilt, anchor, psi - h),
            k,
        );
        assert!((dp - j.d_heading[k]).abs() < 1e-7);
        assert!(j.d_heading[k].abs() > 1e-3, "the heading matters");
    }
}

#[test]
fn exact_swivel_data_give_back_the_true_frame() {
    let mut rng = Lcg(42);
    let mut w = world(&mut rng, 200);
    let sensors0 = perturb(&w.sensors, &mut rng, 1e-4);
    let legs0 = perturb(&w.legs, &mut rng, 1e-4);
    let truth_runs = w.runs.clone();
    for r in &mut w.runs {
        r.tilt = rot(r.tilt.matrix() * exp(&Vector3::new(1e-3, -2e-3, 1e-3)));
        r.anchor = r.anchor + Vector3::new(2e-4, -1e-4, 3e-4);
        for s in &mut r.samples {
            s.heading += 1e-3;
        }
    }
    let input = BundleInput {
        sensors: &sensors0,
        legs: &legs0,
        distances: &w.distances,
        runs: &w.runs,
        sigma_image: 1e-5,
        sigma_distance: 2e-4,
        max_iterations: 50,
        frame_tilt: false,
        reject_sigmas: None,
    };
    let t0 = std::time::Instant::now();
    let sol = adjust(&input).unwrap();
    eprintln!(
        "{} iterations in {:?}; rms {:.2e} → {:.2e}",
        sol.iterations,
        t0.elapsed(),
        sol.rms_before,
        sol.rms_after
    );
    assert!(sol.rms_before > 1e-5);
    assert!(sol.rms_after < 1e-13, "{}", sol.rms_after);
    assert_eq!(sol.observations, 4 * 4 * 200);
    // The solution is the truth up to the gauge (a turn and shift in the plane): compare
    // every distance between points of the frame.
    let pts_true: Vec<Point<B>> = w.sensors.iter().chain(&w.legs).copied().collect();
    let pts: Vec<Point<B>> = sol.sensors.iter().chain(&sol.legs).copied().collect();
    let mut worst = 0.0f64;
    for a in 0..pts.len() {
        for b in a + 1..pts.len() {
            worst = worst.max((dist(&pts[a], &pts[b]) - dist(&pts_true[a], &pts_true[b])).abs());
        }
    }
    assert!(worst < 1e-9, "worst distance error {worst:e}");
    // Equal heights at the start and in truth: measured, they come back.
    for (s, t) in sol.sensors.iter().zip(&w.sensors) {
        assert!((s.z() - t.z()).abs() < 1e-9, "z {} {}", s.z(), t.z());
    }
    assert_eq!(sol.frame_tilt, Rotation::identity());
    assert!(sol.distance_residuals.iter().all(|r| r.abs() < 1e-9));
    // The gauge held: the legs' centroid did not move.
    let c = |v: &[Point<B>]| Point::mean(v).unwrap();
    assert!(c(&sol.legs).distance(&c(&legs0)) < 1e-9);
    // The runs' axes and anchors are the truth's (the anchors do not depend on the gauge).
    for (r, t) in sol.runs.iter().zip(&truth_runs) {
        assert!((r.tilt.matrix().column(2) - t.tilt.matrix().column(2)).norm() < 1e-9);
        assert!(r.anchor.distance(&t.anchor) < 1e-9);
        assert!(r.rms < 1e-13);
    }
}

/// Unequal sensor heights and a frame that does not sit flat (0.3°): both measured. The
/// start heights are the design's; the true heights differ from them by a pattern with
/// no mean and no slope over the start x, y (the gauge: a common height is a shift along
/// the axis, a common slope looks like the tilt), so the truth is the gauge's solution.
#[test]
fn unequal_heights_and_a_tilted_frame_are_measured() {
    let mut rng = Lcg(23);
    // Start x, y first (the gauge weights come from them), then the heights.
    let design = world(&mut rng, 1);
    let sensors0 = perturb(&design.sensors, &mut rng, 1e-4);
    let legs0 = perturb(&design.legs, &mut rng, 1e-4);
    let mut dev = [0.8e-3, -0.5e-3, 0.6e-3, -0.3e-3];
    // Project out 1, x, y (Gram–Schmidt over the start positions).
    let mut basis: Vec<[f64; 4]> = Vec::new();
    for f in [|_: &Point<B>| 1.0, |p: &Point<B>| p.x(), |p: &Point<B>| p.y()] {
        let mut b: [f64; 4] = std::array::from_fn(|i| f(&sensors0[i]));
        for e in &basis {
            let d: f64 = (0..4).map(|i| b[i] * e[i]).sum();
            (0..4).for_each(|i| b[i] -= d * e[i]);
        }
        let n = b.iter().map(|x| x * x).sum::<f64>().sqrt();
        basis.push(b.map(|x| x / n));
    }
    for e in &basis {
        let d: f64 = (0..4).map(|i| dev[i] * e[i]).sum();
        (0..4).for_each(|i| dev[i] -= d * e[i]);
    }
    assert!(dev.iter().all(|d| d.abs() > 1e-4), "{dev:?}");
    let heights: [f64; 4] = std::array::from_fn(|i| sensors0[i].z() + dev[i]);
    let tilt_true = exp(&Vector3::new(
        0.3f64.to_radians() * 0.6,
        0.3f64.to_radians() * 0.8,
        0.0,
    ));
    let w = world_with(&mut rng, 200, &heights, &tilt_true);
    let input = BundleInput {
        sensors: &sensors0,
        legs: &legs0,
        distances: &w.distances,
        runs: &w.runs,
        sigma_image: 1e-5,
        sigma_distance: 2e-4,
        max_iterations: 50,
        frame_tilt: true,
        reject_sigmas: None,
    };
    let sol = adjust(&input).unwrap();
    assert!(sol.rms_before > 1e-5);
    assert!(sol.rms_after < 1e-13, "{}", sol.rms_after);
    for (s, t) in sol.sensors.iter().zip(&w.sensors) {
        assert!((s.z() - t.z()).abs() < 1e-9, "z {} {}", s.z(), t.z());
    }
    let pts_true: Vec<Point<B>> = w.sensors.iter().chain(&w.legs).copied().collect();
    let pts: Vec<Point<B>> = sol.sensors.iter().chain(&sol.legs).copied().collect();
    for a in 0..pts.len() {
        for b in a + 1..pts.len() {
            let e = (dist(&pts[a], &pts[b]) - dist(&pts_true[a], &pts_true[b])).abs();
            assert!(e < 1e-9, "{a}–{b}: {e:e}");
        }
    }
    // The axis in B: its angle from z is the truth's (its azimuth turns with the in-plane gauge).
    let angle = |t: &Matrix3<f64>| (t.transpose() * Vector3::z()).z.acos();
    assert!((angle(sol.frame_tilt.matrix()) - angle(&tilt_true)).abs() < 1e-9);
    assert!((sol.swivel_axis().coords.z.acos() - angle(&tilt_true)).abs() < 1e-9);
    // Without the tilt the images still fit (a tilt and sloped heights look alike), but the
    // frame is then the axis-aligned one: the heights take the slope.
    let flat = adjust(&BundleInput {
        frame_tilt: false,
        ..input
    })
    .unwrap();
    let worst_z = flat
        .sensors
        .iter()
        .zip(&w.sensors)
        .map(|(s, t)| (s.z() - t.z()).abs())
        .fold(0.0, f64::max);
    assert!(worst_z > 1e-4, "{worst_z}");
}

#[test]
fn outlying_image_points_are_dropped() {
    let mut rng = Lcg(11);
    let mut w = world(&mut rng, 150);
    let bad = [
        (0usize, 10usize, 2usize, 1e-2),
        (1, 40, 0, 3e-3),
        (3, 77, 3, -5e-3),
    ];
    for &(j, n, i, by) in &bad {
        w.runs[j].samples[n].observations[i].image.y += by;
    }
    let sensors0 = perturb(&w.sensors, &mut rng, 1e-4);
    let legs0 = perturb(&w.legs, &mut rng, 1e-4);
    let input = BundleInput {
        sensors: &sensors0,
        legs: &legs0,
        distances: &w.distances,
        runs: &w.runs,
        sigma_image: 1e-5,
        sigma_distance: 2e-4,
        max_iterations: 50,
        frame_tilt: true,
        reject_sigmas: Some(5.0),
    };
    let sol = adjust(&input).unwrap();
    assert_eq!(sol.rejected, bad.len());
    assert_eq!(sol.observations, 4 * 4 * 150 - sol.rejected);
    assert!(sol.rms_after < 1e-13, "{}", sol.rms_after);
    let pts_true: Vec<Point<B>> = w.sensors.iter().chain(&w.legs).copied().collect();
    let pts: Vec<Point<B>> = sol.sensors.iter().chain(&sol.legs).copied().collect();
    for a in 0..pts.len() {
        for b in a + 1..pts.len() {
            let e = (dist(&pts[a], &pts[b]) - dist(&pts_true[a], &pts_true[b])).abs();
            assert!(e < 1e-9, "{a}–{b}: {e:e}");
        }
    }
    // Without the rejection the outliers pull the frame off.
    let kept = adjust(&BundleInput {
        reject_sigmas: None,
        ..input
    })
    .unwrap();
    assert_eq!(kept.rejected, 0);
    assert!(kept.rms_after > 1e-5);

    // Gaussian-like noise (σ = 1e-5 per coordinate, sum of uniforms) plus the outliers: only
    // the outliers go.
    let mut noisy = world(&mut rng, 150);
    for r in &mut noisy.runs {
        for smp in &mut r.samples {
            for o in &mut smp.observations {
                for v in [&mut o.image.x, &mut o.image.y] {
                    *v += (0..12).map(|_| rng.range(-1e-5, 1e-5)).sum::<f64>() / 2.0;
                }
            }
        }
    }
    for &(j, n, i, by) in &bad {
        noisy.runs[j].samples[n].observations[i].image.y += by;
    }
    let sol = adjust(&BundleInput {
        runs: &noisy.runs,
        ..input
    })
    .unwrap();
    assert!(
        sol.rejected >= bad.len() && sol.rejected <= bad.len() + 2,
        "{} rejected",
        sol.rejected
    );
    assert!(sol.rms_after < 1.5e-5, "{}", sol.rms_after);
}

#[test]
fn start_values_come_from_per_sample_poses() {
    let mut rng = Lcg(3);
    let w = world(&mut rng, 50);
    let run = &w.runs[1];
    let p = w.legs[run.leg].coords;
    let poses: Vec<BToC> = run
        .samples
        .iter()
        .map(|s| {
            let r = run.tilt.matrix() * rz(s.heading);
            BToC::from_matrix_unchecked(r, run.anchor.coords - r * p)
        })
        .collect();
    let RunStart {
        tilt,
        anchor,
        headings,
    } = start_run(&poses, &w.legs[run.leg]).unwrap();
    assert!((tilt.matrix().column(2) - run.tilt.matrix().column(2)).norm() < 1e-12);
    assert!(anchor.distance(&run.anchor) < 1e-12);
    // The headings are the truth's up to one constant (the choice of A about its axis).
    let off = headings[0] - run.samples[0].heading;
    for (h, s) in headings.iter().zip(&run.samples) {
        assert!((h - s.heading - off).abs() < 1e-12);
    }
    assert_eq!(start_run(&poses[..1], &w.legs[0]), Err(BundleError::TooFewPoses));
}

/// The start rules on a simulated run: even thinning with first and last kept, only the chosen
/// samples and their neighbours posed, the turning rate from the neighbours (one-sided across a
/// gap), and the runs left out for too few poses or too little turn.
#[test]
fn run_starts_follow_the_start_rules() {
    let mut rng = Lcg(29);
    let w = world(&mut rng, 200);
    let dt = 1.0 / 60.0;
    let samples_of = |run: &SwivelRun| -> Vec<RunSample> {
        run.samples
            .iter()
            .enumerate()
            .map(|(n, s)| RunSample {
                time: n as f64 * dt,
                observations: s.observations.clone(),
            })
            .collect()
    };
    let run = &w.runs[1];
    let samples = samples_of(run);
    let start = run_start(run.leg, &samples, &w.sensors, &w.legs[run.leg], 50).unwrap();
    assert_eq!(start.leg, run.leg);
    assert_eq!(start.samples.len(), 50);
    assert_eq!(start.samples[0].observations, samples[0].observations);
    assert_eq!(start.samples[49].observations, samples[199].observations);
    // Near the truth (the per-sample poses take each sample's hits as simultaneous).
    assert!((start.tilt.matrix().column(2) - run.tilt.matrix().column(2)).norm() < 1e-3);
    assert!(start.anchor.distance(&run.anchor) < 1e-3);
    let off = start.samples[0].heading - run.samples[0].heading;
    for (m, s) in start.samples.iter().enumerate() {
        let n = m * 199 / 49;
        assert_eq!(s.observations, samples[n].observations);
        assert!((s.heading - run.samples[n].heading - off).abs() < 1e-3, "{m}");
        // A pose ~1e-4 rad off over 1/60 s: the rates carry a few per cent.
        assert!(
            (s.rate - run.samples[n].rate).abs() < 0.05,
            "{m}: {} {}",
            s.rate,
            run.samples[n].rate
        );
    }
    // Only the chosen samples and their neighbours are posed: a sample that is neither
    // (6: the chosen are 0, 4, 8, …) may hold anything; a chosen one without a pose (8) is
    // left out, and its neighbours' rates are unchanged.
    let spoilt = |mut s: RunSample| {
        for (i, o) in s.observations.iter_mut().enumerate() {
            o.image = ImagePoint::new(0.5 * i as f64, -0.3 * i as f64);
        }
        s
    };
    let mut odd = samples.clone();
    odd[6] = spoilt(odd[6].clone());
    assert_eq!(
        run_start(run.leg, &odd, &w.sensors, &w.legs[run.leg], 50),
        Ok(start.clone())
    );
    odd[8] = spoilt(odd[8].clone());
    let without = run_start(run.leg, &odd, &w.sensors, &w.legs[run.leg], 50).unwrap();
    assert_eq!(without.samples.len(), 49);
    assert_eq!(without.samples[2].observations, samples[12].observations);
    // (The tilt, fitted to 49 poses instead of 50, moves it by ~3e-10 rad/s.)
    assert!((without.samples[2].rate - start.samples[3].rate).abs() < 1e-8);
    // A gap of a second after sample 99: the rates on either side are one-sided.
    let mut gapped = samples.clone();
    for s in &mut gapped[100..] {
        s.time += 1.0;
    }
    let all = run_start(run.leg, &gapped, &w.sensors, &w.legs[run.leg], 200).unwrap();
    let h = |n: usize| all.samples[n].heading;
    assert_eq!(
        all.samples[99].rate,
        (h(99) - h(98)) / (gapped[99].time - gapped[98].time)
    );
    assert_eq!(
        all.samples[100].rate,
        (h(101) - h(100)) / (gapped[101].time - gapped[100].time)
    );
    assert_eq!(
        all.samples[50].rate,
        (h(51) - h(49)) / (gapped[51].time - gapped[49].time)
    );
    // Too few posed samples: nine, or none with four sensors.
    let few = run_start(run.leg, &samples[..9], &w.sensors, &w.legs[run.leg], 50);
    assert_eq!(few, Err(NoStart::TooFewPoses(9)));
    let three: Vec<RunSample> = samples
        .iter()
        .map(|s| RunSample {
            observations: s.observations[..3].to_vec(),
            ..s.clone()
        })
        .collect();
    let none = run_start(run.leg, &three, &w.sensors, &w.legs[run.leg], 50);
    assert_eq!(none, Err(NoStart::TooFewPoses(0)));
    // Twelve samples turn the frame by ~0.1 rad: too little.
    let narrow = run_start(run.leg, &samples[..12], &w.sensors, &w.legs[run.leg], 50);
    assert!(
        matches!(narrow, Err(NoStart::NarrowTurn(span)) if span < 0.2),
        "{narrow:?}"
    );
    // The calibration's view: runs without a start are left out, and none left is an error.
    let runs = vec![(1, samples.clone()), (2, samples_of(&w.runs[2])[..12].to_vec())];
    let started = run_starts(&runs, &w.sensors, &w.legs, 50).unwrap();
    assert_eq!(started.len(), 1);
    assert_eq!(started[0], start);
    assert_eq!(
        run_starts(&runs[1..], &w.sensors, &w.legs, 50),
        Err(BundleError::NoStart)
    );
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut rng = Lcg(5);
    let w = world(&mut rng, 5);
    let base = BundleInput {
        sensors: &w.sensors,
        legs: &w.legs,
        distances: &w.distances,
        runs: &w.runs,
        sigma_image: 1e-5,
        sigma_distance: 2e-4,
        max_iterations: 10,
        frame_tilt: true,
        reject_sigmas: None,
    };
    assert_eq!(
        adjust(&BundleInput {
            distances: &[],
            ..base
        }),
        Err(BundleError::NoScale)
    );
    assert_eq!(
        adjust(&BundleInput {
            sensors: &w.sensors[..3],
            ..base
        }),
        Err(BundleError::BadSensor(3, 3))
    );
    assert_eq!(
        adjust(&BundleInput {
            sigma_image: 0.0,
            ..base
        }),
        Err(BundleError::NotFinite)
    );
    assert_eq!(
        adjust(&BundleInput { runs: &[], ..base }),
        Err(BundleError::NoData)
    );
    let mut five = w.sensors.clone();
    five.push(Point::new(0.1, 0.1, 0.035));
    assert_eq!(
        adjust(&BundleInput {
            sensors: &five,
            ..base
        }),
        Err(BundleError::Unseen(4))
    );
    // Exact start: nothing to do, and it says so.
    let sol = adjust(&base).unwrap();
    assert!(sol.rms_before < 1e-14 && sol.rms_after < 1e-14);
}

/// Away from the start (so that no gauge residual is zero): the problem of `w` with the
/// frame tilt estimated, and a state with every sensor and leg moved by up to `by`.
fn moved_state<'a>(input: &'a BundleInput<'a>, rng: &mut Lcg, by: f64) -> (Problem<'a>, State) {
    let (pb, mut st) = Problem::new(input, exp(&Vector3::new(2e-3, -1e-3, 0.0)), input.sensors);
    for s in &mut st.sensors {
        *s += Vector3::new(rng.range(-by, by), rng.range(-by, by), rng.range(-by, by));
    }
    for p in &mut st.legs {
        *p += Vector3::new(rng.range(-by, by), rng.range(-by, by), 0.0);
    }
    (pb, st)
}

/// The priors' gradients (distances and gauge conditions) against central differences, over
/// every shared unknown.
#[test]
fn prior_gradients_match_finite_differences() {
    let mut rng = Lcg(13);
    let w = world(&mut rng, 2);
    let input = BundleInput {
        sensors: &w.sensors,
        legs: &w.legs,
        distances: &w.distances,
        runs: &w.runs,
        sigma_image: 1e-5,
        sigma_distance: 2e-4,
        max_iterations: 1,
        frame_tilt: true,
        reject_sigmas: None,
    };
    let (pb, st) = moved_state(&input, &mut rng, 2e-3);
    let priors = pb.priors(&st);
    // 6 distances, centroid (2), bearing, mean height, height slope (2).
    assert_eq!(priors.len(), 6 + 2 + 1 + 1 + 2);
    assert!(priors.iter().all(|(r, _)| r.abs() > 1e-3), "{priors:?}");
    let (ns, nl) = (w.sensors.len(), w.legs.len());
    let h = 1e-7;
    for col in 0..pb.n_shared() {
        let moved = |by: f64| {
            let mut t = st.clone();
            if col < 3 * ns {
                t.sensors[col / 3][col % 3] += by;
            } else if col < pb.leg_col(nl) {
                let l = col - pb.leg_col(0);
                t.legs[l / 2][l % 2] += by;
            } // else a frame-tilt column, on which no prior depends
            pb.priors(&t)
        };
        let (plus, minus) = (moved(h), moved(-h));
        for (i, (_, grad)) in priors.iter().enumerate() {
            let numeric = (plus[i].0 - minus[i].0) / (2.0 * h);
            let analytic: f64 = grad.iter().filter(|&&(c, _)| c == col).map(|&(_, v)| v).sum();
            assert!(
                (numeric - analytic).abs() < 1e-6 * (1.0 + analytic.abs()),
                "prior {i}, column {col}: {numeric} vs {analytic}"
            );
        }
    }
}

/// The step with the headings eliminated is the step of the full damped normal equations,
/// assembled densely here over every unknown, headings included.
#[test]
fn schur_step_is_the_full_damped_solve() {
    let mut rng = Lcg(17);
    let mut w = world(&mut rng, 5);
    for r in &mut w.runs {
        r.tilt = rot(r.tilt.matrix() * exp(&Vector3::new(1e-3, -2e-3, 1e-3)));
        r.anchor = r.anchor + Vector3::new(2e-4, -1e-4, 3e-4);
        for s in &mut r.samples {
            s.heading += 1e-3;
        }
    }
    let input = BundleInput {
        sensors: &w.sensors,
        legs: &w.legs,
        distances: &w.distances,
        runs: &w.runs,
        sigma_image: 1e-5,
        sigma_distance: 2e-4,
        max_iterations: 1,
        frame_tilt: true,
        reject_sigmas: None,
    };
    let (pb, st) = moved_state(&input, &mut rng, 1e-3);
    let lambda = 1e-3;
    let (db, dpsi) = pb.step(&st, lambda).unwrap();

    let (nr, ns) = (pb.n_reduced(), pb.n_shared());
    let n_headings: usize = w.runs.iter().map(|r| r.samples.len()).sum();
    let n = nr + n_headings;
    let wi = 1.0 / input.sigma_image;
    let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut heading_col = nr;
    for (j, run) in w.runs.iter().enumerate() {
        for (k_smp, smp) in run.samples.iter().enumerate() {
            for o in &smp.observations {
                let pj = point_jacobian(&st.point(j, run, k_smp, o)).unwrap();
                for k in 0..2 {
                    let mut row = vec![0.0; n];
                    for c in 0..3 {
                        row[3 * o.sensor + c] = pj.d_sensor[k][c];
                    }
                    for c in 0..2 {
                        row[pb.leg_col(run.leg) + c] = pj.d_leg[k][c];
                        row[pb.frame_col() + c] = pj.d_frame[k][c];
                    }
                    for q in 0..5 {
                        row[ns + 5 * j + q] = pj.d_run[k][q];
                    }
                    row[heading_col] = pj.d_heading[k];
                    rows.push((pj.residual[k] * wi, row.iter().map(|x| x * wi).collect()));
                }
            }
            heading_col += 1;
        }
    }
    for (r, grad) in pb.priors(&st) {
        let mut row = vec![0.0; n];
        for (c, v) in grad {
            row[c] += v;
        }
        rows.push((r, row));
    }
    let jac = DMatrix::from_fn(rows.len(), n, |i, c| rows[i].1[c]);
    let res = DVector::from_iterator(rows.len(), rows.iter().map(|(r, _)| *r));
    let mut hess = jac.transpose() * &jac;
    let grad = jac.transpose() * res;
    // The damping of `step`: relative to the diagonal (floored) for the shared and run
    // unknowns, plain Marquardt for the headings.
    let max_diag = (0..nr).map(|i| hess[(i, i)]).fold(0.0, f64::max);
    for i in 0..n {
        let d = if i < nr {
            hess[(i, i)].max(1e-12 * max_diag)
        } else {
            hess[(i, i)]
        };
        hess[(i, i)] += lambda * d;
    }
    let full = -hess.lu().solve(&grad).unwrap();
    let scale = full.amax();
    assert!(scale > 1e-6, "a step worth comparing: {scale:e}");
    let schur: Vec<f64> = db.iter().copied().chain(dpsi.iter().flatten().copied()).collect();
    assert_eq!(schur.len(), n);
    for (i, (a, b)) in schur.iter().zip(full.iter()).enumerate() {
        assert!(
            (a - b).abs() < 1e-7 * scale,
            "unknown {i}: Schur {a:e}, full {b:e}"
        );
    }
}

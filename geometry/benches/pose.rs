//! Pose solver timing: cold (closed-form start + LM) and warm (LM from the previous sample's
//! pose), for the paper's 4 coplanar sensors and for 8 non-coplanar ones (P3P start), on exact
//! and on noisy images. Target: ≤ 1 µs per pose for 4 coplanar sensors.
//!
//! `pose warm/baseline` is the LM refinement as it was before the fixed-size rewrite (nalgebra
//! `Matrix6` normal equations, its `Cholesky`, `so3::exp` with `sin`/`cos`, a full pass with
//! the Jacobian after every step), kept here verbatim so the two are timed in the same run on
//! the same inputs.

use criterion::{black_box, criterion_group, Criterion};
use lighthouse_geometry::bench_inputs::{cube, pose_objects, pose_scene, square, PoseCase};
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::pose::{self, lm, BToC, LmOptions, PoseSolution};
use lighthouse_geometry::so3;
use nalgebra::{Matrix3, Matrix6, Vector2, Vector3, Vector6};

/// The LM refinement of commit 3149f75 (`geometry/src/pose/lm.rs`), the baseline.
fn baseline_refine(
    object: &[Point<B>],
    image: &[ImagePoint],
    start: &BToC,
    opts: &LmOptions,
) -> PoseSolution {
    let n = object.len().max(1);
    let c = object.iter().map(|s| s.coords).sum::<Vector3<f64>>() / n as f64;
    let mut r = *start.matrix();
    let mut tc = start.translation + r * c;
    // One pass gives the cost and the normal equations at a trial pose, so an accepted step
    // already holds what the next iteration needs (near convergence nothing is rejected).
    let eval = |r: &Matrix3<f64>, tc: &Vector3<f64>| -> Option<(f64, Matrix6<f64>, Vector6<f64>)> {
        let mut cost = 0.0;
        // Plain arrays: this loop is the solver's cost.
        let mut a = [[0.0f64; 6]; 6];
        let mut g = [0.0f64; 6];
        for (s, m) in object.iter().zip(image) {
            let q = r * (s.coords - c);
            let p = q + tc;
            if p.z <= 0.0 || !p.z.is_finite() {
                return None;
            }
            let (res, rows) = lm::residual_and_jacobian(&q, &p, m);
            cost += res.norm_squared();
            for (k, row) in rows.iter().enumerate() {
                // The full square with fixed bounds: the compiler unrolls and vectorises it,
                // which beats the 21-entry triangle with its variable inner bound.
                for i in 0..6 {
                    for j in 0..6 {
                        a[i][j] += row[i] * row[j];
                    }
                    g[i] += row[i] * res[k];
                }
            }
        }
        let jtj = Matrix6::<f64>::from_fn(|i, j| a[i][j]);
        Some((cost, jtj, Vector6::<f64>::from_column_slice(&g)))
    };
    let mut lambda = 1e-6;
    let mut iterations = 0;
    let Some((mut cur, mut jtj, mut jtr)) = eval(&r, &tc) else {
        return PoseSolution {
            pose: *start,
            rms: f64::INFINITY,
            iterations,
        };
    };
    while iterations < opts.max_iterations && cur > 0.0 && cur.is_finite() {
        iterations += 1;
        let mut accepted = false;
        let mut step_norm = 0.0;
        for _ in 0..12 {
            let mut a = jtj;
            for i in 0..6 {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(ch) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = -ch.solve(&jtr);
            let d = Vector3::new(step[0], step[1], step[2]);
            let t = Vector3::new(step[3], step[4], step[5]);
            let r_new = so3::exp(&d) * r;
            let tc_new = tc + t;
            step_norm = d.norm() + t.norm() / tc.norm().max(1e-12);
            match eval(&r_new, &tc_new) {
                Some((new, j2, g2)) if new <= cur => {
                    if new == cur {
                        step_norm = 0.0; // no progress left to make
                    }
                    r = r_new;
                    tc = tc_new;
                    (cur, jtj, jtr) = (new, j2, g2);
                    lambda = (lambda * 0.1).max(1e-12);
                    accepted = true;
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !accepted || step_norm < opts.step_tolerance {
            break;
        }
    }
    let pose = BToC::from_matrix_unchecked(r, tc - r * c);
    PoseSolution {
        pose,
        rms: (cur / n as f64).sqrt(),
        iterations,
    }
}

/// Image noise of 10 µrad RMS-ish (uniform ±17 µrad), from a fixed generator.
fn noisy(image: &[ImagePoint]) -> Vec<ImagePoint> {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut u = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    image
        .iter()
        .map(|m| *m + Vector2::new(1.7e-5 * u(), 1.7e-5 * u()))
        .collect()
}

fn bench(c: &mut Criterion) {
    for (name, object) in pose_objects() {
        let PoseCase {
            image: exact,
            previous,
            ..
        } = pose_scene(&object);
        for (kind, image) in [("exact", exact.clone()), ("noisy", noisy(&exact))] {
            let mut g = c.benchmark_group(format!("pose warm, {name}, {kind}"));
            g.bench_function("baseline", |b| {
                b.iter(|| {
                    baseline_refine(
                        black_box(&object),
                        black_box(&image),
                        black_box(&previous),
                        &LmOptions::default(),
                    )
                })
            });
            g.bench_function("fast", |b| {
                b.iter(|| {
                    pose::solve_from(black_box(&object), black_box(&image), black_box(&previous)).unwrap()
                })
            });
            g.finish();
            c.bench_function(&format!("pose cold, {name}, {kind}"), |b| {
                b.iter(|| pose::solve(black_box(&object), black_box(&image)).unwrap())
            });
        }
    }
    let object = square();
    let PoseCase { image, previous, .. } = pose_scene(&object);
    c.bench_function("triplet point (4 triplets), 4 coplanar", |b| {
        b.iter(|| {
            pose::triplets::triplet_point(black_box(&object), black_box(&image), &previous, &Point::origin())
                .unwrap()
        })
    });
}

criterion_group!(benches, bench);

/// `POSE_PROFILE=N` runs N warm and N cold 4-sensor solves (with `POSE_BASELINE` set: N warm
/// baseline refinements) on exact images of the 4 coplanar sensors (`POSE_CUBE` set: the 8
/// non-coplanar ones) and exits, without criterion: a fixed workload for
/// instruction counts (`valgrind --tool=callgrind`) on a busy machine where wall time means
/// little.
fn main() {
    if let Some(n) = std::env::var("POSE_PROFILE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let object = if std::env::var("POSE_CUBE").is_ok() {
            cube()
        } else {
            square()
        };
        let PoseCase { image, previous, .. } = pose_scene(&object);
        let mut acc = 0.0;
        if std::env::var("POSE_BASELINE").is_ok() {
            for _ in 0..n {
                acc += baseline_refine(
                    black_box(&object),
                    black_box(&image),
                    black_box(&previous),
                    &LmOptions::default(),
                )
                .rms;
            }
            println!("{acc:e}");
            return;
        }
        for _ in 0..n {
            acc += pose::solve_from(black_box(&object), black_box(&image), black_box(&previous))
                .unwrap()
                .rms;
        }
        for _ in 0..n {
            acc += pose::solve(black_box(&object), black_box(&image)).unwrap().rms;
        }
        println!("{acc:e}");
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}

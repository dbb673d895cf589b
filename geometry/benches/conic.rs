//! Conic fits on 10,000 points, the size of one swivel run in the seed paper (goal: the
//! streaming scatter fit in ≤ 30 µs).
//!
//! `fit_scatter 10k/baseline` is the scatter fit as it was before (commit 3149f75), kept here
//! verbatim (its input checks inlined) so both are timed in the same run on the same points.
//! `CONIC_PROFILE=N` runs N fits (`CONIC_BASELINE` set: N baseline fits) and exits, for
//! instruction counts under `valgrind --tool=callgrind`.

use criterion::{black_box, criterion_group, Criterion};
use lighthouse_geometry::bench_inputs::{conic_points, CONIC_POINTS};
use lighthouse_geometry::conic::{
    fit_robust, fit_scatter, fit_svd, Conic, ConicError, Normalisation, NormalisedConic, RobustOptions,
};
use nalgebra::{Matrix6, SymmetricEigen, Vector6};

/// The 15 moments `Σ u^i v^j`, `i + j ≤ 4`, of centred points, and their mean distance.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    m: [f64; 15],
    dist: f64,
}

// Index of Σ u^i v^j in `Moments::m`.
const fn moment_index(i: usize, j: usize) -> usize {
    let d = i + j;
    d * (d + 1) / 2 + j
}

fn moments(points: &[[f64; 2]], mean: [f64; 2]) -> Moments {
    // Lanes of independent partial sums, laid out so that each moment's lanes are one short
    // vector: the compiler turns the inner loop into SIMD and keeps the additions in flight.
    const L: usize = 8;
    let mut acc = [[0.0f64; L]; 16];
    let chunks = points.chunks_exact(L);
    let rest = chunks.remainder();
    for c in chunks {
        let mut u = [0.0; L];
        let mut v = [0.0; L];
        for l in 0..L {
            u[l] = c[l][0] - mean[0];
            v[l] = c[l][1] - mean[1];
        }
        accumulate(&mut acc, &u, &v);
    }
    let mut tail = [[0.0f64; 1]; 16];
    for p in rest {
        accumulate(&mut tail, &[p[0] - mean[0]], &[p[1] - mean[1]]);
    }
    let mut m = [0.0; 15];
    m[0] = points.len() as f64;
    for k in 1..15 {
        m[k] = acc[k].iter().sum::<f64>() + tail[k][0];
    }
    let dist = (acc[15].iter().sum::<f64>() + tail[15][0]) / points.len() as f64;
    Moments { m, dist }
}

/// Adds the moments of the centred points `(u[l], v[l])` to `acc[moment_index][l]`, and their
/// distance from the mean to `acc[15][l]`.
#[inline(always)]
fn accumulate<const L: usize>(acc: &mut [[f64; L]; 16], u: &[f64; L], v: &[f64; L]) {
    for l in 0..L {
        let (uu, uv, vv) = (u[l] * u[l], u[l] * v[l], v[l] * v[l]);
        acc[1][l] += u[l];
        acc[2][l] += v[l];
        acc[3][l] += uu;
        acc[4][l] += uv;
        acc[5][l] += vv;
        acc[6][l] += uu * u[l];
        acc[7][l] += uu * v[l];
        acc[8][l] += u[l] * vv;
        acc[9][l] += vv * v[l];
        acc[10][l] += uu * uu;
        acc[11][l] += uu * uv;
        acc[12][l] += uu * vv;
        acc[13][l] += uv * vv;
        acc[14][l] += vv * vv;
        acc[15][l] += (uu + vv).sqrt();
    }
}

/// The fast fit: the smallest eigenvector of the normalised 6×6 scatter matrix. Minimises the
/// same `‖X a‖` as [`fit_svd`].
fn baseline_fit_scatter(points: &[[f64; 2]]) -> Result<NormalisedConic, ConicError> {
    if points.len() < 5 {
        return Err(ConicError::TooFewPoints(points.len()));
    }
    if points.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(ConicError::NotFinite);
    }
    let n = points.len() as f64;
    let (mut sx, mut sy) = (0.0, 0.0);
    for p in points {
        sx += p[0];
        sy += p[1];
    }
    let mean = [sx / n, sy / n];
    let mo = moments(points, mean);
    let norm = Normalisation {
        mean: mean.into(),
        scale: std::f64::consts::SQRT_2 / mo.dist,
    };
    // Moments of the normalised points: scale^(i+j) times the centred ones.
    let s = norm.scale;
    let mut m = mo.m;
    for d in 0..=4usize {
        let f = s.powi(d as i32);
        for j in 0..=d {
            m[moment_index(d - j, j)] *= f;
        }
    }
    // Monomials of a design row: u², uv, v², u, v, 1 as exponents (i, j).
    const E: [(usize, usize); 6] = [(2, 0), (1, 1), (0, 2), (1, 0), (0, 1), (0, 0)];
    let scatter = Matrix6::from_fn(|r, c| m[moment_index(E[r].0 + E[c].0, E[r].1 + E[c].1)]);
    let eig = SymmetricEigen::new(scatter);
    let mut order: [usize; 6] = [0, 1, 2, 3, 4, 5];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (l_min2, l_max) = (eig.eigenvalues[order[1]], eig.eigenvalues[order[5]]);
    // Rounding leaves ~1e-16 λmax in a null direction of the scatter, so a second one can
    // only be told apart above that (singular-value ratio 1e-7).
    if l_min2 <= 1e-14 * l_max {
        return Err(ConicError::Degenerate);
    }
    let v: Vector6<f64> = eig.eigenvectors.column(order[0]).into_owned();
    let conic = Conic::new([v[0], v[1], v[2], v[3], v[4], v[5]]);
    Ok(NormalisedConic {
        normalisation: norm,
        conic,
    })
}

fn bench(c: &mut Criterion) {
    let p = conic_points(CONIC_POINTS);
    // The baseline is the code as it was, on arrays.
    let arrays: Vec<[f64; 2]> = p.iter().map(|&q| q.into()).collect();
    let mut g = c.benchmark_group("fit_scatter 10k");
    g.bench_function("baseline", |b| {
        b.iter(|| baseline_fit_scatter(black_box(&arrays)).unwrap())
    });
    g.bench_function("fast", |b| b.iter(|| fit_scatter(black_box(&p)).unwrap()));
    g.finish();
    c.bench_function("fit_robust (scatter) 10k", |b| {
        b.iter(|| fit_robust(black_box(&p), &RobustOptions::default()).unwrap())
    });
    let mut g = c.benchmark_group("slow");
    g.sample_size(10);
    g.bench_function("fit_svd 10k", |b| b.iter(|| fit_svd(black_box(&p)).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);

fn main() {
    if let Some(n) = std::env::var("CONIC_PROFILE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let p = conic_points(CONIC_POINTS);
        let arrays: Vec<[f64; 2]> = p.iter().map(|&q| q.into()).collect();
        let base = std::env::var("CONIC_BASELINE").is_ok();
        let mut acc = 0.0;
        for _ in 0..n {
            let fit = if base {
                baseline_fit_scatter(black_box(&arrays))
            } else {
                fit_scatter(black_box(&p))
            };
            acc += fit.unwrap().conic.coeffs[0];
        }
        println!("{acc:e}");
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}

//! The validation pass per sample (issue 13, item 5): the paper-size experiment's four swivel
//! runs through the per-sample pose path (all-sensor pose, the paper's triplet estimate), with
//! the calibrated frame's measured and design positions as `lighthouse validate` does, against
//! the previous implementation of that path (`benches/previous/`, kept verbatim) in the same
//! run on the same samples. Before timing, both are checked to give the same results: with
//! every pose solved from scratch the same all-sensor poses (bits); with warm starts (the
//! default) the same least-squares poses to 1e-8 m (see below); the same triplet points to
//! rounding (1e-12 m) either way.
//!
//! `cargo bench -p lighthouse --bench validate_pass` (criterion reports time per sample as
//! throughput: elements are samples).
//!
//! * `swivel paths (current)` / `swivel paths, previous implementation (baseline)`: the pose
//!   path alone, on image samples made once;
//! * `swivel paths, every pose from scratch`: the current path without warm starts, to show
//!   what they save;
//! * `swivel paths without the triplet estimate`: the all-sensor poses alone, to show where
//!   the time goes (not the same output: no `sigma_triplets`);
//! * `validate_decoded`: the whole pass from decoded runs (samples, factory calibration, image
//!   points, both paths, spreads), what `validate` costs after decoding.

mod previous;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use lighthouse::calibrate::{calibrate_decoded, Options as CalOptions};
use lighthouse::validate::{image_samples, validate_decoded, Options as ValOptions};
use lighthouse_decode::{self as lh1, Decoded};
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::validation::{swivel_path, ImageSample, PathOptions, SwivelPath};
use lighthouse_sim::{simulate, Scene, SimOptions};
use std::time::Duration;

/// One leg's inputs of the pose path: its image samples, the measured and the design sensors
/// and leg point.
struct Leg {
    images: Vec<ImageSample>,
    sensors: [Vec<(u8, Point<B>)>; 2],
    leg: [Point<B>; 2],
}

type PathFn = fn(&[(u8, Point<B>)], &Point<B>, &[ImageSample], &PathOptions) -> SwivelPath;

fn all_paths(legs: &[Leg], f: PathFn) -> Vec<SwivelPath> {
    paths_with(legs, f, &PathOptions::default())
}

fn paths_with(legs: &[Leg], f: PathFn, opts: &PathOptions) -> Vec<SwivelPath> {
    let opts = *opts;
    legs.iter()
        .flat_map(|l| (0..2).map(move |k| f(&l.sensors[k], &l.leg[k], &l.images, &opts)))
        .collect()
}

fn bench(c: &mut Criterion) {
    let ex = simulate(&Scene::paper(), &SimOptions::default()).expect("the paper scene simulates");
    let decoded: Vec<(String, Decoded)> = ex
        .recordings
        .iter()
        .map(|(leg, bytes)| (leg.clone(), lh1::decode_recording(bytes)))
        .collect();
    let cal_runs: Vec<(&str, &Decoded, Option<&str>)> =
        decoded.iter().map(|(l, d)| (l.as_str(), d, None)).collect();
    let cal =
        calibrate_decoded(&ex.frame, &cal_runs, &CalOptions::default(), &mut |_| {}).expect("calibrates");
    let frame = cal.frame;
    let runs: Vec<(&str, &Decoded)> = decoded.iter().map(|(l, d)| (l.as_str(), d)).collect();
    let opts = ValOptions::default();
    let legs: Vec<Leg> = runs
        .iter()
        .map(|(name, d)| {
            let st = d.station_samples(&opts.samples, &runs);
            let l = &frame.legs[frame.leg_index(name).unwrap()];
            Leg {
                images: image_samples(&st.samples),
                sensors: [
                    frame.sensors.iter().map(|s| (s.channel, s.position)).collect(),
                    frame
                        .sensors
                        .iter()
                        .map(|s| (s.channel, frame.sensor_design(s)))
                        .collect(),
                ],
                leg: [l.position, l.design.unwrap_or(l.position)],
            }
        })
        .collect();
    let samples: usize = legs.iter().map(|l| l.images.len()).sum();
    // The same results, or the comparison means nothing. Every pose from scratch, the
    // all-sensor poses are the same code in both: times, points, residuals and skips the same
    // bits. Warm-started (the default), LM ends at the same least-squares minimum from another
    // start, within its stopping rule rather than in the same bits: measured 1.1e-9 m at the
    // swivel point, as far as two runs of LM iterated until the cost stops falling (from the
    // cold and from the warm pose) are from each other, because the cost is flat to rounding
    // over that much in the frame's weakest direction; 1e-8 m allowed, residuals to 1e-6
    // (relative). The triplet poses come from Newton started at the all-sensor pose
    // (`p3p::Triangle::nearest`), the previous ones from the closed form and LM: exact triplet
    // solutions both, whichever all-sensor pose picked them, so the triplet points may differ
    // by rounding only (~1e-14 m; 1e-12 m allowed).
    let cold = PathOptions {
        warm_start: false,
        ..PathOptions::default()
    };
    let now = all_paths(&legs, swivel_path);
    let before = all_paths(&legs, previous::swivel_path);
    let now_cold = paths_with(&legs, swivel_path, &cold);
    assert_eq!(now.len(), before.len());
    let (mut worst, mut worst_warm, mut worst_rms) = (0.0f64, 0.0f64, 0.0f64);
    for ((a, c), b) in now.iter().zip(&now_cold).zip(&before) {
        assert_eq!(
            (&c.times, &c.points, &c.rms, c.skipped),
            (&b.times, &b.points, &b.rms, b.skipped),
            "the all-sensor poses from scratch differ from the previous path's"
        );
        assert_eq!((&a.times, a.skipped), (&b.times, b.skipped));
        for (p, q) in a.points.iter().zip(&b.points) {
            worst_warm = worst_warm.max(p.distance(q));
        }
        for (x, y) in a.rms.iter().zip(&b.rms) {
            worst_rms = worst_rms.max((x - y).abs() / y);
        }
        for path in [a, c] {
            assert_eq!(path.triplet_points.len(), b.triplet_points.len());
            for (p, q) in path.triplet_points.iter().zip(&b.triplet_points) {
                worst = worst.max(p.distance(q));
            }
        }
    }
    assert!(
        worst_warm < 1e-8 && worst_rms < 1e-6,
        "warm-started poses {worst_warm:e} m (residuals {worst_rms:e}) from the previous path's"
    );
    assert!(
        worst < 1e-12,
        "triplet points {worst:e} m from the previous path's"
    );
    eprintln!("largest difference of a warm-started swivel point from the previous path's: {worst_warm:e} m (residual {worst_rms:e}, relative)");
    eprintln!("largest difference of a triplet point from the previous path's: {worst:e} m");
    let colds: usize = now.iter().map(|p| p.cold).sum();
    eprintln!("all-sensor poses solved from scratch with warm starts on: {colds}");
    let poses: usize = now.iter().map(|p| p.points.len()).sum();
    eprintln!("paper scene: {samples} samples, {poses} poses (measured and design positions)");

    let mut g = c.benchmark_group("validation pass per sample");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8))
        .throughput(Throughput::Elements(samples as u64));
    g.bench_function("swivel paths (current)", |b| {
        b.iter(|| all_paths(black_box(&legs), swivel_path))
    });
    g.bench_function("swivel paths, previous implementation (baseline)", |b| {
        b.iter(|| all_paths(black_box(&legs), previous::swivel_path))
    });
    g.bench_function("swivel paths, every pose from scratch (warm_start: false)", |b| {
        b.iter(|| paths_with(black_box(&legs), swivel_path, &cold))
    });
    // Where the time goes: the paper's triplet estimate (four P3P poses per sample and position
    // set) against the all-sensor pose alone (`validate --no-triplets`).
    let no_triplets = PathOptions {
        triplets: false,
        ..PathOptions::default()
    };
    g.bench_function("swivel paths without the triplet estimate (--no-triplets)", |b| {
        b.iter(|| paths_with(black_box(&legs), swivel_path, &no_triplets))
    });
    g.bench_function("validate_decoded", |b| {
        b.iter(|| validate_decoded(black_box(&frame), &runs, &opts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! The paper-size experiment from raw recordings through the library: decoding, the full
//! calibration (`lighthouse calibrate` without its file writing and plots) and the validation
//! pass (`lighthouse validate`). The recordings are made once, before timing, by
//! `lighthouse_sim::simulate` of the shipped paper scene (4 legs × 10 turns, ~7 MB).
//!
//! `cargo bench -p lighthouse --bench calibrate` (short measurement times: `bench/figures.sh`
//! runs it, not CI). The baseline in the same run is decoding alone, so the calibration's own
//! cost reads as the difference.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use lighthouse::calibrate::{calibrate_decoded, Options as CalOptions};
use lighthouse::validate::{validate_decoded, Options as ValOptions};
use lighthouse_decode::{self as lh1, Decoded};
use lighthouse_sim::{simulate, Scene, SimOptions};
use std::time::Duration;

fn decode_all(recordings: &[(String, Vec<u8>)]) -> Vec<(String, Decoded)> {
    recordings
        .iter()
        .map(|(leg, bytes)| (leg.clone(), lh1::decode_recording(bytes)))
        .collect()
}

fn runs(decoded: &[(String, Decoded)]) -> Vec<(&str, &Decoded, Option<&str>)> {
    decoded.iter().map(|(l, d)| (l.as_str(), d, None)).collect()
}

fn bench(c: &mut Criterion) {
    let ex = simulate(&Scene::paper(), &SimOptions::default()).expect("the paper scene simulates");
    let bytes: usize = ex.recordings.iter().map(|r| r.1.len()).sum();
    eprintln!("paper scene: {} recordings, {bytes} bytes", ex.recordings.len());
    let decoded = decode_all(&ex.recordings);
    let cal_opts = CalOptions::default();
    let cal = calibrate_decoded(&ex.frame, &runs(&decoded), &cal_opts, &mut |_| {}).expect("calibrates");
    assert!(cal.bundle.refined, "the bundle adjustment ran");

    let mut g = c.benchmark_group("paper experiment");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));
    g.throughput(criterion::Throughput::Bytes(bytes as u64));
    g.bench_function("decode 4 recordings (baseline)", |b| {
        b.iter(|| decode_all(black_box(&ex.recordings)))
    });
    g.bench_function("decode + calibrate", |b| {
        b.iter(|| {
            let d = decode_all(black_box(&ex.recordings));
            calibrate_decoded(&ex.frame, &runs(&d), &cal_opts, &mut |_| {}).unwrap()
        })
    });
    let ratio_only = CalOptions {
        bundle: false,
        ..CalOptions::default()
    };
    g.bench_function("decode + calibrate, no bundle adjustment", |b| {
        b.iter(|| {
            let d = decode_all(black_box(&ex.recordings));
            calibrate_decoded(&ex.frame, &runs(&d), &ratio_only, &mut |_| {}).unwrap()
        })
    });
    let val_runs: Vec<(&str, &Decoded)> = decoded.iter().map(|(l, d)| (l.as_str(), d)).collect();
    let val_opts = ValOptions::default();
    let v = validate_decoded(&cal.frame, &val_runs, &val_opts).expect("validates");
    let poses: usize = v.legs.iter().map(|l| l.measured.samples).sum();
    eprintln!("validation: {poses} samples with a pose (measured positions)");
    g.bench_function("validate (decoded runs, calibrated frame)", |b| {
        b.iter(|| validate_decoded(black_box(&cal.frame), &val_runs, &val_opts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

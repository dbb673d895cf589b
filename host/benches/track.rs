//! `lighthouse track` from a file, against real time: the 30 s `wand` scene (one object, two
//! base stations, ~0.5 m/s and ~90 °/s), decoded and tracked by the library path the command
//! runs (`track::input::from_decoded`, `setup_for`, `track_angles`).
//!
//! Rows, all on the same recording in the same run:
//! * `decode` — bytes → hits (the named baseline: what any tracker of this file must pay);
//! * `track ekf` / `track none` — from decoded angles to poses, per estimator;
//! * `track ekf, fixed angle σ` — the filter alone (`--angle-sigma`: no σ learnt alongside);
//! * `decode + track ekf` — the whole file path.
//!
//! Real-time factor = the recording's span (printed) ÷ the row's time.

use criterion::{criterion_group, criterion_main, Criterion};
use lighthouse::io::stations_file;
use lighthouse::track::object::Object;
use lighthouse::track::{input, setup_for, track_angles, FilterKind, TrackOptions};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let args = lighthouse::cli::simulate::Args {
        scene: "wand".into(),
        out: dir.path().to_path_buf(),
        seed: None,
        turns: None,
        duration: None,
        gateware: false,
        vcd: None,
        hits: false,
        corrupt: 0.0,
        drop_runs: 0.0,
    };
    assert_eq!(lighthouse::cli::simulate::run(args).unwrap(), 0);
    let frame = lighthouse::io::frame_file::read_object(&dir.path().join("frame.toml")).unwrap();
    let object = Object::from_frame(&frame, "frame").unwrap();
    let stations = stations_file::read(&dir.path().join("stations.toml")).unwrap();
    let bytes = std::fs::read(dir.path().join("wand.lhs")).unwrap();
    let angles = input::from_recording(&dir.path().join("wand.lhs")).unwrap();
    let span = angles.hits.last().unwrap().time - angles.hits[0].time;
    eprintln!(
        "wand recording: {:.1} s, {} bytes, {} sweep angles",
        span,
        bytes.len(),
        angles.hits.len()
    );

    let mut g = c.benchmark_group("track file");
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("decode (baseline)", |b| {
        b.iter(|| {
            input::from_decoded(
                &lighthouse_decode::decode_recording(black_box(&bytes)),
                String::new(),
            )
        })
    });
    for (name, filter) in [("track ekf", FilterKind::Ekf), ("track none", FilterKind::None)] {
        let options = TrackOptions {
            filter,
            ..TrackOptions::default()
        };
        let setup = setup_for(&angles, &object, Some((&stations, "stations.toml")), &options).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| {
                track_angles(black_box(&angles), &object, &setup, &options)
                    .poses
                    .len()
            })
        });
    }
    let fixed = TrackOptions {
        angle_sigma: Some(60e-6),
        ..TrackOptions::default()
    };
    let setup = setup_for(&angles, &object, Some((&stations, "stations.toml")), &fixed).unwrap();
    g.bench_function("track ekf, fixed angle σ", |b| {
        b.iter(|| {
            track_angles(black_box(&angles), &object, &setup, &fixed)
                .poses
                .len()
        })
    });
    let options = TrackOptions::default();
    g.bench_function("decode + track ekf", |b| {
        b.iter(|| {
            let a = input::from_decoded(
                &lighthouse_decode::decode_recording(black_box(&bytes)),
                String::new(),
            );
            let setup = setup_for(&a, &object, Some((&stations, "stations.toml")), &options).unwrap();
            track_angles(&a, &object, &setup, &options).poses.len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

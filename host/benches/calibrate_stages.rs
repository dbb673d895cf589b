//! Where `lighthouse calibrate` spends its time on the paper-size experiment: each stage of the
//! decoder and of the calibration timed alone, with CPU time next to wall time because the
//! build machine is shared (CPU time is what survives other people's builds).
//!
//! `cargo bench -p lighthouse --bench calibrate_stages [-- REPEATS]`
//!
//! Prints one row per stage (median over the repeats) and its share of the whole, then one
//! JSON line for `bench/figures.sh`. The recordings are made once by `lighthouse_sim::simulate`
//! of the shipped paper scene, before any timing.

use lighthouse::calibrate::{calibrate_decoded, Options as CalOptions};
use lighthouse::validate::{validate_decoded, Options as ValOptions};
use lighthouse_decode::{self as lh1, flashes, hits, pulses, slots, stations, windows, Decoded};
use lighthouse_sim::{simulate, Scene, SimOptions};
use nix::time::{clock_gettime, ClockId};
use std::hint::black_box;
use std::time::Instant;

fn cpu_now() -> f64 {
    let t = clock_gettime(ClockId::CLOCK_PROCESS_CPUTIME_ID).expect("process CPU clock");
    t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9
}

/// Median (wall, CPU) seconds of `repeats` runs of `f`.
fn time<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, f64) {
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        let (w, c) = (Instant::now(), cpu_now());
        black_box(f());
        cpu.push(cpu_now() - c);
        wall.push(w.elapsed().as_secs_f64());
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    (med(&mut wall), med(&mut cpu))
}

fn main() {
    // `cargo bench` passes `--bench`; a number among the arguments is the repeat count.
    let repeats = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(5)
        .max(1);
    let ex = simulate(&Scene::paper(), &SimOptions::default()).expect("the paper scene simulates");
    let recs = &ex.recordings;
    let bytes: usize = recs.iter().map(|r| r.1.len()).sum();
    let decoded: Vec<(String, Decoded)> = recs
        .iter()
        .map(|(l, b)| (l.clone(), lh1::decode_recording(b)))
        .collect();
    let collected: Vec<pulses::Pulses> = recs.iter().map(|r| pulses::collect(&r.1)).collect();
    let fl: Vec<(Vec<lh1::Flash>, slots::Layout)> = collected
        .iter()
        .map(|p| {
            let mut f = flashes::group(p);
            let l = slots::assign(&mut f, p.clock_hz);
            (f, l)
        })
        .collect();
    let wins: Vec<windows::Windows> = collected
        .iter()
        .zip(&fl)
        .map(|(p, (f, l))| windows::build(f, l, p.clock_hz, |t| p.seconds(t)))
        .collect();
    let runs: Vec<(&str, &Decoded, Option<&str>)> =
        decoded.iter().map(|(l, d)| (l.as_str(), d, None)).collect();
    let vruns: Vec<(&str, &Decoded)> = decoded.iter().map(|(l, d)| (l.as_str(), d)).collect();
    let full = CalOptions::default();
    let no_bundle = CalOptions {
        bundle: false,
        ..CalOptions::default()
    };
    let cal = calibrate_decoded(&ex.frame, &runs, &full, &mut |_| {}).expect("calibrates");
    let vopts = ValOptions::default();
    let plots = tempfile::tempdir().expect("a scratch directory");

    let mut rows: Vec<(&str, (f64, f64))> = vec![
        (
            "wire: bytes → events → pulses (pulses::collect)",
            time(repeats, || {
                recs.iter().map(|r| pulses::collect(&r.1)).collect::<Vec<_>>()
            }),
        ),
        (
            "sync flashes (flashes::group)",
            time(repeats, || {
                collected.iter().map(flashes::group).collect::<Vec<_>>()
            }),
        ),
        (
            "slots and windows (slots::assign, windows::build)",
            time(repeats, || {
                collected
                    .iter()
                    .zip(&fl)
                    .map(|(p, (f, _))| {
                        let mut f = f.clone();
                        let l = slots::assign(&mut f, p.clock_hz);
                        windows::build(&f, &l, p.clock_hz, |t| p.seconds(t))
                    })
                    .collect::<Vec<_>>()
            }),
        ),
        (
            "sweep hits (hits::classify)",
            time(repeats, || {
                collected
                    .iter()
                    .zip(&fl)
                    .zip(&wins)
                    .map(|((p, (f, _)), w)| hits::classify(p, f, &w.windows))
                    .collect::<Vec<_>>()
            }),
        ),
        (
            "OOTX info blocks (stations::decode)",
            time(repeats, || {
                fl.iter()
                    .zip(&wins)
                    .map(|((f, _), w)| stations::decode(f, &w.numbers))
                    .collect::<Vec<_>>()
            }),
        ),
        (
            "station samples + fcal (Decoded::station_samples)",
            time(repeats, || {
                decoded
                    .iter()
                    .map(|(_, d)| d.station_samples(&vopts.samples, &[]))
                    .collect::<Vec<_>>()
            }),
        ),
        (
            "calibration without bundle adjustment",
            time(repeats, || {
                calibrate_decoded(&ex.frame, &runs, &no_bundle, &mut |_| {}).unwrap()
            }),
        ),
        (
            "calibration with bundle adjustment (default)",
            time(repeats, || {
                calibrate_decoded(&ex.frame, &runs, &full, &mut |_| {}).unwrap()
            }),
        ),
        (
            "plots (plot::calibration::write_all)",
            time(repeats, || {
                lighthouse::plot::calibration::write_all(&cal, plots.path()).unwrap()
            }),
        ),
        (
            "validation (validate_decoded)",
            time(repeats, || validate_decoded(&cal.frame, &vruns, &vopts).unwrap()),
        ),
    ];
    // What `lighthouse calibrate` does, end to end in memory: decode, calibrate, plot.
    let whole = time(repeats, || {
        let d: Vec<(String, Decoded)> = recs
            .iter()
            .map(|(l, b)| (l.clone(), lh1::decode_recording(b)))
            .collect();
        let r: Vec<(&str, &Decoded, Option<&str>)> = d.iter().map(|(l, d)| (l.as_str(), d, None)).collect();
        let c = calibrate_decoded(&ex.frame, &r, &full, &mut |_| {}).unwrap();
        lighthouse::plot::calibration::write_all(&c, plots.path()).unwrap()
    });
    rows.push(("whole: decode + calibrate + plots", whole));
    println!(
        "paper scene: {} recordings, {bytes} bytes; median of {repeats} repeats",
        recs.len()
    );
    println!(
        "{:<52} {:>10} {:>10} {:>8}",
        "stage", "wall ms", "CPU ms", "of whole"
    );
    for (name, (w, c)) in &rows {
        println!(
            "{name:<52} {:>10.2} {:>10.2} {:>7.1}%",
            w * 1e3,
            c * 1e3,
            100.0 * c / whole.1
        );
    }
    let json: Vec<String> = rows
        .iter()
        .map(|(n, (w, c))| format!(r#"{{"stage": "{n}", "wall_s": {w:e}, "cpu_s": {c:e}}}"#))
        .collect();
    println!(
        "JSON {{\"bytes\": {bytes}, \"repeats\": {repeats}, \"stages\": [{}]}}",
        json.join(", ")
    );
}

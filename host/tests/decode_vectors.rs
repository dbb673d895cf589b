//! `lighthouse decode` against the independent vectors in `shared/vectors/`, and on bad input.

use lighthouse::decode_report as summary;
use lighthouse_decode::decode_recording;
use std::path::{Path, PathBuf};
use std::process::Command;

fn vectors(set: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/vectors")
        .join(set)
}

fn truth(set: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(vectors(set).join("truth.json")).unwrap()).unwrap()
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.trim_end_matches('\r').split(',').map(str::to_string).collect())
        .collect()
}

fn lighthouse(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn every_vector_file_decodes_cleanly_with_the_true_id_and_pulse_count() {
    for set in ["swivel-paper", "swivel-paper-noisy"] {
        let t = truth(set);
        for (leg, run) in t["runs"].as_object().unwrap() {
            let bytes = std::fs::read(vectors(set).join(run["file"].as_str().unwrap())).unwrap();
            let d = decode_recording(&bytes);
            assert_eq!(d.stats.bad_frames(), 0, "{set}/{leg}");
            assert_eq!(d.stats.pulses, run["pulses"].as_u64().unwrap(), "{set}/{leg}");
            assert_eq!(
                d.info().map(|i| i.id as u64),
                t["base_station_id"].as_u64(),
                "{set}/{leg}"
            );
            assert_eq!(d.dropped, 0);
        }
    }
}

#[test]
fn pulses_match_the_vector_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.csv");
    let file = vectors("swivel-paper").join("swivel-l1.lhs");
    let o = lighthouse(&[
        "decode",
        file.to_str().unwrap(),
        "--pulses",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let ours = csv_rows(&out);
    let theirs = csv_rows(&vectors("swivel-paper").join("l1-pulses.csv"));
    assert_eq!(ours.len(), theirs.len());
    assert_eq!(ours, theirs);
}

/// Decoded angles by (window, channel, axis), checked against the vector's true angles.
fn angle_errors(set: &str) -> Vec<f64> {
    let bytes = std::fs::read(vectors(set).join("swivel-l1.lhs")).unwrap();
    let d = decode_recording(&bytes);
    let truth = csv_rows(&vectors(set).join("l1-hits.csv"));
    assert_eq!(d.hits.len(), truth.len());
    let ours: std::collections::HashMap<(u64, u8, lighthouse_lh1::Axis), f64> = d
        .hits
        .iter()
        .map(|h| ((h.window, h.channel, h.axis), h.angle))
        .collect();
    truth
        .iter()
        .map(|r| {
            let key = (
                r[0].parse().unwrap(),
                r[2].parse().unwrap(),
                r[1].parse().unwrap(),
            );
            let ours = ours
                .get(&key)
                .unwrap_or_else(|| panic!("hit {key:?} not decoded"));
            ours - r[3].parse::<f64>().unwrap()
        })
        .collect()
}

#[test]
fn angles_agree_with_the_vector_within_the_tick_quantisation() {
    let e = angle_errors("swivel-paper");
    let worst = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(worst < 10e-6, "worst angle error {worst:e} rad");
}

/// E[min of `n` standard normal draws]: ∫ x·n·φ(x)·(1 − Φ(x))^(n−1) dx, with Φ summed along.
fn expected_minimum_of_normals(n: i32) -> f64 {
    let h = 1e-4;
    let phi = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let (mut cdf, mut sum) = (0.0, 0.0);
    for k in -100_000..100_000 {
        let x = (k as f64 + 0.5) * h;
        cdf += phi(x) * h;
        sum += x * n as f64 * phi(x) * (1.0 - cdf + 0.5 * phi(x) * h).powi(n - 1) * h;
    }
    sum
}

#[test]
fn noisy_angles_scatter_as_the_vector_says() {
    // The vector's README: ~21.2 µrad RMS from 40 ns edge jitter.
    let e = angle_errors("swivel-paper-noisy");
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    assert!(rms < 30e-6 && rms > 10e-6, "rms {rms:e}");
    // The flash time is the earliest rise of the flash (the corrected contract: real sensors
    // trigger late, never early, and the factory calibration's phase is defined so). This
    // generator jitters every rise by 40 ns around the true flash start, so the earliest of the
    // four sensors' rises is early by the expected minimum of four normal draws, and every angle
    // late by ω times that.
    let omega = std::f64::consts::PI / lighthouse_lh1::WINDOW_S;
    let expected = -omega * 40e-9 * expected_minimum_of_normals(4);
    assert!(
        (mean - expected).abs() < 2e-6,
        "bias {mean:e}, expected {expected:e}"
    );
}

#[test]
fn json_and_csv_have_the_contract_keys_and_columns() {
    let dir = tempfile::tempdir().unwrap();
    let (json, csv) = (dir.path().join("d.json"), dir.path().join("d.csv"));
    let file = vectors("swivel-paper").join("swivel-l2.lhs");
    let o = lighthouse(&[
        "decode",
        file.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for k in [
        "bytes",
        "frames",
        "bad_frames",
        "pulses",
        "dropped",
        "clock_hz",
        "duration",
        "windows",
        "window_period",
        "base_stations",
    ] {
        assert!(j.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(
        j["base_stations"][0]["id"],
        truth("swivel-paper")["base_station_id"]
    );
    for k in ["phase", "tilt", "curve", "gibphase", "gibmag"] {
        assert!(j["base_stations"][0]["fcal"][k].is_array());
    }
    assert_eq!(j["bad_frames"], 0);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "time,channel,axis,angle,width,station"
    );
    assert_eq!(text.lines().count() - 1, j["hits"].as_u64().unwrap() as usize);
    let stdout = String::from_utf8_lossy(&o.stdout);
    for word in [
        "duration",
        "channel  0",
        "bad",
        "dropped",
        "window period",
        "4283364997",
    ] {
        assert!(stdout.contains(word), "summary lacks {word}: {stdout}");
    }
}

/// Deterministic byte corruption (xorshift), so the test does not depend on a random seed.
fn corrupt(bytes: &mut [u8], one_in: u64, seed: u64) -> usize {
    let mut x = seed | 1;
    let mut n = 0;
    for b in bytes.iter_mut() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        if x.is_multiple_of(one_in) {
            *b ^= (x >> 32) as u8 | 1;
            n += 1;
        }
    }
    n
}

#[test]
fn one_corrupt_byte_in_ten_thousand_keeps_99_percent_of_pulses() {
    for (k, leg) in ["l1", "l2", "l3", "l4"].iter().enumerate() {
        let mut bytes = std::fs::read(vectors("swivel-paper").join(format!("swivel-{leg}.lhs"))).unwrap();
        let clean = decode_recording(&bytes).stats.pulses;
        let n = corrupt(&mut bytes, 10_000, 0x9E37_79B9_7F4A_7C15 + k as u64);
        assert!(n > 0);
        let d = decode_recording(&bytes);
        assert!(
            d.stats.bad_frames() > 0,
            "{leg}: {n} corrupt bytes but no bad frame"
        );
        assert!(
            d.stats.pulses as f64 >= 0.99 * clean as f64,
            "{leg}: {} of {clean}",
            d.stats.pulses
        );
        // The geometry survives: hits are still decoded.
        assert!(
            d.hits.len() as f64 > 0.98 * 9600.0,
            "{leg}: {} hits",
            d.hits.len()
        );
    }
}

#[test]
fn empty_truncated_and_random_files_decode_with_honest_counts() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::read(vectors("swivel-paper").join("swivel-l1.lhs")).unwrap();
    let mut x = 7u64;
    let random: Vec<u8> = (0..50_000)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 56) as u8
        })
        .collect();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty", vec![]),
        ("truncated", full[..full.len() / 2 + 3].to_vec()),
        ("random", random),
    ];
    for (name, bytes) in cases {
        let path = dir.path().join(format!("{name}.lhs"));
        std::fs::write(&path, &bytes).unwrap();
        let json = dir.path().join(format!("{name}.json"));
        let o = lighthouse(&["decode", path.to_str().unwrap(), "--json", json.to_str().unwrap()]);
        let s = summary::DecodeReport::of(&decode_recording(&bytes));
        if name == "truncated" {
            assert_eq!(
                o.status.code(),
                Some(0),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let j: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
            assert_eq!(j["bytes"].as_u64().unwrap(), bytes.len() as u64, "{name}");
            assert_eq!(j["frames"].as_u64().unwrap(), s.frames);
        } else {
            // Not a recording (no intact frame): one error line that still gives the counts,
            // exit 2 and no JSON (host/tests/bad_input.rs has the whole table).
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{name}: {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "{err}");
            let expect = if bytes.is_empty() {
                "the file is empty".to_string()
            } else {
                format!(
                    "no intact frame in {} bytes ({} bad frames)",
                    bytes.len(),
                    s.bad_frames
                )
            };
            assert!(err.contains(&expect), "{name}: {err}");
            assert!(!json.exists(), "{name}: JSON written");
        }
        match name {
            "empty" => assert_eq!((s.frames, s.bad_frames), (0, 0)),
            "truncated" => assert_eq!(s.bad_frames_by_cause.truncated, 1),
            _ => assert!(
                s.bad_frames > 100,
                "random bytes gave only {} bad frames",
                s.bad_frames
            ),
        }
    }
}

#[test]
fn a_missing_file_is_a_one_line_error_and_exit_2() {
    let o = lighthouse(&["decode", "/nonexistent/x.lhs"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn a_run_that_lost_its_ootx_frames_borrows_the_sessions_factory_calibration() {
    let dir = vectors("swivel-paper");
    let l1 = decode_recording(&std::fs::read(dir.join("swivel-l1.lhs")).unwrap());
    let own = l1.info().expect("the vector carries OOTX").clone();
    let mut lost = l1.clone();
    for s in &mut lost.base_stations {
        s.info = None;
    }
    assert!(lost.info().is_none());
    // Its own info when it has one; another run's, named, when it has none; none alone.
    let (info, from) = l1
        .session_info(lighthouse_lh1::Slot::First, &[("l2", &lost)])
        .unwrap();
    assert_eq!((info, from), (&own, None));
    let (info, from) = lost
        .session_info(lighthouse_lh1::Slot::First, &[("l2", &lost), ("l1", &l1)])
        .unwrap();
    assert_eq!((info, from), (&own, Some("l1")));
    assert!(lost
        .session_info(lighthouse_lh1::Slot::First, &[("l2", &lost)])
        .is_none());
}

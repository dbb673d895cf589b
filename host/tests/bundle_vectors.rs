//! The bundle adjustment on the independent test vectors: validation σ with the calibrated
//! frame against σ with the generator's true frame, and every sensor-to-leg distance.

use lighthouse::calibrate::{calibrate_decoded, Calibration, Options};
use lighthouse::validate::{self, validate_decoded};
use lighthouse_decode as lh1;

mod common;
use common::{dist, frame_and_runs, swivel_values, true_frame, vectors};

struct Figures {
    /// Per leg: (name, σ calibrated, σ true).
    sigma: Vec<(String, f64, f64)>,
    /// Largest sensor-to-leg distance error, metres.
    worst_distance: f64,
    cal: Calibration,
}

fn run(name: &str, opts: &Options) -> Figures {
    let dir = vectors(name);
    let (frame, decoded) = frame_and_runs(&dir);
    let runs: Vec<(&str, &lh1::Decoded, Option<&str>)> =
        decoded.iter().map(|(n, d)| (n.as_str(), d, None)).collect();
    let t0 = std::time::Instant::now();
    let cal = calibrate_decoded(&frame, &runs, opts, &mut |_| {}).unwrap();
    eprintln!(
        "{name}: calibration took {:?}; bundle adjustment {:?}",
        t0.elapsed(),
        cal.bundle
    );
    let truth = true_frame(&dir, &frame);
    let vruns: Vec<(&str, &lh1::Decoded)> = decoded.iter().map(|(n, d)| (n.as_str(), d)).collect();
    let vopts = validate::Options::default();
    let v_cal = validate_decoded(&cal.frame, &vruns, &vopts).unwrap();
    let v_true = validate_decoded(&truth, &vruns, &vopts).unwrap();
    let sigma: Vec<(String, f64, f64)> = v_cal
        .legs
        .iter()
        .zip(&v_true.legs)
        .map(|(c, t)| (c.name.clone(), c.measured.sigma, t.measured.sigma))
        .collect();
    let mut worst_distance = 0.0f64;
    for (s, st) in cal.frame.sensors.iter().zip(&truth.sensors) {
        for (l, lt) in cal.frame.legs.iter().zip(&truth.legs) {
            let e = dist(&s.position, &l.position) - dist(&st.position, &lt.position);
            eprintln!("  {} – {}: {:+.4} mm", s.channel, l.name, e * 1e3);
            worst_distance = worst_distance.max(e.abs());
        }
    }
    for (leg, c, t) in &sigma {
        eprintln!(
            "{name} leg {leg}: σ calibrated {:.1} µm, σ true {:.1} µm, ratio {:.3}",
            c * 1e6,
            t * 1e6,
            c / t
        );
    }
    eprintln!(
        "{name}: worst sensor-to-leg distance error {:.4} mm",
        worst_distance * 1e3
    );
    Figures {
        sigma,
        worst_distance,
        cal,
    }
}

#[test]
fn refined_frame_validates_like_the_true_frame() {
    let f = run("swivel-paper", &Options::default());
    let r = &f.cal.bundle;
    assert!(r.refined, "{:?}", r.reason);
    assert!(r.rms_after < r.rms_before, "{r:?}");
    assert!(r.samples > 0 && r.observations >= 4 * r.samples / 2);
    for (leg, c, t) in &f.sigma {
        assert!(
            *c <= 1.15 * t,
            "leg {leg}: σ calibrated {:.1} µm > 1.15 × σ true {:.1} µm",
            c * 1e6,
            t * 1e6
        );
    }
    assert!(f.worst_distance < 0.15e-3, "{:.4} mm", f.worst_distance * 1e3);
    let json = f.cal.to_json();
    assert_eq!(json["bundle"]["refined"], serde_json::json!(true));
    assert!(json["bundle"]["rms_after"].as_f64().unwrap() < json["bundle"]["rms_before"].as_f64().unwrap());
}

#[test]
fn the_bundle_adjustment_can_be_switched_off() {
    let opts = Options {
        bundle: false,
        ..Options::default()
    };
    let f = run("swivel-paper", &opts);
    assert!(!f.cal.bundle.refined);
    assert_eq!(f.cal.bundle.reason.as_deref(), Some("disabled"));
    assert_eq!(f.cal.to_json()["bundle"]["refined"], serde_json::json!(false));
}

/// The figures with 40 ns edge jitter (reported, loosely bounded).
#[test]
fn noisy_vectors_refined() {
    let f = run("swivel-paper-noisy", &Options::default());
    assert!(f.cal.bundle.refined, "{:?}", f.cal.bundle.reason);
    assert!(f.worst_distance < 0.3e-3, "{:.4} mm", f.worst_distance * 1e3);
    for (leg, c, t) in &f.sigma {
        assert!(
            *c <= 1.5 * t,
            "leg {leg}: σ {:.1} µm vs true {:.1} µm",
            c * 1e6,
            t * 1e6
        );
    }
}

fn cli(args: &[&str]) -> anyhow::Result<i32> {
    use clap::Parser;
    let mut full = vec!["lighthouse"];
    full.extend_from_slice(args);
    lighthouse::cli::run(lighthouse::cli::Cli::try_parse_from(full)?)
}

/// `--no-bundle` skips the adjustment and `--bundle-samples` thins it; the old spellings
/// (`--no-refine`, `--refine-samples`) still work, for scripts.
#[test]
fn cli_reports_the_bundle_adjustment_and_no_bundle_skips_it() {
    let v = vectors("swivel-paper");
    let frame = v.join("frame.toml").display().to_string();
    let sw = swivel_values(&v);
    for (extra, refined, samples) in [
        (None, true, None),
        (Some("--no-bundle"), false, None),
        (Some("--no-refine"), false, None),
        (Some("--bundle-samples=100"), true, Some(400)),
        (Some("--refine-samples=100"), true, Some(400)),
    ] {
        let out = tempfile::tempdir().unwrap();
        let mut args = vec![
            "calibrate",
            "--frame",
            &frame,
            "--out",
            out.path().to_str().unwrap(),
            "--no-plots",
        ];
        for s in &sw {
            args.extend(["--swivel", s.as_str()]);
        }
        args.extend(extra);
        assert_eq!(cli(&args).unwrap(), 0);
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.path().join("report.json")).unwrap()).unwrap();
        assert!(report.get("refinement").is_none());
        let r = &report["bundle"];
        assert_eq!(r["refined"], serde_json::json!(refined), "{extra:?}: {r}");
        if let Some(n) = samples {
            assert_eq!(r["samples"], serde_json::json!(n), "{extra:?}");
        }
        if refined {
            assert!(r["samples"].as_u64().unwrap() >= 4 * 100);
            assert!(r["rms_after"].as_f64().unwrap() < 0.1 * r["rms_before"].as_f64().unwrap());
            assert_eq!(r["runs"].as_array().unwrap().len(), 4);
        } else {
            assert_eq!(r["reason"], serde_json::json!("disabled"));
        }
    }
}

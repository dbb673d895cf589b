//! The calibration on the independent test vectors (`shared/vectors/swivel-paper*`): every
//! sensor-to-leg distance of the calibrated frame against the generator's truth.

use lighthouse::calibrate::{calibrate_decoded, Options};
use lighthouse::io::frame_file;
use lighthouse_decode as lh1;

mod common;
use common::{dist, frame_and_runs, swivel_values, true_frame, vectors};

/// Largest error of any sensor-to-leg distance, and of the design frame, in metres.
fn run(name: &str, opts: &Options) -> (f64, f64) {
    let dir = vectors(name);
    let (frame, decoded) = frame_and_runs(&dir);
    let t = true_frame(&dir, &frame);
    let runs: Vec<(&str, &lh1::Decoded, Option<&str>)> =
        decoded.iter().map(|(n, d)| (n.as_str(), d, None)).collect();
    let started = std::time::Instant::now();
    let cal = calibrate_decoded(&frame, &runs, opts, &mut |_| {}).unwrap();
    eprintln!(
        "{name}: calibration (after decoding) took {:?}",
        started.elapsed()
    );
    eprintln!("{}\n{}", cal.legs_table(), cal.sensors_table());
    let out = &cal.frame;
    let (mut worst, mut worst_design) = (0.0f64, 0.0f64);
    for (s, st) in out.sensors.iter().zip(&t.sensors) {
        for (leg, lt) in out.legs.iter().zip(&t.legs) {
            let want = dist(&st.position, &lt.position);
            let got = dist(&s.position, &leg.position);
            let design = dist(&s.design.unwrap(), &leg.design.unwrap_or(leg.position));
            eprintln!(
                "  {} – {}: error {:+.4} mm (design {:+.4} mm)",
                s.channel,
                leg.name,
                (got - want) * 1e3,
                (design - want) * 1e3
            );
            worst = worst.max((got - want).abs());
            worst_design = worst_design.max((design - want).abs());
        }
    }
    // The calibrated frame is a valid frame file.
    let text = frame_file::to_toml(out, "test").unwrap();
    assert_eq!(&frame_file::parse(&text, "calibrated").unwrap(), out);
    (worst, worst_design)
}

fn sequential() -> Options {
    Options {
        joint: false,
        ..Options::default()
    }
}

// Measured here: joint 0.067 mm, sequential (the paper's order) 0.105 mm; design frame 3.6 mm.
#[test]
fn noise_free_vectors_within_0_15_mm() {
    for (mode, opts) in [("joint", Options::default()), ("sequential", sequential())] {
        let (worst, design) = run("swivel-paper", &opts);
        eprintln!(
            "swivel-paper, {mode}: worst sensor-to-leg error {:.4} mm (design {:.4} mm)",
            worst * 1e3,
            design * 1e3
        );
        assert!(worst < 0.15e-3, "{mode}: worst error {:.4} mm", worst * 1e3);
        assert!(worst < design / 10.0);
    }
}

// Measured here: joint 0.165 mm, sequential 0.227 mm; design frame 3.1 mm.
#[test]
fn noisy_vectors_well_under_a_millimetre() {
    for (mode, opts) in [("joint", Options::default()), ("sequential", sequential())] {
        let (worst, design) = run("swivel-paper-noisy", &opts);
        eprintln!(
            "swivel-paper-noisy, {mode}: worst sensor-to-leg error {:.4} mm (design {:.4} mm)",
            worst * 1e3,
            design * 1e3
        );
        assert!(worst < 0.3e-3, "{mode}: worst error {:.4} mm", worst * 1e3);
    }
}

fn cli(args: &[&str]) -> anyhow::Result<i32> {
    use clap::Parser;
    let mut full = vec!["lighthouse"];
    full.extend_from_slice(args);
    lighthouse::cli::run(lighthouse::cli::Cli::try_parse_from(full)?)
}

#[test]
fn cli_writes_frame_report_and_plots() {
    let v = vectors("swivel-paper");
    let out = tempfile::tempdir().unwrap();
    let frame = v.join("frame.toml").display().to_string();
    let sw = swivel_values(&v);
    let mut args = vec![
        "calibrate",
        "--frame",
        &frame,
        "--out",
        out.path().to_str().unwrap(),
    ];
    for s in &sw {
        args.extend(["--swivel", s.as_str()]);
    }
    assert_eq!(cli(&args).unwrap(), 0);
    for f in [
        "frame.toml",
        "report.json",
        "ellipses.svg",
        "angles-l1.svg",
        "angles-l4.svg",
    ] {
        assert!(out.path().join(f).is_file(), "{f} missing");
    }
    let svg = std::fs::read_to_string(out.path().join("ellipses.svg")).unwrap();
    for text in [
        "swivel about leg l1",
        "swivel about leg l4",
        "tan θ",
        "tan φ",
        "s1",
        "s4",
    ] {
        assert!(svg.contains(text), "ellipses.svg lacks {text:?}");
    }
    let svg = std::fs::read_to_string(out.path().join("angles-l2.svg")).unwrap();
    assert!(svg.contains("θ during the swivel about leg l2") && svg.contains("sample"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("report.json")).unwrap()).unwrap();
    assert_eq!(report["legs"].as_array().unwrap().len(), 4);
    let s0 = &report["sensors"][0];
    for k in [
        "channel", "name", "position", "design", "ratios", "residual", "conics",
    ] {
        assert!(!s0[k].is_null(), "sensor key {k} missing");
    }
    assert_eq!(s0["ratios"].as_object().unwrap().len(), 4);
    assert!(s0["conics"]["l1"]["rms_sampson"].as_f64().unwrap() < 1e-5);
    let r0 = &report["runs"][0];
    for k in ["leg", "samples", "pulses", "bad_frames", "dropped"] {
        assert!(!r0[k].is_null(), "run key {k} missing");
    }
    assert_eq!(r0["pulses"].as_u64(), Some(19200));
    // The calibrated frame is a valid --frame, also for `legs`.
    let calibrated = out.path().join("frame.toml").display().to_string();
    let legs_json = out.path().join("legs.json");
    assert_eq!(
        cli(&[
            "legs",
            "--frame",
            &calibrated,
            "--json",
            legs_json.to_str().unwrap()
        ])
        .unwrap(),
        0
    );
    let legs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&legs_json).unwrap()).unwrap();
    assert_eq!(legs["distances"].as_array().unwrap().len(), 6);
    assert_eq!(legs["source"], "fitted");
}

#[test]
fn cli_refuses_too_few_legs_and_bad_arguments() {
    let v = vectors("swivel-paper");
    let out = tempfile::tempdir().unwrap();
    let frame = v.join("frame.toml").display().to_string();
    let o = out.path().to_str().unwrap();
    let l1 = format!("l1={}", v.join("swivel-l1.lhs").display());
    let l2 = format!("l2={}", v.join("swivel-l2.lhs").display());
    let e = cli(&[
        "calibrate",
        "--frame",
        &frame,
        "--out",
        o,
        "--swivel",
        &l1,
        "--swivel",
        &l2,
    ])
    .unwrap_err();
    let msg = format!("{e:#}");
    assert!(msg.contains("at least 3 legs"), "{msg}");
    assert!(msg.contains("no recording for leg(s) l3, l4"), "{msg}");
    let bad = format!("l9={}", v.join("swivel-l1.lhs").display());
    let msg = format!(
        "{:#}",
        cli(&["calibrate", "--frame", &frame, "--out", o, "--swivel", &bad]).unwrap_err()
    );
    assert!(msg.contains("no leg \"l9\""), "{msg}");
    let msg = format!(
        "{:#}",
        cli(&[
            "calibrate",
            "--frame",
            &frame,
            "--out",
            o,
            "--swivel",
            &l1,
            "--swivel",
            &l1
        ])
        .unwrap_err()
    );
    assert!(msg.contains("more than once"), "{msg}");
    // One recording given for three legs.
    let same: Vec<String> = ["l1", "l2", "l3"]
        .iter()
        .map(|l| format!("{l}={}", v.join("swivel-l1.lhs").display()))
        .collect();
    let e = cli(&[
        "calibrate",
        "--frame",
        &frame,
        "--out",
        o,
        "--swivel",
        &same[0],
        "--swivel",
        &same[1],
        "--swivel",
        &same[2],
    ]);
    let msg = format!("{:#}", e.unwrap_err());
    assert!(msg.contains("the same recording"), "{msg}");
}

/// `calibrate --validate` samples each recording once for both jobs; its files must be the ones
/// `calibrate` and then `validate` of the frame it wrote give, byte for byte.
#[test]
fn calibrate_with_validate_writes_what_calibrate_then_validate_write() {
    let v = vectors("swivel-paper");
    let frame = v.join("frame.toml").display().to_string();
    let sw = swivel_values(&v);
    let (together, apart) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let calibrate = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["calibrate", "--frame", &frame, "--out", out.to_str().unwrap()];
        for s in &sw {
            args.extend(["--swivel", s.as_str()]);
        }
        args.extend_from_slice(extra);
        cli(&args).unwrap()
    };
    assert_eq!(calibrate(together.path(), &["--validate"]), 0);
    assert_eq!(calibrate(apart.path(), &[]), 0);
    let written = apart.path().join("frame.toml").display().to_string();
    let json = apart.path().join("validation.json").display().to_string();
    let dir = apart.path().display().to_string();
    let mut args = vec!["validate", "--frame", &written, "--json", &json, "--plots", &dir];
    for s in &sw {
        args.extend(["--swivel", s.as_str()]);
    }
    assert_eq!(cli(&args).unwrap(), 0);
    let names = |d: &std::path::Path| {
        let mut n: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    let files = names(together.path());
    assert_eq!(files, names(apart.path()));
    for f in ["validation.json", "validation.svg", "frame.toml", "report.json"] {
        assert!(files.iter().any(|n| n == f), "{f} missing");
    }
    for f in &files {
        let (a, b) = (
            std::fs::read(together.path().join(f)).unwrap(),
            std::fs::read(apart.path().join(f)).unwrap(),
        );
        assert!(
            a == b,
            "{f} differs between calibrate --validate and calibrate + validate"
        );
    }
    let val: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(together.path().join("validation.json")).unwrap())
            .unwrap();
    assert_eq!(val["legs"].as_array().unwrap().len(), 4);
}

//! Calibration over a lossy link (issue 6, point 2): bytes changed in flight, runs of bytes
//! lost, and pulses dropped by the gateware's full FIFO. The decoder must keep every intact
//! frame and count the rest; the calibration must go on with what survived, say how much was
//! lost, and lose accuracy no faster than the loss justifies.
//!
//! The world is the paper scene (seed 7) with three turns per leg instead of ten, so each
//! calibration takes about a second; the link's faults come from `lighthouse_sim::link`.

use lighthouse::calibrate::{calibrate_decoded, Calibration, Options};
use lighthouse_decode::{decode_recording, Decoded};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_sim::{damage, simulate, Experiment, LinkFaults, Scene, SimOptions, Truth};
use lighthouse_wire::{decode_all, DecodeStats, Frame, DELIMITER};
use std::sync::OnceLock;

/// Turns per leg: ~3,000 samples per run, every sensor on every leg.
const TURNS: u32 = 3;

fn sim_opts() -> SimOptions {
    SimOptions {
        seed: Some(7),
        turns: Some(TURNS),
        ..SimOptions::default()
    }
}

fn paper() -> &'static Experiment {
    static EX: OnceLock<Experiment> = OnceLock::new();
    EX.get_or_init(|| simulate(&Scene::paper(), &sim_opts()).unwrap())
}

/// The paper scene with another UART and FIFO (same world, same seed: same truth).
fn paper_with(baud: u32, fifo_depth_log2: usize, duration: Option<f64>) -> Experiment {
    let mut scene = Scene::paper();
    scene.gateware.baud = baud;
    scene.gateware.fifo_depth_log2 = fifo_depth_log2;
    simulate(
        &scene,
        &SimOptions {
            duration,
            ..sim_opts()
        },
    )
    .unwrap()
}

fn faults(corrupt: f64, drop_fraction: f64) -> LinkFaults {
    LinkFaults {
        corrupt,
        drop_fraction,
        seed: 1,
        ..LinkFaults::default()
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Worst error of a sensor-to-leg distance of the calibrated frame, metres.
fn worst_distance_error(cal: &FrameSpec, truth: &Truth) -> f64 {
    let mut worst = 0.0f64;
    for s in &cal.sensors {
        let ts = truth.sensors.iter().find(|t| t.channel == s.channel).unwrap();
        for l in &cal.legs {
            let tl = truth.legs.iter().find(|t| t.name == l.name).unwrap();
            worst = worst.max((dist(s.position, l.position) - dist(ts.position, tl.position)).abs());
        }
    }
    worst
}

/// Largest move of a sensor between two calibrations of the same frame, metres: what the
/// loss alone did, whatever the clean calibration's own error.
fn largest_move(a: &FrameSpec, b: &FrameSpec) -> f64 {
    a.sensors
        .iter()
        .zip(&b.sensors)
        .map(|(x, y)| dist(x.position, y.position))
        .fold(0.0, f64::max)
}

/// Every recording through the link (one seed per recording), decoded.
fn through_link(ex: &Experiment, f: &LinkFaults) -> Vec<Decoded> {
    ex.recordings
        .iter()
        .enumerate()
        .map(|(i, (_, clean))| {
            let f = LinkFaults {
                seed: f.seed * 100 + i as u64,
                ..f.clone()
            };
            decode_recording(&damage(clean, &f).unwrap().bytes)
        })
        .collect()
}

fn calibrate(ex: &Experiment, decoded: &[Decoded]) -> anyhow::Result<Calibration> {
    let runs: Vec<(&str, &Decoded, Option<&str>)> = ex
        .recordings
        .iter()
        .zip(decoded)
        .map(|((leg, _), d)| (leg.as_str(), d, None))
        .collect();
    calibrate_decoded(&ex.frame, &runs, &Options::default(), &mut |_| {})
}

/// The frames of a clean stream with the offset each starts at.
fn frames_at(clean: &[u8]) -> std::collections::HashMap<usize, Frame> {
    let mut out = std::collections::HashMap::new();
    let mut start = 0;
    for (i, &b) in clean.iter().enumerate() {
        if b == DELIMITER {
            let (f, _) = decode_all(&clean[start..=i]);
            if let [f] = f[..] {
                out.insert(start, f);
            }
            start = i + 1;
        }
    }
    out
}

/// Blocks the decoder must account for: non-empty runs of bytes between delimiters, the last
/// one (if the stream does not end on a delimiter) counted as truncated.
fn blocks(bytes: &[u8]) -> u64 {
    bytes.split(|&b| b == DELIMITER).filter(|b| !b.is_empty()).count() as u64
}

#[test]
fn decode_keeps_exactly_the_intact_frames_and_counts_the_rest() {
    let ex = paper();
    let (mut chance_frames, mut rebuilt, mut bad_seen) = (0, 0, 0);
    for (name, f) in [
        ("1e-4", faults(1e-4, 0.0)),
        ("1e-3", faults(1e-3, 0.0)),
        ("runs 1 %", faults(0.0, 0.01)),
        ("1e-3 + runs 1 %", faults(1e-3, 0.01)),
    ] {
        for (i, (leg, clean)) in ex.recordings.iter().enumerate() {
            let d = damage(
                clean,
                &LinkFaults {
                    seed: 10 + i as u64,
                    ..f.clone()
                },
            )
            .unwrap();
            let sent = frames_at(clean);
            let want: Vec<Frame> = d.intact_frames(clean).iter().map(|s| sent[&s.start]).collect();
            let (got, stats) = decode_all(&d.bytes);
            // The intact frames are a subsequence of what decoded, in order; anything else that
            // decoded is a damaged block whose CRC-8 matched by chance.
            let sent_set: std::collections::HashSet<&Frame> = sent.values().collect();
            let mut k = 0;
            for g in &got {
                if k < want.len() && *g == want[k] {
                    k += 1;
                } else if sent_set.contains(g) {
                    // A lost run whose length is a multiple of the frame's, between two frames
                    // that begin alike (same sensor, close rise): the pieces left make up the
                    // later frame again, exactly as sent.
                    rebuilt += 1;
                } else {
                    chance_frames += 1;
                }
            }
            assert_eq!(k, want.len(), "{name}, {leg}: an intact frame was lost");
            // Every block is either a good frame or a bad one counted by cause.
            assert_eq!(stats.frames, got.len() as u64);
            assert_eq!(
                stats.frames + stats.bad_frames(),
                blocks(&d.bytes),
                "{name}, {leg}"
            );
            assert!(stats.bad_frames() > 0, "{name}, {leg}: the damage shows");
            assert!(
                stats.bad_frames() <= (2 * d.corrupted.len() + d.lost.len() + 1) as u64,
                "{name}, {leg}: at most two bad blocks per changed byte (one turned into a delimiter \
                 splits its frame), one per lost run and a cut at the end: {stats:?}"
            );
            // The host's decoder reports the same counts.
            let host = decode_recording(&d.bytes);
            assert_eq!(host.stats, stats);
            let pulses = got.iter().filter(|f| matches!(f, Frame::Pulse(_))).count();
            assert_eq!(host.pulses.len(), pulses);
            bad_seen += stats.bad_frames();
            if i == 0 {
                eprintln!(
                    "{name}, {leg}: {} bytes changed, {} runs ({} bytes) lost; {} of {} frames intact, \
                     {} decoded; bad {} (crc {}, cobs {}, length {}, type {}, truncated {})",
                    d.corrupted.len(),
                    d.lost.len(),
                    d.lost_bytes(),
                    want.len(),
                    sent.len(),
                    got.len(),
                    stats.bad_frames(),
                    stats.bad_crc,
                    stats.bad_cobs,
                    stats.bad_length,
                    stats.bad_type,
                    stats.truncated
                );
            }
        }
    }
    // A CRC-8 misses 1 in 256 of the damage it cannot always see (a changed COBS code byte
    // moves zeros about); over these thousands of bad blocks a few chance frames are possible.
    eprintln!(
        "{bad_seen} bad blocks; {chance_frames} damaged blocks decoded as frames by chance, \
         {rebuilt} sent frames rebuilt from pieces"
    );
    assert!(
        chance_frames * 100 <= bad_seen,
        "{chance_frames} chance frames in {bad_seen}"
    );
}

/// One calibration through a lossy link, as the figures below report it.
struct Outcome {
    worst: f64,
    moved: f64,
    kept: f64,
    bad_frames: u64,
}

fn outcome(ex: &Experiment, clean: &Calibration, decoded: &[Decoded], name: &str) -> (Outcome, Calibration) {
    let cal = calibrate(ex, decoded).unwrap_or_else(|e| panic!("{name}: {e:#}"));
    let o = Outcome {
        worst: worst_distance_error(&cal.frame, &ex.truth),
        moved: largest_move(&cal.frame, &clean.frame),
        kept: cal.runs.iter().map(|r| r.kept).fold(1.0, f64::min),
        bad_frames: cal.runs.iter().map(|r| r.bad_frames).sum(),
    };
    eprintln!(
        "{name:<24} worst sensor-to-leg error {:.4} mm, largest move from the clean calibration {:.4} mm, \
         bad frames {}, dropped {}, kept ≥ {:.1} %, bundle adjustment {}",
        o.worst * 1e3,
        o.moved * 1e3,
        o.bad_frames,
        cal.runs.iter().map(|r| r.dropped as u64).sum::<u64>(),
        o.kept * 100.0,
        if cal.refinement.refined {
            "applied"
        } else {
            "not applied"
        }
    );
    (o, cal)
}

// Each case prints its figures (`-- --nocapture`). The calibration's own error is the
// hand-measured leg distances' scale, which no loss changes; what the loss moves is bounded
// per case below.
#[test]
fn calibration_through_a_lossy_link_degrades_gracefully() {
    let ex = paper();
    let clean_decoded: Vec<Decoded> = ex.recordings.iter().map(|(_, b)| decode_recording(b)).collect();
    let clean = calibrate(ex, &clean_decoded).unwrap();
    let (base, _) = outcome(ex, &clean, &clean_decoded, "clean");
    assert!(base.worst < 0.3e-3, "clean: {:.4} mm", base.worst * 1e3);
    assert_eq!(base.bad_frames, 0);
    assert!(
        base.kept > 0.999,
        "a clean link keeps every sample: {}",
        base.kept
    );
    for (name, f, kept_at_least, bound) in [
        ("corruption 1e-4", faults(1e-4, 0.0), 0.99, 0.01e-3),
        ("corruption 1e-3", faults(1e-3, 0.0), 0.95, 0.02e-3),
        ("runs, 1 % of bytes", faults(0.0, 0.01), 0.95, 0.02e-3),
        ("1e-3 and runs of 1 %", faults(1e-3, 0.01), 0.93, 0.03e-3),
        // Every OOTX frame of every run lost: the factory calibration cannot be undone, the
        // image residual it leaves (the corrected model of shared/spec/lighthouse-v1.md) is more
        // than the bundle adjustment accepts, and the ratio solution is kept — a move of up to
        // ~0.07 mm, still well inside the bar.
        ("1e-2 and runs of 5 %", faults(1e-2, 0.05), 0.6, 0.1e-3),
    ] {
        let decoded = through_link(ex, &f);
        let (o, cal) = outcome(ex, &clean, &decoded, name);
        // The report says how much was lost, per run.
        for r in &cal.runs {
            assert!(r.bad_frames > 0, "{name}: {r:?}");
            assert!(r.kept < 1.0 && r.kept >= kept_at_least, "{name}: kept {}", r.kept);
            assert!(r.kept_worst <= r.kept && r.possible_samples > 0);
        }
        let json = cal.to_json();
        let run0 = &json["runs"][0];
        for k in [
            "bad_frames",
            "frames",
            "dropped",
            "possible_samples",
            "sensor_samples",
            "kept",
            "kept_worst",
        ] {
            assert!(!run0[k].is_null(), "{name}: report.json runs[0].{k} missing");
        }
        assert_eq!(run0["sensor_samples"].as_object().unwrap().len(), 4);
        let table = cal.sensors_table();
        assert!(table.contains("kept") && table.contains("bad frames"), "{table}");
        // Accuracy: what the loss moved is small against the clean calibration's own error,
        // and the bar holds.
        assert!(o.moved < bound, "{name}: moved {:.4} mm", o.moved * 1e3);
        assert!(o.worst < base.worst + bound, "{name}: {:.4} mm", o.worst * 1e3);
        assert!(o.worst < 0.3e-3);
    }
}

fn status_dropped(bytes: &[u8]) -> Vec<u32> {
    decode_all(bytes)
        .0
        .iter()
        .filter_map(|f| match f {
            Frame::Status(s) => Some(s.dropped),
            _ => None,
        })
        .collect()
}

// Measured here: at 76,800 baud the link needs 138 % of its capacity, the 16-deep FIFO drops
// 28 % of the pulses (dropped grows in every STATUS interval), every run keeps ≥ 43 % of its
// sensor samples and the error is 0.070 mm (as clean); at 57,600 baud (185 %) 46 % of the
// pulses are lost and the error is 0.090 mm (16-deep FIFO) and 0.088 mm (256-deep).
#[test]
fn a_growing_dropped_counter_is_reported_and_survived() {
    let clean = paper();
    let clean_cal = calibrate(
        clean,
        &clean
            .recordings
            .iter()
            .map(|(_, b)| decode_recording(b))
            .collect::<Vec<_>>(),
    )
    .unwrap();
    for (baud, log2, bound) in [(76_800, 4, 0.1e-3), (57_600, 4, 0.15e-3), (57_600, 8, 0.15e-3)] {
        let ex = paper_with(baud, log2, None);
        let name = format!("{baud} baud, FIFO {}", 1 << log2);
        let decoded: Vec<Decoded> = ex.recordings.iter().map(|(_, b)| decode_recording(b)).collect();
        for (((leg, bytes), d), run) in ex.recordings.iter().zip(&decoded).zip(&ex.runs) {
            let drops = status_dropped(bytes);
            assert!(drops.len() > 250, "{name}, {leg}: {} STATUS frames", drops.len());
            // Over capacity the queue is full from the first turn on: the counter grows
            // between every two STATUS frames, and never goes back.
            let grew = drops.windows(2).filter(|w| w[1] > w[0]).count();
            assert!(drops.windows(2).all(|w| w[1] >= w[0]));
            assert!(
                grew + 5 >= drops.len(),
                "{name}, {leg}: grew in {grew} of {} intervals",
                drops.len() - 1
            );
            assert_eq!(d.dropped, *drops.last().unwrap());
            // Nothing lost that is not counted: decoded + dropped = what the sensors saw, up to
            // the pulses still queued when the recording ends and those dropped after the last
            // STATUS frame (at most about one STATUS interval's worth).
            let accounted = d.pulses.len() + d.dropped as usize;
            let per_interval = d.dropped as usize / (drops.len() - 1);
            assert!(
                accounted <= run.pulses.len()
                    && accounted + (1 << log2) + 4 + 2 * per_interval >= run.pulses.len(),
                "{name}, {leg}: {} decoded + {} dropped of {}",
                d.pulses.len(),
                d.dropped,
                run.pulses.len()
            );
            assert_eq!(
                d.stats.bad_frames(),
                d.stats.truncated,
                "{name}: no frame damaged"
            );
        }
        let (o, cal) = outcome(&ex, &clean_cal, &decoded, &name);
        for r in &cal.runs {
            assert!(r.dropped > 1000, "{name}: the report shows the drops: {r:?}");
            assert!(r.kept < 0.7, "{name}: kept {}", r.kept);
            assert!(r.fcal_applied, "{name}: {r:?}");
        }
        assert!(o.worst < bound, "{name}: {:.4} mm", o.worst * 1e3);
    }
}

// 4 sensors × 240 pulses/s × 11 bytes is 10.6 kB/s, 92 % of what 115,200 baud carries: the
// 16-deep FIFO absorbs each flash's 4 pulses and never overflows.
#[test]
fn four_sensors_at_115200_baud_drop_nothing() {
    let ex = paper_with(115_200, 4, Some(5.0));
    for (leg, bytes) in &ex.recordings {
        let drops = status_dropped(bytes);
        assert!(drops.len() >= 29, "{leg}: {} STATUS frames", drops.len());
        assert_eq!(drops.last(), Some(&0), "{leg}");
    }
}

fn cli(args: &[&str]) -> anyhow::Result<i32> {
    use clap::Parser;
    let mut full = vec!["lighthouse"];
    full.extend_from_slice(args);
    lighthouse::cli::run(lighthouse::cli::Cli::try_parse_from(full)?)
}

fn calibrate_cli(dir: &std::path::Path, legs: &[String]) -> anyhow::Result<i32> {
    let frame = dir.join("frame.toml").display().to_string();
    let out = dir.join("calibrated").display().to_string();
    let sw: Vec<String> = legs
        .iter()
        .map(|l| format!("{l}={}", dir.join(format!("swivel-{l}.lhs")).display()))
        .collect();
    let mut args = vec!["calibrate", "--frame", &frame, "--out", &out, "--no-plots"];
    for s in &sw {
        args.extend(["--swivel", s.as_str()]);
    }
    cli(&args)
}

#[test]
fn every_frame_corrupt_is_a_clear_error() {
    let ex = paper_with(1_000_000, 8, Some(4.0));
    let dir = tempfile::tempdir().unwrap();
    ex.write(dir.path()).unwrap();
    let legs: Vec<String> = ex.recordings.iter().map(|(l, _)| l.clone()).collect();
    for (leg, clean) in &ex.recordings {
        // One byte of every frame changed (never into a delimiter): every CRC or COBS fails.
        let mut bytes = clean.clone();
        let mut start = 0;
        for i in 0..bytes.len() {
            if bytes[i] == DELIMITER {
                let j = (start + i) / 2;
                bytes[j] = if bytes[j] == 0x5A { 0xA5 } else { 0x5A };
                start = i + 1;
            }
        }
        let (frames, stats): (Vec<Frame>, DecodeStats) = decode_all(&bytes);
        assert!(frames.is_empty(), "{leg}: {} frames survived", frames.len());
        assert_eq!(stats.bad_frames(), blocks(clean));
        std::fs::write(dir.path().join(format!("swivel-{leg}.lhs")), &bytes).unwrap();
    }
    let msg = format!("{:#}", calibrate_cli(dir.path(), &legs).unwrap_err());
    eprintln!("{msg}");
    assert_eq!(msg.lines().count(), 1, "{msg}");
    assert!(
        msg.starts_with("no recording has a usable sample (l1: 0 intact frames, "),
        "{msg}"
    );
    assert!(
        msg.contains(&format!(
            "l4: 0 intact frames, {} bad",
            blocks(&ex.recordings[3].1)
        )),
        "{msg}"
    );
    assert!(!dir.path().join("calibrated/report.json").exists());

    // The same through the link model: every byte changed.
    let d = damage(
        &ex.recordings[0].1,
        &LinkFaults {
            corrupt: 1.0,
            ..LinkFaults::default()
        },
    )
    .unwrap();
    let decoded = decode_recording(&d.bytes);
    assert!(decoded.hits.is_empty() && decoded.stats.bad_frames() > 0);
}

#[test]
fn simulate_cli_makes_a_lossy_link_and_says_what_it_did() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let code = cli(&[
        "simulate",
        "--scene",
        "paper",
        "--duration",
        "3",
        "--out",
        out,
        "--corrupt",
        "1e-3",
        "--drop-runs",
        "0.01",
    ])
    .unwrap();
    assert_eq!(code, 0);
    let link: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("link.json")).unwrap()).unwrap();
    let runs = link["recordings"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for r in runs {
        let file = r["file"].as_str().unwrap();
        let bytes = std::fs::read(dir.path().join(file)).unwrap();
        assert_eq!(bytes.len() as u64, r["received"].as_u64().unwrap());
        assert_eq!(
            r["sent"].as_u64().unwrap(),
            r["received"].as_u64().unwrap() + r["lost_bytes"].as_u64().unwrap()
        );
        assert!(r["corrupted_bytes"].as_u64().unwrap() > 0);
        let d = decode_recording(&bytes);
        assert!(d.stats.bad_frames() > 0);
        assert!(d.stats.frames >= r["intact_frames"].as_u64().unwrap(), "{r}");
    }
    for bad in [["--corrupt", "2"], ["--drop-runs", "1"], ["--corrupt", "NaN"]] {
        let mut args = vec!["simulate", "--scene", "paper", "--duration", "1", "--out", out];
        args.extend(bad);
        let msg = format!("{:#}", cli(&args).unwrap_err());
        assert!(msg.contains("must be in"), "{bad:?}: {msg}");
    }
}

//! `lighthouse demo [--out DIR]`: the main job on an embedded default, with no hardware and no
//! input files — simulate the seed paper's swivel experiment, then legs → calibrate → validate
//! (design against measured positions, and against the simulator's true positions) → κ map.

use crate::calibrate::{self, calibrate_stations, Stage};
use crate::io::{atomic, frame_file};
use crate::kappa_map::{self, Config};
use crate::validate::{self, validate_stations};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use lighthouse_decode::{decode_recording, Decoded, StationSamples};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_sim::{recording_name, simulate, Scene, SimOptions, Truth};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

/// The κ set-up of the seed paper's Fig. 4 (graph A), shipped with the binary.
const FIG4: &str = include_str!("../../kappa/fig4.toml");

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory for the experiment, reports and plots.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Random seed of the simulated experiment (default: the paper scene's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Turns per leg (default: the paper's 10).
    #[arg(long)]
    pub turns: Option<u32>,
}

pub fn run(args: Args) -> Result<i32> {
    if args.turns == Some(0) {
        anyhow::bail!("--turns must be at least 1");
    }
    let start = Instant::now();
    let tty = std::io::stderr().is_terminal();
    let out = &args.out;
    atomic::create_dir(out)?;

    // 1. The experiment.
    let scene = Scene::paper();
    let opts = SimOptions {
        seed: args.seed,
        turns: args.turns,
        duration: None,
        gateware: false,
        progress: tty,
    };
    let ex = simulate(&scene, &opts)?;
    let exp_dir = out.join("experiment");
    // The error names the path itself.
    ex.write(&exp_dir).context("cannot write the experiment")?;
    println!(
        "Simulated the seed paper's swivel experiment (scene \"{}\", seed {}): {} legs, {} sensors, \
         base station {} — files in {}",
        ex.truth.scene,
        ex.truth.seed,
        ex.recordings.len(),
        ex.frame.sensors.len(),
        ex.truth.base_station_id,
        exp_dir.display()
    );

    // 2. Decoding.
    let bar = if tty {
        ProgressBar::new(ex.recordings.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} {msg}")?.progress_chars("=> "),
    );
    bar.set_prefix("decode");
    let mut decoded: Vec<(String, Decoded, String)> = Vec::new();
    for (leg, bytes) in &ex.recordings {
        bar.set_message(recording_name(leg));
        decoded.push((leg.clone(), decode_recording(bytes), recording_name(leg)));
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!("\nRecordings");
    for (leg, d, file) in &decoded {
        println!(
            "  {file:<16} {:>7.1} s  {:>8} pulses  {:>6} samples  {} bad frames  {} dropped  window {:.6} ms  id {}",
            d.duration,
            d.stats.pulses,
            lighthouse_decode::samples(&d.hits, lighthouse_decode::Pairing::InterpolateTheta).len(),
            d.stats.bad_frames(),
            d.dropped,
            d.window_period * 1e3,
            d.info().map_or("none".to_string(), |i| i.id.to_string())
        );
        let _ = leg;
    }
    let runs: Vec<(&str, &Decoded, Option<&str>)> = decoded
        .iter()
        .map(|(l, d, f)| (l.as_str(), d, Some(f.as_str())))
        .collect();

    // 3. Legs and sensors, from each run's samples (made once, for the validations too).
    let copts = calibrate::Options::default();
    let session: Vec<(&str, &Decoded)> = decoded.iter().map(|(l, d, _)| (l.as_str(), d)).collect();
    let stations = calibrate::station_samples(&session, &copts.samples);
    let cal = calibrate_stations(&ex.frame, &runs, &stations, &copts, &mut |_: Stage| {})?;
    let cal_dir = out.join("calibrated");
    atomic::create_dir(&cal_dir)?;
    frame_file::write(
        &cal_dir.join("frame.toml"),
        &cal.frame,
        "Calibrated by `lighthouse demo` from the simulated paper experiment.\nposition: measured; design: the original value.",
    )?;
    atomic::write_json(&cal_dir.join("report.json"), &cal.to_json())?;
    let mut plots = crate::plot::calibration::write_all(&cal, &cal_dir)?;
    println!("\n{}\n{}", cal.legs_table(), cal.sensors_table());
    println!("{}", accuracy_table(&cal.frame, &ex.truth));

    // 4. Validation: measured vs design positions, and the true positions as the floor.
    let runs2: Vec<(&str, &StationSamples)> = session.iter().map(|(l, _)| *l).zip(&stations).collect();
    let vopts = validate::Options {
        samples: copts.samples,
        ..validate::Options::default()
    };
    let val = validate_stations(&cal.frame, &runs2, &vopts)?;
    let truth_frame = true_frame(&ex.frame, &ex.truth);
    let val_true = validate_stations(&truth_frame, &runs2, &vopts)?;
    atomic::write_json(&out.join("validation.json"), &val.to_json())?;
    atomic::write_json(&out.join("validation-true-positions.json"), &val_true.to_json())?;
    crate::plot::validation::write(&out.join("deviation.svg"), &val)?;
    plots.push("../deviation.svg".into());
    println!("{}", val.table());
    println!("Swivel-point σ with the simulator's true sensor positions (the floor set by the angle noise):");
    for (m, t) in val.legs.iter().zip(&val_true.legs) {
        println!(
            "  {:<4} σ true {:.3} mm   σ measured {:.3} mm ({:.2}×)   σ design {:.3} mm ({:.2}×)",
            t.name,
            t.measured.sigma * 1e3,
            m.measured.sigma * 1e3,
            m.measured.sigma / t.measured.sigma,
            m.design.sigma * 1e3,
            m.design.sigma / t.measured.sigma
        );
    }

    // 5. κ over the paper's Fig. 4 floor.
    let config = Config::parse(FIG4, "fig4.toml")?;
    let map = kappa_map::compute(&config);
    atomic::write_json(&out.join("kappa.json"), &map)?;
    crate::plot::kappa::write(&out.join("kappa.svg"), &config, &map)?;
    if let Some((lo, hi)) = map.range() {
        println!("\nκ over the Fig. 4 floor (2 m × 2 m, 1 m below the lighthouse): {lo:.3} … {hi:.3}");
    }

    println!(
        "\nWrote {}/{{experiment/, calibrated/{{frame.toml, report.json, {}}}, validation.json, \
         validation-true-positions.json, deviation.svg, kappa.json, kappa.svg}} in {:.1} s",
        out.display(),
        plots
            .iter()
            .filter(|p| !p.starts_with(".."))
            .cloned()
            .collect::<Vec<_>>()
            .join(", "),
        start.elapsed().as_secs_f64()
    );
    Ok(0)
}

/// The frame with the simulator's true positions (design kept), for the validation floor.
fn true_frame(frame: &FrameSpec, truth: &Truth) -> FrameSpec {
    let mut f = frame.clone();
    for s in &mut f.sensors {
        if let Some(t) = truth.sensors.iter().find(|t| t.channel == s.channel) {
            s.design = Some(s.design.unwrap_or(s.position));
            s.position = t.position;
        }
    }
    for l in &mut f.legs {
        if let Some(t) = truth.legs.iter().find(|t| t.name == l.name) {
            l.design = Some(l.design.unwrap_or(l.position));
            l.position = t.position;
        }
    }
    f
}

/// Errors of the calibrated and the design positions against the simulator's truth.
fn accuracy_table(cal: &FrameSpec, truth: &Truth) -> String {
    let mut s =
        String::from("Against the simulator's truth (sensor-to-leg distances, worst per sensor, mm)\n");
    for sensor in &cal.sensors {
        let Some(ts) = truth.sensors.iter().find(|t| t.channel == sensor.channel) else {
            continue;
        };
        let (mut worst_cal, mut worst_design) = (0.0f64, 0.0f64);
        for leg in &cal.legs {
            let Some(tl) = truth.legs.iter().find(|t| t.name == leg.name) else {
                continue;
            };
            let true_d = ts.position.distance(&tl.position);
            worst_cal = worst_cal.max((sensor.position.distance(&leg.position) - true_d).abs());
            let design = sensor.design.unwrap_or(sensor.position);
            let leg_design = leg.design.unwrap_or(leg.position);
            worst_design = worst_design.max((design.distance(&leg_design) - true_d).abs());
        }
        s.push_str(&format!(
            "  channel {:>2} {:<6} calibrated {:.3}   design {:.3}\n",
            sensor.channel,
            sensor.name.as_deref().unwrap_or(""),
            worst_cal * 1e3,
            worst_design * 1e3
        ));
    }
    s
}

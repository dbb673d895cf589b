//! `lighthouse calibrate --frame F --swivel LEG=FILE … --out DIR`: measure the sensor positions
//! (the seed paper, sections 5–6) and write the calibrated frame, a report and the figures.

use super::sample_args::SampleArgs;
use crate::calibrate::{self, calibrate_recordings, Options, Stage};
use crate::io::{atomic, frame_file, swivel_args};
use crate::validate;
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Frame file (TOML).
    #[arg(long)]
    pub frame: PathBuf,
    /// Swivel recording per leg, as LEG=FILE.lhs (repeat for each leg).
    #[arg(long, value_name = "LEG=FILE")]
    pub swivel: Vec<String>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub samples: SampleArgs,
    /// Outlier threshold, in robust standard deviations of the ellipse residuals.
    #[arg(long, default_value_t = 5.0)]
    pub sigmas: f64,
    /// Solve the legs from the distances first, then each sensor (the seed paper's order),
    /// instead of adjusting legs and sensors together.
    #[arg(long)]
    pub sequential: bool,
    /// Uncertainty of a hand-measured leg distance, mm (weights the joint adjustment).
    #[arg(long, default_value_t = 0.2)]
    pub distance_sigma: f64,
    /// Uncertainty of a sensor's radius residual, mm (weights the joint adjustment).
    #[arg(long, default_value_t = 0.02)]
    pub radius_sigma: f64,
    /// Keep the ratio solution: skip the bundle adjustment of all swivel image points.
    // The old spelling stays, hidden, for scripts.
    #[arg(long, alias = "no-refine")]
    pub no_bundle: bool,
    /// Samples per run the bundle adjustment uses at most (evenly spaced).
    #[arg(long, default_value_t = 300, alias = "refine-samples")]
    pub bundle_samples: usize,
    /// Measure a tilt of the frame on the table and keep the frame file's common slope of the
    /// sensor heights (for a frame file in the plate's coordinates whose heights are exact but
    /// whose legs may differ in length). The images cannot tell the two apart; by default frame
    /// B is the leg tips' frame and the slope goes to the sensor heights, as in the paper.
    #[arg(long)]
    pub tilted: bool,
    /// Do not draw the SVG figures.
    #[arg(long)]
    pub no_plots: bool,
    /// Also validate the calibrated frame on the same recordings, decoded once: what
    /// `lighthouse validate --frame DIR/frame.toml --json DIR/validation.json --plots DIR` with
    /// the same sample options, --max-rms and --no-triplets gives, written into DIR with the
    /// rest (validation.json, and validation.svg unless --no-plots).
    #[arg(long)]
    pub validate: bool,
    /// With --validate: drop samples whose all-sensor pose leaves an RMS image residual above
    /// this (tan units), as `validate --max-rms`.
    #[arg(long, requires = "validate", default_value_t = 0.01)]
    pub max_rms: f64,
    /// With --validate: skip the triplet trimmed mean, as `validate --no-triplets`.
    #[arg(long, requires = "validate")]
    pub no_triplets: bool,
}

pub fn run(args: Args) -> Result<i32> {
    let frame = frame_file::read(&args.frame)?;
    let parsed = swivel_args::parse(&args.swivel, &frame)?;
    if parsed.len() < 3 {
        let legs: Vec<&str> = parsed.iter().map(|a| a.leg.as_str()).collect();
        let missing: Vec<&str> = frame
            .legs
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !legs.contains(n))
            .collect();
        anyhow::bail!(
            "calibration needs the swivel runs of at least 3 legs; --swivel gives {} ({}); no recording for leg(s) {}",
            parsed.len(),
            legs.join(", "),
            missing.join(", ")
        );
    }
    for (name, v) in [
        ("--max-rms", args.max_rms),
        ("--sigmas", args.sigmas),
        ("--distance-sigma", args.distance_sigma),
        ("--radius-sigma", args.radius_sigma),
    ] {
        if !(v.is_finite() && v > 0.0) {
            anyhow::bail!("{name} must be a positive number, not {v}");
        }
    }

    // One step per recording decoded, then the legs, every leg's ellipses, the sensors, the
    // validation if asked for, writing.
    let bar = ProgressBar::new(parsed.len() as u64 + 4 + args.validate as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} {msg}")?.progress_chars("=> "),
    );
    bar.set_prefix("calibrate");
    let mut recs = Vec::with_capacity(parsed.len());
    let loaded = (|| {
        bar.set_message(format!("decoding {} recordings", parsed.len()));
        // One recording per core; the first error in argument order, as one by one.
        for rec in lighthouse_geometry::parallel::in_parallel(&parsed, swivel_args::load_one) {
            recs.push(rec?);
            bar.inc(1);
        }
        // When nothing at all is usable (a link that corrupted everything), the calibration's
        // own message counts what every run lost; otherwise name the run that holds nothing.
        if recs.iter().any(|r| swivel_args::unusable(r).is_none()) {
            swivel_args::check_usable(&recs)?;
            swivel_args::check_seen(&frame, &recs)?;
        }
        args.samples.options(&recs)
    })();
    let samples = match loaded {
        Ok(samples) => samples,
        Err(e) => {
            // The error line must not land behind a half-drawn bar.
            bar.finish_and_clear();
            return Err(e.into());
        }
    };
    let mut opts = Options {
        samples,
        joint: !args.sequential,
        sigma_distance: args.distance_sigma * 1e-3,
        sigma_radius: args.radius_sigma * 1e-3,
        bundle: !args.no_bundle,
        bundle_samples: args.bundle_samples,
        bundle_frame_tilt: args.tilted,
        ..Options::default()
    };
    opts.robust.sigmas = args.sigmas;
    // Each recording is sampled once, for the calibration and for its validation.
    let session: Vec<(&str, &lighthouse_decode::Decoded)> =
        recs.iter().map(|r| (r.leg.as_str(), &r.decoded)).collect();
    bar.set_message("samples of every run");
    let stations = calibrate::station_samples(&session, &opts.samples);
    let runs: Vec<(&str, &lighthouse_decode::StationSamples)> =
        recs.iter().map(|r| r.leg.as_str()).zip(&stations).collect();
    let mut vopts = validate::Options {
        samples: opts.samples,
        ..validate::Options::default()
    };
    vopts.path.max_rms = args.max_rms;
    vopts.path.triplets = !args.no_triplets;
    // The validation's design half needs only the frame file's design positions, which the
    // calibration keeps: it runs on a thread of its own beside the calibration, whose stages
    // leave a core idle part of the time.
    let (cal, design) = std::thread::scope(|scope| {
        let design = args
            .validate
            .then(|| scope.spawn(|| validate::design_paths(&frame, &runs, &vopts)));
        let cal = calibrate_recordings(&frame, &recs, &stations, &opts, &mut |st| {
            match st {
                Stage::Legs => bar.set_message("leg positions"),
                Stage::Fits => bar.set_message("ellipses of every leg"),
                Stage::Sensors => bar.set_message("sensor positions"),
            }
            bar.inc(1);
        });
        let design = design.map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
        (cal, design.unwrap_or_default())
    });
    let cal = match cal {
        Ok(c) => c,
        Err(e) => {
            bar.finish_and_clear();
            return Err(e);
        }
    };
    let header = format!(
        "Calibrated by `lighthouse calibrate` from {}.\nposition: measured; design: the original value.",
        args.frame.display()
    );
    let frame_text = frame_file::to_toml(&cal.frame, &header)?;
    // The calibration's files (its figures drawn first) are written and synced to their
    // temporary names on a thread of their own while the validation runs: neither needs the
    // other. The directory is created only now, after a calibration that worked: a failed one
    // leaves neither an output directory nor a lone frame.toml.
    let stage_calibration = || -> Result<(atomic::Staged, Vec<String>)> {
        let mut files = vec![
            ("frame.toml".to_string(), frame_text.clone()),
            ("report.json".to_string(), format!("{:#}\n", cal.to_json())),
        ];
        if !args.no_plots {
            files.extend(crate::plot::calibration::render_all(&cal)?);
        }
        atomic::create_dir(&args.out)?;
        let mut staged = atomic::Staged::default();
        stage(&mut staged, &args.out, &files)?;
        Ok((staged, files.into_iter().map(|(n, _)| n).collect()))
    };
    let (staged, validation) = std::thread::scope(|scope| -> Result<_> {
        let staging = scope.spawn(stage_calibration);
        let validation = if args.validate {
            bar.set_message("validation");
            // The frame as written, read back: the figures are the ones `validate` gives from
            // the file, to the last bit.
            let written = frame_file::parse(&frame_text, "frame.toml")?;
            // A validation that fails does not cost the calibration: it is written all the
            // same, and the error comes after it.
            let v = validate::validate_stations_with(&written, &runs, &vopts, design);
            bar.inc(1);
            Some(v)
        } else {
            None
        };
        let staged = staging.join().unwrap_or_else(|e| std::panic::resume_unwind(e))?;
        Ok((staged, validation))
    })?;
    bar.set_message("writing");
    let (mut staged, mut written) = staged;
    if let Some(Ok(v)) = &validation {
        let mut files = vec![("validation.json".to_string(), format!("{:#}\n", v.to_json()))];
        if !args.no_plots {
            files.push((
                "validation.svg".to_string(),
                crate::plot::validation::deviation_svg(v)?,
            ));
        }
        stage(&mut staged, &args.out, &files)?;
        written.extend(files.into_iter().map(|(n, _)| n));
    }
    // Every file appears at once, or none does.
    staged.commit()?;
    bar.inc(1);
    bar.finish_and_clear();

    print!("{}\n{}", cal.legs_table(), cal.sensors_table());
    let r = &cal.bundle;
    if r.refined {
        println!(
            "Bundle adjustment: {} samples, {} image points; RMS image residual {:.2e} → {:.2e} rad; largest move {:.3} mm.",
            r.samples,
            r.observations,
            r.rms_before,
            r.rms_after,
            r.max_shift * 1e3
        );
    } else if let Some(why) = &r.reason {
        println!("Bundle adjustment not applied: {why}.");
    }
    let lost: u64 = cal.runs.iter().map(|r| r.bad_frames + r.dropped as u64).sum();
    if lost > 0 {
        println!("Data lost: {lost} bad frames and dropped pulses in total (see the runs table).");
    }
    if let Some(Ok(v)) = &validation {
        print!("\n{}", v.table());
    }
    println!("Wrote {} in {}", written.join(", "), args.out.display());
    match validation {
        Some(Err(e)) => Err(e.context("the calibration is written, but its validation failed")),
        _ => Ok(0),
    }
}

/// Stages `files` (name, contents) in directory `out`.
fn stage(staged: &mut atomic::Staged, out: &std::path::Path, files: &[(String, String)]) -> Result<()> {
    let paths: Vec<(PathBuf, &[u8])> = files
        .iter()
        .map(|(n, text)| (out.join(n), text.as_bytes()))
        .collect();
    staged.stage(&paths)
}

//! `lighthouse validate`: the swivel point's reconstructed path and its spread (the seed paper,
//! section 7, Table 3 and Fig. 10).

use super::sample_args::SampleArgs;
use crate::io::{frame_file, swivel_args};
use crate::validate::{self, Options};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Frame file (TOML).
    #[arg(long)]
    pub frame: std::path::PathBuf,
    /// Swivel recording per leg, as LEG=FILE.lhs (repeat for each leg).
    #[arg(long, value_name = "LEG=FILE")]
    pub swivel: Vec<String>,
    /// Write the result as JSON.
    #[arg(long)]
    pub json: Option<std::path::PathBuf>,
    /// Write the deviation plot (Fig. 10) as SVG.
    #[arg(long, value_name = "OUT.svg")]
    pub plot: Option<std::path::PathBuf>,
    /// Write the plots into this directory (`validation.svg`).
    #[arg(long, value_name = "DIR")]
    pub plots: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub samples: SampleArgs,
    /// Drop samples whose all-sensor pose leaves an RMS image residual above this (tan units).
    #[arg(long, default_value_t = 0.01)]
    pub max_rms: f64,
    /// Skip the triplet trimmed mean (faster).
    #[arg(long)]
    pub no_triplets: bool,
}

pub fn run(args: Args) -> anyhow::Result<i32> {
    if args.max_rms.is_nan() || args.max_rms <= 0.0 {
        anyhow::bail!("--max-rms must be positive");
    }
    let frame = frame_file::read(&args.frame)?;
    let recs = swivel_args::load(&args.swivel, &frame)?;
    let mut opts = Options {
        samples: args.samples.options(&recs)?,
        ..Options::default()
    };
    opts.path.max_rms = args.max_rms;
    opts.path.triplets = !args.no_triplets;
    let v = validate::validate_recordings(&frame, &recs, &opts)?;
    // Everything is drawn before anything is written, and written as one set: a failure leaves
    // no JSON that looks like a finished validation.
    let mut files: Vec<(std::path::PathBuf, String)> = Vec::new();
    if let Some(p) = &args.json {
        files.push((p.clone(), format!("{:#}\n", v.to_json())));
    }
    if args.plot.is_some() || args.plots.is_some() {
        let svg = crate::plot::validation::deviation_svg(&v)?;
        if let Some(p) = &args.plot {
            files.push((p.clone(), svg.clone()));
        }
        if let Some(dir) = &args.plots {
            files.push((dir.join("validation.svg"), svg));
        }
    }
    print!("{}", v.table());
    if let Some(dir) = &args.plots {
        crate::io::atomic::create_dir(dir)?;
    }
    let staged: Vec<(&std::path::Path, &[u8])> = files
        .iter()
        .map(|(p, text)| (p.as_path(), text.as_bytes()))
        .collect();
    crate::io::atomic::write_set(&staged)?;
    for (p, _) in &files {
        println!("wrote {}", p.display());
    }
    Ok(0)
}

//! `lighthouse kappa`: the relative condition number map (the seed paper, section 4, Fig. 4).

use crate::kappa_map::{self, Config};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Kappa config (TOML): sensors, rotation, and the x/y/z grid of frame B's origin.
    #[arg(long)]
    pub config: std::path::PathBuf,
    /// Write the map as JSON.
    #[arg(long)]
    pub json: Option<std::path::PathBuf>,
    /// Write the map as an SVG plot.
    #[arg(long)]
    pub plot: Option<std::path::PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<i32> {
    let config = Config::read(&args.config)?;
    let map = kappa_map::compute(&config);
    let n = map.points.len();
    match map.range() {
        Some((lo, hi)) => {
            let ks: Vec<f64> = map.points.iter().filter_map(|p| p.kappa).collect();
            let mean = ks.iter().sum::<f64>() / ks.len() as f64;
            println!("kappa over {n} grid points: min {lo:.4}, mean {mean:.4}, max {hi:.4}");
        }
        None => println!("kappa over {n} grid points: undefined everywhere"),
    }
    if map.undefined() > 0 {
        println!(
            "undefined at {} points (a sensor behind the lighthouse, or the pose not determined)",
            map.undefined()
        );
    }
    println!(
        "kappa = |S| |dC/dS| / |C| (stacked sensor positions, spectral norm; see lighthouse_geometry::kappa)"
    );
    // Draw the plot before writing anything, and write both as one set: a plot that cannot be
    // drawn (κ undefined everywhere) or written must not leave the JSON behind as if the
    // command had succeeded.
    let mut files: Vec<(&std::path::PathBuf, String)> = Vec::new();
    if let Some(p) = &args.json {
        files.push((p, format!("{}\n", serde_json::to_string_pretty(&map)?)));
    }
    if let Some(p) = &args.plot {
        files.push((p, crate::plot::kappa::map_svg(&config, &map)?));
    }
    let staged: Vec<(&std::path::PathBuf, &[u8])> = files.iter().map(|(p, t)| (*p, t.as_bytes())).collect();
    crate::io::atomic::write_set(&staged)?;
    for (p, _) in &files {
        println!("wrote {}", p.display());
    }
    Ok(0)
}

//! `lighthouse simulate`: a thin layer over `lighthouse_sim`.

use anyhow::Context;
use lighthouse_sim::{recording_name, simulate, Scene, SimOptions};
use std::io::IsTerminal;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file (TOML), or the name of a shipped scene (paper, wide, six, two-stations).
    #[arg(long)]
    pub scene: std::path::PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Random seed (default: the scene's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Turns per leg (overrides the scene).
    #[arg(long)]
    pub turns: Option<u32>,
    /// Duration of each recording in seconds (overrides turns).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Make the bytes by simulating the gateware itself instead of its software model. Slow
    /// (every clock cycle is stepped: seconds per 50 ms of recording), so use it with --duration.
    #[arg(long)]
    pub gateware: bool,
    /// Also write the true angle of every sweep hit as DIR/swivel-<leg>.hits.csv.
    #[arg(long)]
    pub hits: bool,
}

pub fn run(args: Args) -> anyhow::Result<i32> {
    if args.turns == Some(0) {
        anyhow::bail!("--turns must be at least 1");
    }
    let scene = load_scene(&args.scene)?;
    let opts = SimOptions {
        seed: args.seed,
        turns: args.turns,
        duration: args.duration,
        gateware: args.gateware,
        progress: std::io::stderr().is_terminal(),
    };
    let ex = simulate(&scene, &opts)?;
    // The error names the path itself.
    ex.write(&args.out).context("cannot write the experiment")?;
    if args.hits {
        ex.write_hits(&args.out).context("cannot write the true hits")?;
    }
    let t = &ex.truth;
    println!(
        "scene \"{}\", seed {}, base station id {} (0x{:08X}), bytes from the {}",
        t.scene,
        t.seed,
        t.base_station_id,
        t.base_station_id,
        if args.gateware {
            "rust-hdl gateware simulation"
        } else {
            "gateware software model"
        }
    );
    for r in &t.runs {
        println!(
            "  {:<16} {:>8.1} s  {:>2} turns  {:>7} pulses  {:>9} bytes",
            recording_name(&r.leg),
            r.duration,
            r.turns,
            r.pulses,
            r.bytes
        );
    }
    println!(
        "wrote {}/{{frame.toml, truth.json, swivel-*.lhs}}",
        args.out.display()
    );
    Ok(0)
}

/// A scene file, or a shipped scene by name when no such file exists.
fn load_scene(path: &std::path::Path) -> anyhow::Result<Scene> {
    if !path.exists() {
        if let Some((_, text)) = Scene::shipped().into_iter().find(|(n, _)| path.as_os_str() == *n) {
            return Ok(Scene::from_toml_str(text)?);
        }
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading scene {}", path.display()))?;
    Scene::from_toml_str(&text).with_context(|| format!("scene {}", path.display()))
}

//! `lighthouse simulate`: a thin layer over `lighthouse_sim`.

use anyhow::Context;
use lighthouse_sim::{damage, simulate_with_waves, LinkFaults, Scene, SimOptions};
use std::io::IsTerminal;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file (TOML), or the name of a shipped scene (paper, wide, six, two-stations, wand).
    #[arg(long)]
    pub scene: std::path::PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Random seed (default: the scene's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Turns per leg (overrides the scene; a free scene has none and ignores it).
    #[arg(long)]
    pub turns: Option<u32>,
    /// Duration of each recording in seconds (overrides turns, or a free path's duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Make the bytes by simulating the gateware itself instead of its software model. Slow
    /// (every clock cycle is stepped: seconds per 50 ms of recording), so use it with --duration.
    #[arg(long)]
    pub gateware: bool,
    /// With --gateware: also write the gateware's waveforms as a VCD file for GTKWave (the top
    /// level's ports, each channel's conditioned input and capture, the FIFO level, the framer
    /// state, the UART line; 1 ns units). A scene with several recordings gets one file each,
    /// the recording's name added to FILE's (waves.vcd → waves-swivel-l1.vcd, …). It shows
    /// what the board sent, before --corrupt or --drop-runs.
    #[arg(long, value_name = "FILE")]
    pub vcd: Option<std::path::PathBuf>,
    /// Also write the true angle of every sweep hit as DIR/<recording>.hits.csv (swivel-<leg>.hits.csv,
    /// wand.hits.csv).
    #[arg(long)]
    pub hits: bool,
    /// Pass the recordings through a lossy serial link that changes each byte with this
    /// probability (e.g. 1e-4, 1e-3). What the link did goes to DIR/link.json.
    #[arg(long, value_name = "RATE", default_value_t = 0.0)]
    pub corrupt: f64,
    /// Lose this fraction of the bytes (e.g. 0.01) in runs of 1..=200 bytes, as a USB adapter
    /// that drops buffers would. Deterministic from the seed, like --corrupt.
    #[arg(long, value_name = "RATE", default_value_t = 0.0)]
    pub drop_runs: f64,
}

/// `link.json`: what the lossy link did to each recording.
#[derive(serde::Serialize)]
struct LinkReport {
    corrupt: f64,
    drop_runs: f64,
    run_bytes: [usize; 2],
    recordings: Vec<LinkRun>,
}

#[derive(serde::Serialize)]
struct LinkRun {
    file: String,
    /// Bytes the board sent, and the host received.
    sent: usize,
    received: usize,
    corrupted_bytes: usize,
    lost_runs: usize,
    lost_bytes: usize,
    /// Frames sent, and frames that arrived intact (what a decoder must recover).
    frames: usize,
    intact_frames: usize,
}

/// Applies the link to every recording (one seed per recording, from the experiment's).
fn apply_link(
    ex: &mut lighthouse_sim::Experiment,
    corrupt: f64,
    drop_runs: f64,
) -> anyhow::Result<LinkReport> {
    let base = LinkFaults {
        corrupt,
        drop_fraction: drop_runs,
        ..LinkFaults::default()
    };
    base.validate().context("--corrupt / --drop-runs")?;
    let mut recordings = Vec::with_capacity(ex.recordings.len());
    let files: Vec<String> = ex.runs.iter().map(|r| r.file.clone()).collect();
    for (i, ((_, bytes), file)) in ex.recordings.iter_mut().zip(files).enumerate() {
        let f = LinkFaults {
            seed: ex.truth.seed.wrapping_mul(1000).wrapping_add(i as u64),
            ..base.clone()
        };
        let d = damage(bytes, &f)?;
        recordings.push(LinkRun {
            file,
            sent: bytes.len(),
            received: d.bytes.len(),
            corrupted_bytes: d.corrupted.len(),
            lost_runs: d.lost.len(),
            lost_bytes: d.lost_bytes(),
            frames: bytes.iter().filter(|&&b| b == lighthouse_wire::DELIMITER).count(),
            intact_frames: d.intact_frames(bytes).len(),
        });
        *bytes = d.bytes;
    }
    Ok(LinkReport {
        corrupt,
        drop_runs,
        run_bytes: [*base.run_len.start(), *base.run_len.end()],
        recordings,
    })
}

pub fn run(args: Args) -> anyhow::Result<i32> {
    if args.turns == Some(0) {
        anyhow::bail!("--turns must be at least 1");
    }
    if args.vcd.is_some() && !args.gateware {
        anyhow::bail!("--vcd needs --gateware (the waveforms are the rust-hdl simulation's)");
    }
    let scene = load_scene(&args.scene)?;
    let opts = SimOptions {
        seed: args.seed,
        turns: args.turns,
        duration: args.duration,
        gateware: args.gateware,
        progress: std::io::stderr().is_terminal(),
    };
    let (mut ex, waves) = simulate_with_waves(&scene, &opts, args.vcd.as_deref())?;
    let link = if args.corrupt != 0.0 || args.drop_runs != 0.0 {
        Some(apply_link(&mut ex, args.corrupt, args.drop_runs)?)
    } else {
        None
    };
    // The error names the path itself.
    ex.write(&args.out).context("cannot write the experiment")?;
    if let Some(link) = &link {
        crate::io::atomic::write_json(&args.out.join("link.json"), link)?;
    }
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
    if t.stations.len() > 1 {
        let ids: Vec<String> = t.stations.iter().map(|s| format!("0x{:08X}", s.id)).collect();
        println!("  base stations by slot: {}", ids.join(", "));
    }
    for r in &t.runs {
        let turns = if r.anchor.is_some() {
            format!("{:>2} turns", r.turns)
        } else {
            "free path".to_string()
        };
        println!(
            "  {:<16} {:>8.1} s  {turns}  {:>7} pulses  {:>9} bytes",
            r.file, r.duration, r.pulses, r.bytes
        );
    }
    if let Some(link) = &link {
        for r in &link.recordings {
            println!(
                "  {:<16} through the link: {} bytes changed, {} runs of {} bytes lost; {} of {} frames intact",
                r.file, r.corrupted_bytes, r.lost_runs, r.lost_bytes, r.intact_frames, r.frames
            );
        }
    }
    let mut names = ex.file_names();
    if link.is_some() {
        names.push("link.json".into());
    }
    println!("wrote {}/{{{}}}", args.out.display(), names.join(", "));
    for w in &waves {
        println!("wrote {} (gtkwave {0})", w.display());
    }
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

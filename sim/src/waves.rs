//! Where the gateware's waveforms of a simulated experiment go: one VCD file per run.

use std::path::{Path, PathBuf};

/// The waveform file of the run recorded as `recording` when `runs` runs share the name
/// `base`: `base` itself for a single run, else the recording's name inserted before the
/// extension (`waves.vcd`, `swivel-l1.lhs` → `waves-swivel-l1.vcd`).
pub fn waves_name(base: &Path, recording: &str, runs: usize) -> PathBuf {
    if runs == 1 {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let run = recording.strip_suffix(".lhs").unwrap_or(recording);
    let name = match base.extension() {
        Some(ext) => format!("{stem}-{run}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{run}"),
    };
    base.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::waves_name;
    use std::path::Path;

    #[test]
    fn waves_of_several_runs_are_named_after_their_recordings() {
        let base = Path::new("out/waves.vcd");
        assert_eq!(waves_name(base, "swivel-l1.lhs", 1), base);
        assert_eq!(
            waves_name(base, "swivel-l1.lhs", 4),
            Path::new("out/waves-swivel-l1.vcd")
        );
        assert_eq!(waves_name(Path::new("w"), "wand.lhs", 2), Path::new("w-wand"));
    }
}

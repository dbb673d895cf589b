//! Writing output files so that a reader never sees a half-written one: write to a temporary
//! name in the same directory, then rename over the target.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `contents` to `path` atomically (temporary file + rename).
pub fn write(path: &Path, contents: &[u8]) -> Result<()> {
    let tmp = temp_name(path);
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Writes several files so that either all of them appear or none does (as far as a rename can
/// fail): every file is written to its temporary name first, and only when all are on disk are
/// they renamed over their targets. On failure the temporary files are removed.
pub fn write_set<P: AsRef<Path>>(files: &[(P, &[u8])]) -> Result<()> {
    let mut staged: Vec<(PathBuf, &Path)> = Vec::with_capacity(files.len());
    let cleanup = |staged: &[(PathBuf, &Path)]| {
        for (tmp, _) in staged {
            let _ = std::fs::remove_file(tmp);
        }
    };
    for (path, contents) in files {
        let path = path.as_ref();
        let tmp = temp_name(path);
        let result = (|| -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(contents)?;
            f.sync_all()
        })();
        if let Err(e) = result {
            let _ = std::fs::remove_file(&tmp);
            cleanup(&staged);
            return Err(e).with_context(|| format!("cannot write {}", path.display()));
        }
        staged.push((tmp, path));
    }
    for (i, (tmp, path)) in staged.iter().enumerate() {
        if let Err(e) = std::fs::rename(tmp, path) {
            cleanup(&staged[i..]);
            return Err(e).with_context(|| format!("cannot write {}", path.display()));
        }
    }
    Ok(())
}

/// Creates the output directory `path` (and its parents), saying plainly when a file of that
/// name is in the way (the OS says only "File exists").
pub fn create_dir(path: &Path) -> Result<()> {
    if path.exists() && !path.is_dir() {
        anyhow::bail!(
            "cannot create directory {}: a file of that name exists",
            path.display()
        );
    }
    std::fs::create_dir_all(path).with_context(|| format!("cannot create directory {}", path.display()))
}

/// Writes a string atomically.
pub fn write_str(path: &Path, contents: &str) -> Result<()> {
    write(path, contents.as_bytes())
}

/// Writes a value as pretty JSON atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut s = serde_json::to_string_pretty(value).context("cannot serialise JSON")?;
    s.push('\n');
    write_str(path, &s)
}

/// The temporary sibling of `path` used while writing it.
pub fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_is_written_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.json");
        let b = dir.path().join("b.svg");
        write_set(&[(&a, b"{}\n".as_slice()), (&b, b"<svg/>".as_slice())]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"{}\n");
        assert_eq!(std::fs::read(&b).unwrap(), b"<svg/>");

        // The second file cannot be written: the first is not left behind, nor any temporary.
        let c = dir.path().join("c.json");
        let d = dir.path().join("missing").join("d.svg");
        let e = write_set(&[(&c, b"1".as_slice()), (&d, b"2".as_slice())]).unwrap_err();
        assert!(format!("{e:#}").contains("cannot write"), "{e:#}");
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["a.json", "b.svg"]);
    }

    #[test]
    fn a_file_in_the_way_of_a_directory_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("out");
        std::fs::write(&f, b"x").unwrap();
        let e = create_dir(&f).unwrap_err().to_string();
        assert!(e.ends_with("a file of that name exists"), "{e}");
        create_dir(&dir.path().join("new/deeper")).unwrap();
        assert!(dir.path().join("new/deeper").is_dir());
    }
}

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
    let mut set = Staged::default();
    set.stage(files)?;
    set.commit()
}

/// [`write_set`] in two halves: files written to their temporary names and synced, renamed over
/// their targets only by [`Staged::commit`]. A command stages what it has while it computes the
/// rest (the calibration's files while its validation runs), so that the syncs are off its
/// critical path and the set still appears whole or not at all. Dropped without a commit, it
/// removes its temporary files.
#[derive(Debug, Default)]
pub struct Staged {
    /// (temporary name, target) of every file staged, in staging order.
    files: Vec<(PathBuf, PathBuf)>,
}

impl Staged {
    /// Writes and syncs `files` to their temporary names. On failure the one that failed is
    /// removed, and the others go when `self` is dropped.
    pub fn stage<P: AsRef<Path>>(&mut self, files: &[(P, &[u8])]) -> Result<()> {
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
                return Err(e).with_context(|| format!("cannot write {}", path.display()));
            }
            self.files.push((tmp, path.to_path_buf()));
        }
        Ok(())
    }

    /// Renames every staged file over its target, in staging order.
    pub fn commit(mut self) -> Result<()> {
        let files = std::mem::take(&mut self.files);
        for (i, (tmp, path)) in files.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                self.files = files[i..].to_vec();
                return Err(e).with_context(|| format!("cannot write {}", path.display()));
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for (tmp, _) in &self.files {
            let _ = std::fs::remove_file(tmp);
        }
    }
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

    /// Staged files appear only on commit, all of them; a set dropped uncommitted leaves
    /// nothing, not even its temporary files.
    #[test]
    fn staged_files_appear_on_commit_and_vanish_without_one() {
        let dir = tempfile::tempdir().unwrap();
        let names = |d: &Path| {
            let mut v: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        let (a, b) = (dir.path().join("a.toml"), dir.path().join("b.svg"));
        let mut set = Staged::default();
        set.stage(&[(&a, b"x = 1\n".as_slice())]).unwrap();
        set.stage(&[(&b, b"<svg/>".as_slice())]).unwrap();
        assert_eq!(names(dir.path()), [".a.toml.partial", ".b.svg.partial"]);
        set.commit().unwrap();
        assert_eq!(names(dir.path()), ["a.toml", "b.svg"]);
        assert_eq!(std::fs::read(&a).unwrap(), b"x = 1\n");

        let c = dir.path().join("c.json");
        let mut set = Staged::default();
        set.stage(&[(&c, b"{}".as_slice())]).unwrap();
        let missing = dir.path().join("missing").join("d.svg");
        assert!(set.stage(&[(&missing, b"2".as_slice())]).is_err());
        drop(set);
        assert_eq!(names(dir.path()), ["a.toml", "b.svg"]);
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

//! Recordings (`.lhs`, wire-format.md "Recordings") as files, whoever made them: the sidecar
//! `FILE.lhs.json` that says where the bytes came from and how each session ended, and whether
//! a file is a recording of the capture board at all.
//!
//! The sidecar lives here rather than with the serial recorder because it describes the
//! recording, not the port: `record` writes it (`io::serial`), and any other source of `.lhs`
//! files can write one beside its output.
//!
//! Whether a file is a recording is decided after decoding it. Decoding never fails (every byte
//! is either part of an intact frame or counted as bad), so without [`unusable`] an empty file,
//! a file of the wrong kind or one recorded at the wrong baud rate would pass as a recording in
//! which nothing happened.

use anyhow::{Context, Result};
use lighthouse_decode::Decoded;
use serde::{Deserialize, Serialize};
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

/// One recording session as the sidecar describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub port: String,
    pub baud: u32,
    /// When the port was opened, UTC, RFC 3339.
    pub started: String,
    /// Version of the `lighthouse` program that recorded it.
    pub host_version: String,
    /// Byte offset in the file where this session's bytes begin (recordings append).
    pub offset: u64,
    /// Bytes this session wrote.
    pub bytes: u64,
    /// Duration of the session.
    pub seconds: f64,
    /// `recording` while running (or if the recorder died), else how it ended: `time limit`,
    /// `interrupted`, `port closed`, `write failed`.
    pub ended: String,
    /// What the system reported, for `port closed` and `write failed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Good PULSE frames decoded while recording.
    #[serde(default)]
    pub pulses: u64,
    /// Bad frames seen while recording.
    #[serde(default)]
    pub bad_frames: u64,
    /// The gateware's dropped-pulse count in the last STATUS frame.
    #[serde(default)]
    pub dropped: Option<u32>,
}

/// The sidecar `FILE.lhs.json`: the latest session at the top level (so `port`, `baud`,
/// `started`… read as the recording's metadata) and the sessions that appended before it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    #[serde(flatten)]
    pub latest: Session,
    /// Earlier sessions in this file, oldest first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub earlier: Vec<Session>,
}

/// `FILE.lhs` → `FILE.lhs.json`.
pub fn sidecar_path(out: &Path) -> PathBuf {
    let mut name = out.as_os_str().to_owned();
    name.push(".json");
    PathBuf::from(name)
}

/// The sessions already in the file, read from its sidecar. A sidecar next to an empty or new
/// file describes bytes that are gone, so it is replaced; one that cannot be read next to a
/// non-empty file is an error rather than being silently overwritten.
pub fn earlier_sessions(sidecar: &Path, offset: u64) -> Result<Vec<Session>> {
    if offset == 0 {
        return Ok(Vec::new());
    }
    let text = match std::fs::read_to_string(sidecar) {
        Ok(t) => t,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", sidecar.display())),
    };
    let old: Sidecar = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a recording sidecar; move it away to record more into this file",
            sidecar.display()
        )
    })?;
    let mut sessions = old.earlier;
    sessions.push(old.latest);
    Ok(sessions)
}

/// Writes the sidecar at `path` (atomically): `latest` at the top level, `earlier` below it.
pub fn write_sidecar(path: &Path, latest: &Session, earlier: &[Session]) -> Result<()> {
    let sidecar = Sidecar {
        latest: latest.clone(),
        earlier: earlier.to_vec(),
    };
    super::atomic::write_json(path, &sidecar)
}

/// Why `d` is not a recording of the capture board, or `None` when it has intact frames.
pub fn unusable(d: &Decoded) -> Option<String> {
    let s = &d.stats;
    if s.bytes == 0 {
        return Some("the file is empty".to_string());
    }
    if s.frames == 0 {
        return Some(format!(
            "no intact frame in {} bytes ({} bad frames): not a recording of the capture board, or \
             recorded at another baud rate",
            s.bytes,
            s.bad_frames()
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_decode::decode_recording;

    fn session(ended: &str, offset: u64, bytes: u64) -> Session {
        Session {
            port: "/dev/ttyUSB0".into(),
            baud: 1_000_000,
            started: "2026-12-12T17:29:00.000Z".into(),
            host_version: "0.1.0".into(),
            offset,
            bytes,
            seconds: 1.5,
            ended: ended.into(),
            error: None,
            pulses: 10,
            bad_frames: 1,
            dropped: Some(0),
        }
    }

    #[test]
    fn sidecar_sits_beside_the_recording_and_keeps_every_session() {
        assert_eq!(sidecar_path(Path::new("a/b.lhs")), PathBuf::from("a/b.lhs.json"));
        let dir = tempfile::tempdir().unwrap();
        let path = sidecar_path(&dir.path().join("r.lhs"));
        // No sidecar yet, or one next to a new file: no earlier sessions.
        assert!(earlier_sessions(&path, 6).unwrap().is_empty());
        write_sidecar(
            &path,
            &session("interrupted", 6, 5),
            &[session("time limit", 0, 6)],
        )
        .unwrap();
        assert!(earlier_sessions(&path, 0).unwrap().is_empty());
        // The latest session reads at the top level.
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(v["ended"], "interrupted");
        assert_eq!(v["earlier"][0]["ended"], "time limit");
        let all = earlier_sessions(&path, 11).unwrap();
        let ends: Vec<&str> = all.iter().map(|s| s.ended.as_str()).collect();
        assert_eq!(ends, ["time limit", "interrupted"]);
        std::fs::write(&path, b"not json").unwrap();
        let e = earlier_sessions(&path, 11).unwrap_err();
        assert!(format!("{e:#}").contains("not a recording sidecar"), "{e:#}");
    }

    #[test]
    fn empty_and_random_files_are_not_recordings() {
        assert_eq!(
            unusable(&decode_recording(b"")).as_deref(),
            Some("the file is empty")
        );
        // Bytes without a single zero delimiter, and text: no intact frame either way.
        let noise: Vec<u8> = (0..3000u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 7) as u8 | 1)
            .collect();
        let why = unusable(&decode_recording(&noise)).unwrap();
        assert!(why.starts_with("no intact frame in 3000 bytes"), "{why}");
        assert!(unusable(&decode_recording(b"name = \"frame\"\n")).is_some());
        let vector = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/vectors/swivel-paper/swivel-l1.lhs"
        );
        if let Ok(bytes) = std::fs::read(vector) {
            assert_eq!(unusable(&decode_recording(&bytes[..2000])), None);
        }
    }
}

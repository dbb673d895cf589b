//! libsurvive: reading its recordings (`records`), turning each device's raw light into this
//! project's files (`import`), and writing a frame as its device configuration (`export`).
//!
//! A libsurvive recording holds, per device, every raw light pulse it saw (`C` records, 48 MHz
//! device ticks), libsurvive's own decoded angles (`A`), the device's configuration (sensor
//! positions and normals, `CONFIG`), and libsurvive's solved poses of the device and the base
//! stations. The pulses become a `.lhs` in wire format v1 — the bytes a capture board at
//! 48 MHz would have sent for them — so the decoder, the calibration and the tracker read real
//! light exactly as they read the board's.

pub mod export;
pub mod import;
pub mod records;

pub use import::{import, ImportSidecar, ImportSummary, ImportedDevice};
pub use records::{Device, LineCounts, Pose7, RawPulse, Recording, SweepAngle};

use lighthouse_wire::{recording::encode_pulses, Pulse};
use std::io::Read;
use std::path::Path;

/// The tick rate of every LH1 device libsurvive records (the Vive's FPGA timecode clock).
pub const DEVICE_CLOCK_HZ: u32 = 48_000_000;

/// Why a file could not be read as a libsurvive recording.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("cannot read {file}: {cause}")]
    Io { file: String, cause: std::io::Error },
    #[error(
        "{file}: not a gzip file (its name ends in .gz, but it does not start with the gzip magic bytes)"
    )]
    NotGzip { file: String },
    #[error("{file}: the gzip stream is damaged or cut short ({cause}); nothing was imported")]
    BadGzip { file: String, cause: std::io::Error },
    #[error("{file}: not text: a libsurvive recording is text, one record a line")]
    NotText { file: String },
    #[error("{file}: no libsurvive record in {lines} lines: not a libsurvive recording")]
    NoRecords { file: String, lines: u64 },
}

/// Reads a recording, gzip-compressed (`.gz`, or any file starting with the gzip magic) or not.
pub fn read(path: &Path) -> Result<Recording, ImportError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|cause| ImportError::Io {
        file: file.clone(),
        cause,
    })?;
    let gz = bytes.starts_with(&[0x1f, 0x8b]);
    if !gz && path.extension().is_some_and(|e| e == "gz") {
        return Err(ImportError::NotGzip { file });
    }
    let text = if gz {
        let mut out = Vec::with_capacity(bytes.len() * 8);
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_end(&mut out)
            .map_err(|cause| ImportError::BadGzip {
                file: file.clone(),
                cause,
            })?;
        out
    } else {
        bytes
    };
    let text = String::from_utf8(text).map_err(|_| ImportError::NotText { file: file.clone() })?;
    let rec = Recording::parse(&text);
    if rec.counts.records.is_empty() {
        return Err(ImportError::NoRecords {
            file,
            lines: rec.counts.lines,
        });
    }
    Ok(rec)
}

impl Device {
    /// The device's pulses as a recording in wire format v1 at [`DEVICE_CLOCK_HZ`]: STATUS
    /// frames every 2^23 ticks, PULSE frames in order of pulse end, channel = raw channel,
    /// widths saturating at 0xFFFF.
    pub fn lhs_bytes(&self) -> Vec<u8> {
        let pulses: Vec<Pulse> = self
            .pulses
            .iter()
            .map(|p| Pulse {
                channel: p.channel,
                rise: p.rise,
                width: p.length.min(u16::MAX as u32) as u16,
            })
            .collect();
        let channels = self
            .pulses
            .iter()
            .map(|p| p.channel as usize + 1)
            .max()
            .unwrap_or(0);
        encode_pulses(&pulses, DEVICE_CLOCK_HZ, channels.min(255) as u8)
    }

    /// libsurvive's `channelMap`: the raw channel of each model index, from `CONFIG`.
    pub fn channel_map(&self) -> Option<Vec<u8>> {
        let m = self
            .config
            .as_ref()?
            .get("lighthouse_config")?
            .get("channelMap")?;
        m.as_array()?
            .iter()
            .map(|c| c.as_u64().and_then(|c| u8::try_from(c).ok()))
            .collect()
    }
}

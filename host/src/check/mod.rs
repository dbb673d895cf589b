//! `lighthouse check`: a bring-up report on the capture board, its link and the light it sees.
//!
//! The check reads a few seconds of the board's stream, from a serial port ([`port`]: the
//! baud rate searched when the expected one does not decode) or from a recording someone sent
//! in, and reports what a first power-up needs to know: the rate, the STATUS frames and what
//! they say (clock, channel count, wire-format version, lost pulses), each channel's activity
//! (pulses, sync flashes, sweeps, pulses too long for LH1 light), the base stations and their
//! OOTX ids ([`facts`]); then every fault it can see, one line each with the likely cause and
//! the fix ([`faults`]). A fault is a finding, not a failure of the check: the exit code says
//! whether there were any (0 none, 1 some), and 2 is kept for a check that could not run.

pub mod facts;
pub mod faults;
pub mod link;
pub mod port;

pub use facts::Facts;
pub use faults::Fault;
pub use link::{Link, Probe};
pub use port::PortOptions;

use anyhow::{Context, Result};
use link::thousands;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The check's findings (also `check --json`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub link: Link,
    pub facts: Facts,
    pub faults: Vec<Fault>,
}

/// Checks a recording: the whole of it, or its first `seconds` of the board's clock.
pub fn check_file(path: &Path, seconds: Option<f64>) -> Result<Report> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let bytes = match seconds {
        None => bytes,
        Some(s) => {
            let mut c = port::Collector::default();
            for chunk in bytes.chunks(256) {
                if c.span() >= s {
                    break;
                }
                c.push(chunk);
            }
            c.bytes
        }
    };
    Ok(Report::new(
        Link::File {
            path: path.to_path_buf(),
        },
        &bytes,
    ))
}

/// Checks a live port (see [`port::listen`]).
pub fn check_port(opts: &PortOptions, stop: &AtomicBool) -> Result<Report> {
    let (link, bytes) = port::listen(opts, stop)?;
    Ok(Report::new(link, &bytes))
}

impl Report {
    pub fn new(link: Link, bytes: &[u8]) -> Report {
        let facts = Facts::of(bytes);
        let faults = faults::judge(&facts, &link);
        Report { link, facts, faults }
    }

    /// 0: no fault; 1: faults found.
    pub fn exit_code(&self) -> i32 {
        i32::from(!self.faults.is_empty())
    }

    /// The human report.
    pub fn text(&self) -> String {
        let f = &self.facts;
        let mut t = String::new();
        let _ = writeln!(t, "lighthouse check: {}", self.link.describe());
        let wall = match &self.link {
            Link::Port { wall_seconds, .. } => format!(" (listened {wall_seconds:.1} s)"),
            Link::File { .. } => String::new(),
        };
        let _ = writeln!(
            t,
            "stream         {} bytes, {:.2} s of the board's clock{wall}",
            f.bytes, f.seconds
        );
        let b = &f.bad_by_cause;
        let _ = writeln!(
            t,
            "frames         {} intact, {} bad (crc {}, cobs {}, length {}, unknown type {}, truncated {})",
            f.good_frames, f.bad_frames, b.crc, b.cobs, b.length, b.unknown_type, b.truncated
        );
        let every = f
            .status_interval
            .map_or(String::new(), |s| format!(", one every {s:.3} s"));
        let dropped = match (f.dropped_first, f.dropped_last) {
            (Some(a), Some(z)) => format!("; dropped {z} since reset ({} during the check)", z - a.min(z)),
            _ => String::new(),
        };
        let _ = writeln!(t, "STATUS frames  {}{every}{dropped}", f.status_frames);
        match (f.clock_hz, f.sensors, f.version) {
            (Some(c), Some(n), Some(v)) => {
                let _ = writeln!(
                    t,
                    "board          clock {} Hz, {n} channels, wire format version {v}",
                    thousands(c)
                );
            }
            _ => {
                let _ = writeln!(t, "board          unknown (no STATUS frame)");
            }
        }
        if !f.channels.is_empty() {
            let _ = writeln!(t, "channel  pulses  flashes  sweeps  long  first s  last s");
            for c in &f.channels {
                let s = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
                let _ = writeln!(
                    t,
                    "{:>7}  {:>6}  {:>7}  {:>6}  {:>4}  {:>7}  {:>6}",
                    c.channel,
                    c.pulses,
                    c.flashes,
                    c.sweeps,
                    c.long_pulses,
                    s(c.first),
                    s(c.last)
                );
            }
        }
        let stations: Vec<String> = f
            .stations
            .iter()
            .map(|s| {
                let id = match (s.id, s.fw_version) {
                    (Some(id), Some(fw)) => format!("id 0x{id:08X} (firmware {fw})"),
                    _ => format!(
                        "id not yet known ({} OOTX frames in {} flashes)",
                        s.ootx_frames, s.flashes
                    ),
                };
                format!("slot {} {id}, {} flashes", s.slot.index(), s.flashes)
            })
            .collect();
        let count = match stations.len() {
            0 => "none".to_string(),
            1 => "one".to_string(),
            n => format!("{n} (A/B)"),
        };
        let _ = writeln!(
            t,
            "base stations  {count}{}{}",
            if stations.is_empty() { "" } else { ": " },
            stations.join("; ")
        );
        if let Some(v) = &f.self_test {
            let _ = writeln!(t, "{}", v.line());
        }
        if self.faults.is_empty() {
            let _ = writeln!(t, "no faults");
        }
        for fault in &self.faults {
            let _ = writeln!(t, "{}", fault.line());
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_is_checked_whole_or_over_its_first_seconds_of_the_boards_clock() {
        let mut s = lighthouse_sim::Scene::paper();
        s.swivel.legs = Some(vec!["l1".into()]);
        let opts = lighthouse_sim::SimOptions {
            duration: Some(3.0),
            ..Default::default()
        };
        let bytes = lighthouse_sim::simulate(&s, &opts)
            .unwrap()
            .recordings
            .remove(0)
            .1;
        let dir = tempfile::tempdir().unwrap();
        let rec = dir.path().join("r.lhs");
        std::fs::write(&rec, &bytes).unwrap();
        let whole = check_file(&rec, None).unwrap();
        assert_eq!(whole.facts.bytes, bytes.len() as u64);
        assert!(whole.facts.seconds > 2.9, "{}", whole.facts.seconds);
        let part = check_file(&rec, Some(1.0)).unwrap();
        // Cut at the first 256-byte chunk past one second: a few ms over at most.
        assert!(
            (1.0..1.05).contains(&part.facts.seconds),
            "{}",
            part.facts.seconds
        );
        assert!(part.faults.is_empty() && whole.faults.is_empty());
        let err = check_file(&dir.path().join("none.lhs"), None).unwrap_err();
        assert!(format!("{err:#}").starts_with("cannot read "), "{err:#}");
    }
}

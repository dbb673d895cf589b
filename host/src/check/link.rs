//! Where the bytes came from: a recording, or a port and the baud rates tried on it.

use super::faults::Fault;
use serde::Serialize;
use std::path::PathBuf;

/// The board's default rate (wire format, "Transport"; `lighthouse gateware --baud`).
pub const DEFAULT_BAUD: u32 = 1_000_000;

/// The rates tried when the expected one does not decode: the common ones of USB UARTs and
/// of `lighthouse gateware --baud`.
pub const COMMON_BAUDS: [u32; 4] = [115_200, 460_800, 1_000_000, 2_000_000];

/// What one rate gave.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Probe {
    pub baud: u32,
    pub bytes: u64,
    pub good_frames: u64,
    pub bad_frames: u64,
    /// Wall-clock seconds spent listening.
    pub seconds: f64,
}

impl Probe {
    /// Intact frames (valid CRC) per wall-clock second.
    pub fn good_per_second(&self) -> f64 {
        self.good_frames as f64 / self.seconds.max(1e-3)
    }

    /// A rate decodes when intact frames come and outnumber the bad ones: at a wrong rate the
    /// CRC passes by chance only, once in 256 bad frames at best.
    pub fn decodes(&self) -> bool {
        self.good_frames >= 2 && self.good_frames > self.bad_frames
    }
}

#[derive(Debug, Clone, Serialize)]
#[serde(tag = "source", rename_all = "snake_case")]
pub enum Link {
    File {
        path: PathBuf,
    },
    Port {
        port: String,
        /// `--baud`, when given (then it is the only rate tried unless it fails).
        asked: Option<u32>,
        probes: Vec<Probe>,
        /// The rate the report's data was read at; `None` when none decoded.
        found: Option<u32>,
        /// Wall-clock seconds the whole check listened.
        wall_seconds: f64,
        /// Ctrl-C ended the check early (the search, or the collection, is incomplete).
        interrupted: bool,
    },
}

impl Link {
    /// Whether rates were tried (a port), so "no frame" is the search's finding.
    pub fn searched(&self) -> bool {
        matches!(self, Link::Port { .. })
    }

    /// One line: `recording X` or `/dev/ttyUSB0 at 1,000,000 baud (…)`.
    pub fn describe(&self) -> String {
        match self {
            Link::File { path } => format!("recording {}", path.display()),
            Link::Port {
                port,
                found,
                probes,
                interrupted,
                ..
            } => {
                let stopped = if *interrupted {
                    " — stopped by Ctrl-C"
                } else {
                    ""
                };
                let tried: Vec<String> = probes
                    .iter()
                    .map(|p| {
                        format!(
                            "{}: {:.0} intact/s, {:.0} bad/s",
                            thousands(p.baud),
                            p.good_per_second(),
                            p.bad_frames as f64 / p.seconds.max(1e-3)
                        )
                    })
                    .collect();
                match found {
                    Some(b) => format!(
                        "{port} at {} baud (tried {}){stopped}",
                        thousands(*b),
                        tried.join("; ")
                    ),
                    None => format!("{port}: no rate decodes (tried {}){stopped}", tried.join("; ")),
                }
            }
        }
    }

    pub fn faults(&self) -> Vec<Fault> {
        let Link::Port {
            asked, probes, found, ..
        } = self
        else {
            return Vec::new();
        };
        let expected = asked.unwrap_or(DEFAULT_BAUD);
        let bytes: u64 = probes.iter().map(|p| p.bytes).sum();
        let fault = |kind, what: String, cause: String, fix: String| Fault {
            kind,
            what,
            cause,
            fix,
        };
        match found {
            None if bytes == 0 => vec![fault(
                "no-bytes",
                "not one byte from the port".into(),
                "the board not powered or not configured (no capture gateware loaded), or its TX pin not \
                 wired to the adapter's RX (and grounds not joined)"
                    .into(),
                "load the gateware (Quartus programmer), then check TX → RX and GND → GND".into(),
            )],
            None => {
                let rates: Vec<String> = probes.iter().map(|p| thousands(p.baud)).collect();
                vec![fault(
                    "wrong-baud",
                    format!(
                        "{bytes} bytes but no rate decodes ({} baud tried)",
                        rates.join(", ")
                    ),
                    "a gateware built for another baud rate, or a line that is not the capture board's TX".into(),
                    "pass the rate given to `lighthouse gateware --baud` with --baud, or rebuild the gateware at \
                     1,000,000"
                        .into(),
                )]
            }
            Some(b) if *b != expected => vec![fault(
                "wrong-baud",
                format!(
                    "the board sends at {} baud, not at the expected {}",
                    thousands(*b),
                    thousands(expected)
                ),
                format!("a gateware built with --baud {b}"),
                format!(
                    "use --baud {b} with record and track, or rebuild the gateware with --baud {expected}"
                ),
            )],
            Some(_) => Vec::new(),
        }
    }
}

/// `1000000` → `1,000,000`.
pub fn thousands(n: u32) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

//! Listening to a serial port: finding the baud rate, then collecting a few seconds of the
//! board's stream.
//!
//! Each rate is judged by the frames with a valid CRC it gives ([`Probe::decodes`]: a wrong
//! rate gives framing errors and garbage, which the CRC rejects, so intact frames at a wrong
//! rate are rare chance hits far outnumbered by bad ones). The expected rate (`--baud`, or the
//! board's default) is tried first and kept if it decodes; otherwise the common rates are
//! tried in turn until one does. After a switch the receive queue is flushed, so bytes read
//! at the old rate are not judged at the new one.
//!
//! `--seconds` counts the board's clock (the stamps of its frames), not the wall clock: what
//! the report describes is that many seconds of the board's life, however fast the bytes come
//! (a recording, a fast pseudo-terminal). The wall clock only bounds the wait, at `seconds` +
//! [`GRACE`], for a board that sends slowly or not at all.

use super::link::{Link, Probe, COMMON_BAUDS, DEFAULT_BAUD};
use crate::io::serial::{open_port, TimedRead};
use anyhow::{bail, Context, Result};
use lighthouse_wire::{Event, EventDecoder, DE0_NANO_CLOCK_HZ};
use std::io::ErrorKind;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The longest one rate is listened to during the search: a board without light still sends
/// a STATUS frame every 168 ms.
pub const PROBE_WALL: Duration = Duration::from_millis(600);
/// A rate that gives this many intact frames has proven itself; the search stops listening.
pub const PROBE_FRAMES: u64 = 40;
/// Time for a rate change to reach the line before the queue is flushed.
const SETTLE: Duration = Duration::from_millis(30);
/// Extra wall-clock time allowed beyond `--seconds`.
pub const GRACE: Duration = Duration::from_secs(2);
const READ_TIMEOUT: Duration = Duration::from_millis(50);

/// What to check and for how long.
#[derive(Debug, Clone)]
pub struct PortOptions {
    pub port: String,
    pub baud: Option<u32>,
    /// Seconds of the board's clock to collect.
    pub seconds: f64,
}

/// The bytes of one stretch of the stream and how far the board's clock advanced in them.
pub struct Collector {
    pub bytes: Vec<u8>,
    decoder: EventDecoder,
    first: Option<u64>,
    last: Option<u64>,
    clock_hz: f64,
}

impl Default for Collector {
    fn default() -> Self {
        Collector {
            bytes: Vec::new(),
            decoder: EventDecoder::new(),
            first: None,
            last: None,
            clock_hz: DE0_NANO_CLOCK_HZ as f64,
        }
    }
}

impl Collector {
    pub fn push(&mut self, chunk: &[u8]) {
        self.bytes.extend_from_slice(chunk);
        let (first, last, hz) = (&mut self.first, &mut self.last, &mut self.clock_hz);
        self.decoder.push(chunk, |e| {
            let t = match e {
                Event::Pulse(p) => p.rise,
                Event::Status(s) => {
                    if s.clock_hz > 0 {
                        *hz = s.clock_hz as f64;
                    }
                    s.now
                }
            };
            first.get_or_insert(t);
            *last = Some(last.map_or(t, |l: u64| l.max(t)));
        });
    }

    /// Seconds of the board's clock between the first and the last intact frame.
    pub fn span(&self) -> f64 {
        match (self.first, self.last) {
            (Some(a), Some(b)) => b.saturating_sub(a) as f64 / self.clock_hz,
            _ => 0.0,
        }
    }

    pub fn good(&self) -> u64 {
        self.decoder.stats().frames
    }

    pub fn bad(&self) -> u64 {
        self.decoder.stats().bad_frames()
    }
}

/// Searches the rate and collects `opts.seconds` of the board's clock. A port that cannot be
/// opened or that vanishes is an error (the caller exits 2); `stop` (Ctrl-C) ends early with
/// what was collected.
pub fn listen(opts: &PortOptions, stop: &AtomicBool) -> Result<(Link, Vec<u8>)> {
    let first = opts.baud.unwrap_or(DEFAULT_BAUD);
    let mut port = open_port(&opts.port, first)?;
    let node = PathBuf::from(&opts.port);
    let vanished = move || cfg!(unix) && !node.exists();
    let start = Instant::now();
    let mut rates = vec![first];
    rates.extend(COMMON_BAUDS.iter().filter(|&&b| b != first));

    let mut probes = Vec::new();
    // The rate that decodes, and what was read at it.
    let mut best: Option<(u32, Collector)> = None;
    for &baud in &rates {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        port.set_baud_rate(baud)
            .with_context(|| format!("cannot set {} to {baud} baud", opts.port))?;
        std::thread::sleep(SETTLE);
        port.clear(serialport::ClearBuffer::Input)
            .with_context(|| format!("cannot flush {}", opts.port))?;
        let t0 = Instant::now();
        let mut c = Collector::default();
        read_until(&mut port, &vanished, &opts.port, &mut c, stop, |c| {
            c.good() >= PROBE_FRAMES || t0.elapsed() >= PROBE_WALL
        })?;
        let probe = Probe {
            baud,
            bytes: c.bytes.len() as u64,
            good_frames: c.good(),
            bad_frames: c.bad(),
            seconds: t0.elapsed().as_secs_f64(),
        };
        let decodes = probe.decodes();
        probes.push(probe);
        if decodes {
            best = Some((baud, c));
            break;
        }
    }
    let Some((baud, mut c)) = best else {
        let link = Link::Port {
            port: opts.port.clone(),
            asked: opts.baud,
            probes,
            found: None,
            wall_seconds: start.elapsed().as_secs_f64(),
            interrupted: stop.load(Ordering::SeqCst),
        };
        return Ok((link, Vec::new()));
    };
    if port.baud_rate().ok() != Some(baud) {
        port.set_baud_rate(baud)
            .with_context(|| format!("cannot set {} to {baud} baud", opts.port))?;
        std::thread::sleep(SETTLE);
        port.clear(serialport::ClearBuffer::Input)
            .with_context(|| format!("cannot flush {}", opts.port))?;
        // The probe's bytes were read before the search moved on: still a clean stretch, but
        // the gap since would read as a jump of the clock; start afresh.
        c = Collector::default();
    }
    let deadline = Instant::now() + Duration::from_secs_f64(opts.seconds) + GRACE;
    read_until(&mut port, &vanished, &opts.port, &mut c, stop, |c| {
        c.span() >= opts.seconds || Instant::now() >= deadline
    })?;
    let link = Link::Port {
        port: opts.port.clone(),
        asked: opts.baud,
        probes,
        found: Some(baud),
        wall_seconds: start.elapsed().as_secs_f64(),
        interrupted: stop.load(Ordering::SeqCst),
    };
    Ok((link, c.bytes))
}

/// Reads into `c` until `done` or `stop`; a closed or vanished port is an error.
fn read_until(
    port: &mut Box<dyn serialport::SerialPort>,
    vanished: &impl Fn() -> bool,
    name: &str,
    c: &mut Collector,
    stop: &AtomicBool,
    done: impl Fn(&Collector) -> bool,
) -> Result<()> {
    let mut buf = vec![0u8; 16 * 1024];
    while !done(c) && !stop.load(Ordering::SeqCst) {
        match port.read_timeout(&mut buf, READ_TIMEOUT) {
            Ok(0) => {
                bail!("serial port {name} closed during the check: the far end closed the port (end of file)")
            }
            Ok(n) => c.push(&buf[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => {
                if vanished() {
                    bail!("serial port {name} closed during the check: the port disappeared");
                }
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => bail!(
                "serial port {name} closed during the check: {}",
                crate::io::serial::describe_read_error(&e)
            ),
        }
    }
    Ok(())
}

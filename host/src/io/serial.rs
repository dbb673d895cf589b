//! Recording the capture board's byte stream from a serial port.
//!
//! The recording is the raw stream, byte for byte (wire-format.md, "Recordings"): every chunk
//! read is appended to the file before anything else happens with it, so whatever ends the
//! recording (time limit, Ctrl-C, a vanished port, a crash of this process) the file holds every
//! byte received until then. The bytes are also decoded as they arrive, only to show the user
//! that the board is alive (pulse rates, bad frames, dropped pulses); decoding never changes what
//! is written. This module keeps the port and the capture loop; the sidecar `FILE.lhs.json` it
//! writes beside the recording is a recording concept and lives in [`super::recording`].
//!
//! How a vanished port shows up (checked on Linux 6.18 with pseudo-terminals, see
//! `tests/record_pty.rs`): when the far end closes, the kernel hangs the port up; `poll` then
//! reports `POLLIN | POLLERR | POLLHUP`, which `serialport` turns into a
//! [`std::io::ErrorKind::BrokenPipe`] error, and a plain `read` returns 0 bytes (EOF). An
//! unplugged USB adapter can also give `EIO`. So every read error other than a timeout or an
//! interrupted call, and every 0-byte read, ends the recording as [`End::PortClosed`]. Because
//! some drivers only ever time out after an unplug, an idle read also checks that the device node
//! still exists (unplugging removes `/dev/ttyUSB0`, closing a pty master removes `/dev/pts/N`).
//!
//! A hang-up discards what the kernel still buffered for the port and had not handed to us (seen
//! with a pty: bytes written just before the master closed never reach the slave). Those bytes
//! were never received and cannot be saved; everything that was read is on disk.

use super::recording::{earlier_sessions, write_sidecar};
use anyhow::{Context, Result};
use lighthouse_wire::{Event, EventDecoder};
use std::collections::VecDeque;
use std::fs::OpenOptions;
use std::io::{ErrorKind, Read, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use super::recording::{sidecar_path, Session};

/// How often the progress callback is called (the status line is redrawn ~4×/s).
pub const PROGRESS_PERIOD: Duration = Duration::from_millis(250);

/// The longest a single read waits, so that Ctrl-C and the time limit are noticed promptly even
/// when no byte arrives.
const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// Pulse rates are averaged over this window: long enough to be steady, short enough to follow a
/// sensor that is covered.
const RATE_WINDOW: Duration = Duration::from_secs(1);

/// What to record, from where, for how long.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// Serial port path (`/dev/ttyUSB0`, `COM3`, …).
    pub port: String,
    /// Baud rate (ignored by pseudo-terminals).
    pub baud: u32,
    /// The recording; bytes are appended if it exists.
    pub out: PathBuf,
    /// Stop after this long; `None` records until stopped or the port closes.
    pub duration: Option<Duration>,
}

/// Why a recording ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum End {
    /// `duration` elapsed.
    TimeLimit,
    /// The stop flag was raised (Ctrl-C).
    Interrupted,
    /// The port vanished or its far end closed; `reason` says what the system reported.
    PortClosed { reason: String },
    /// The recording file could not be written (disk full, …).
    WriteFailed { reason: String },
}

impl End {
    /// The word the sidecar stores in `ended`.
    pub fn as_str(&self) -> &'static str {
        match self {
            End::TimeLimit => "time limit",
            End::Interrupted => "interrupted",
            End::PortClosed { .. } => "port closed",
            End::WriteFailed { .. } => "write failed",
        }
    }

    /// The system's reason, for the ends that are failures.
    pub fn reason(&self) -> Option<&str> {
        match self {
            End::TimeLimit | End::Interrupted => None,
            End::PortClosed { reason } | End::WriteFailed { reason } => Some(reason),
        }
    }

    /// A recording that ended this way is a failure of the command (exit 2), although every
    /// byte received is saved.
    pub fn is_failure(&self) -> bool {
        self.reason().is_some()
    }
}

/// What the recorder has seen so far; handed to the progress callback.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Status {
    /// Since the port was opened.
    pub elapsed: Duration,
    /// Bytes received (and written) in this recording.
    pub bytes: u64,
    /// Good PULSE frames per channel (index = channel), in this recording.
    pub pulses: Vec<u64>,
    /// Pulses per second per channel over the last second or so.
    pub rates: Vec<f64>,
    /// Good STATUS frames.
    pub statuses: u64,
    /// Bad frames of every cause. The first frame of a recording is usually cut and counts here.
    pub bad_frames: u64,
    /// `dropped` of the latest STATUS frame (the gateware's running count); `None` before the
    /// first STATUS.
    pub dropped: Option<u32>,
}

impl Status {
    /// Good PULSE frames, all channels together.
    pub fn total_pulses(&self) -> u64 {
        self.pulses.iter().sum()
    }
}

/// The outcome of a recording.
#[derive(Debug, Clone)]
pub struct Summary {
    pub out: PathBuf,
    pub sidecar: PathBuf,
    /// Length of the file before this recording appended to it.
    pub offset: u64,
    /// The final status (bytes, pulses, bad frames, dropped).
    pub status: Status,
    pub end: End,
}

/// A serial port as the system lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortEntry {
    pub name: String,
    /// `usb`, `pci`, `bluetooth` or `unknown`.
    pub kind: &'static str,
    pub usb: Option<UsbIds>,
}

/// What a USB serial adapter says about itself: enough to tell two DE0-Nano adapters apart.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UsbIds {
    pub vid: u16,
    pub pid: u16,
    pub serial_number: Option<String>,
    pub manufacturer: Option<String>,
    pub product: Option<String>,
}

/// The serial ports of this machine. Pseudo-terminals are not listed (they are not ports).
pub fn list_ports() -> Result<Vec<PortEntry>> {
    let ports = serialport::available_ports().context("cannot list serial ports")?;
    Ok(ports
        .into_iter()
        .map(|p| {
            let (kind, usb) = match p.port_type {
                serialport::SerialPortType::UsbPort(u) => (
                    "usb",
                    Some(UsbIds {
                        vid: u.vid,
                        pid: u.pid,
                        serial_number: u.serial_number,
                        manufacturer: u.manufacturer,
                        product: u.product,
                    }),
                ),
                serialport::SerialPortType::PciPort => ("pci", None),
                serialport::SerialPortType::BluetoothPort => ("bluetooth", None),
                serialport::SerialPortType::Unknown => ("unknown", None),
            };
            PortEntry {
                name: p.port_name,
                kind,
                usb,
            }
        })
        .collect())
}

/// One line per port: `/dev/ttyUSB0  usb 0403:6001  serial A1B2  FTDI  FT232R USB UART`.
pub fn format_port(p: &PortEntry) -> String {
    let mut s = format!("{}  {}", p.name, p.kind);
    if let Some(u) = &p.usb {
        s.push_str(&format!(" {:04x}:{:04x}", u.vid, u.pid));
        if let Some(sn) = &u.serial_number {
            s.push_str(&format!("  serial {sn}"));
        }
        for text in [&u.manufacturer, &u.product].into_iter().flatten() {
            s.push_str(&format!("  {text}"));
        }
    }
    s
}

/// The live status line: `12.3 s  45.6 kB  pulses/s 0:240 1:240  bad 1  dropped 0`.
pub fn format_status(s: &Status) -> String {
    let mut line = format!(
        "{:6.1} s  {}  pulses/s",
        s.elapsed.as_secs_f64(),
        format_bytes(s.bytes)
    );
    let active: Vec<String> = s
        .rates
        .iter()
        .enumerate()
        .filter(|&(c, r)| *r > 0.0 || s.pulses.get(c).copied().unwrap_or(0) > 0)
        .map(|(c, r)| format!(" {c}:{r:.0}"))
        .collect();
    if active.is_empty() {
        line.push_str(" none");
    } else {
        line.push_str(&active.concat());
    }
    line.push_str(&format!("  bad {}", s.bad_frames));
    match s.dropped {
        Some(d) => line.push_str(&format!("  dropped {d}")),
        None => line.push_str("  dropped ? (no STATUS yet)"),
    }
    line
}

fn format_bytes(b: u64) -> String {
    match b {
        0..1_000 => format!("{b} B"),
        1_000..1_000_000 => format!("{:.1} kB", b as f64 / 1e3),
        _ => format!("{:.2} MB", b as f64 / 1e6),
    }
}

/// A byte source that waits a bounded time for data: a serial port, or a script in tests.
pub trait TimedRead {
    /// Reads what is available, waiting at most `timeout`; a `TimedOut` or `WouldBlock` error
    /// when nothing came.
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<usize>;
}

impl TimedRead for Box<dyn serialport::SerialPort> {
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<usize> {
        if self.timeout() != timeout {
            self.set_timeout(timeout)?;
        }
        self.read(buf)
    }
}

/// Opens `port` for reading raw bytes.
pub fn open_port(port: &str, baud: u32) -> Result<Box<dyn serialport::SerialPort>> {
    serialport::new(port, baud)
        .timeout(READ_TIMEOUT)
        .open()
        .with_context(|| format!("cannot open serial port {port}"))
}

/// Records `opts.port` into `opts.out` until the time limit, `stop`, or the port closes.
///
/// `progress` is called every [`PROGRESS_PERIOD`] and once at the end. Errors are returned only
/// for what prevents recording at all (the port or the file cannot be opened, the sidecar cannot
/// be written); a port that closes mid-recording is an [`End`] in the summary, with the sidecar
/// rewritten and every byte saved.
pub fn record(opts: &RecordOptions, stop: &AtomicBool, progress: impl FnMut(&Status)) -> Result<Summary> {
    let port = open_port(&opts.port, opts.baud)?;
    let node = PathBuf::from(&opts.port);
    // Only Unix ports are files; a Windows `COM3` is not a path that could vanish.
    let vanished = move || cfg!(unix) && !node.exists();
    record_from(port, vanished, opts, stop, progress)
}

/// The recording loop over any byte source, so that it can be tested with scripted reads.
///
/// `vanished` is asked after each idle read whether the device is gone.
pub fn record_from(
    mut source: impl TimedRead,
    vanished: impl Fn() -> bool,
    opts: &RecordOptions,
    stop: &AtomicBool,
    mut progress: impl FnMut(&Status),
) -> Result<Summary> {
    let out = &opts.out;
    let mut file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(out)
        .with_context(|| format!("cannot open {} for appending", out.display()))?;
    let offset = file
        .metadata()
        .with_context(|| format!("cannot read {}", out.display()))?
        .len();
    let sidecar = sidecar_path(out);
    let earlier = earlier_sessions(&sidecar, offset)?;

    let start = Instant::now();
    let mut session = Session {
        port: opts.port.clone(),
        baud: opts.baud,
        started: humantime::format_rfc3339_millis(SystemTime::now()).to_string(),
        host_version: env!("CARGO_PKG_VERSION").to_string(),
        offset,
        bytes: 0,
        seconds: 0.0,
        ended: "recording".to_string(),
        error: None,
        pulses: 0,
        bad_frames: 0,
        dropped: None,
    };
    write_sidecar(&sidecar, &session, &earlier)?;

    let mut meter = Meter::new(start);
    let mut buf = vec![0u8; 64 * 1024];
    let mut next_progress = start + PROGRESS_PERIOD;
    let end = loop {
        if stop.load(Ordering::SeqCst) {
            break End::Interrupted;
        }
        // The last read waits only for what is left, so the time limit is kept to the millisecond.
        let mut timeout = READ_TIMEOUT;
        if let Some(d) = opts.duration {
            match d.checked_sub(start.elapsed()) {
                Some(left) if !left.is_zero() => timeout = timeout.min(left),
                _ => break End::TimeLimit,
            }
        }
        match source.read_timeout(&mut buf, timeout) {
            Ok(0) => {
                break End::PortClosed {
                    reason: "the far end closed the port (end of file)".into(),
                }
            }
            Ok(n) => {
                // Disk first: the file must hold every byte even if what follows fails.
                if let Err(e) = file.write_all(&buf[..n]) {
                    break End::WriteFailed {
                        reason: format!("cannot write {}: {e}", out.display()),
                    };
                }
                meter.push(&buf[..n]);
            }
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => {
                if vanished() {
                    break End::PortClosed {
                        reason: "the port disappeared".into(),
                    };
                }
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => {
                break End::PortClosed {
                    reason: describe_read_error(&e),
                }
            }
        }
        let now = Instant::now();
        if now >= next_progress {
            progress(&meter.status(now));
            next_progress = now + PROGRESS_PERIOD;
        }
    };
    let end = match (end, file.sync_all()) {
        (End::WriteFailed { reason }, _) => End::WriteFailed { reason },
        (_, Err(e)) => End::WriteFailed {
            reason: format!("cannot flush {}: {e}", out.display()),
        },
        (end, Ok(())) => end,
    };
    let status = meter.status(Instant::now());
    progress(&status);

    session.bytes = status.bytes;
    session.seconds = status.elapsed.as_secs_f64();
    session.ended = end.as_str().to_string();
    session.error = end.reason().map(str::to_string);
    session.pulses = status.total_pulses();
    session.bad_frames = status.bad_frames;
    session.dropped = status.dropped;
    write_sidecar(&sidecar, &session, &earlier)?;
    Ok(Summary {
        out: out.clone(),
        sidecar,
        offset,
        status,
        end,
    })
}

/// The system's reason for a failed read, in words.
pub(crate) fn describe_read_error(e: &std::io::Error) -> String {
    match e.kind() {
        ErrorKind::BrokenPipe => format!("the far end hung up ({e})"),
        _ => format!("read failed: {e}"),
    }
}

/// Decodes the stream as it arrives and keeps the counts the status line shows.
struct Meter {
    start: Instant,
    decoder: EventDecoder,
    bytes: u64,
    pulses: Vec<u64>,
    dropped: Option<u32>,
    /// Per-channel counts at recent instants, oldest first, for the rates.
    history: VecDeque<(Instant, Vec<u64>)>,
}

impl Meter {
    fn new(start: Instant) -> Self {
        Meter {
            start,
            decoder: EventDecoder::new(),
            bytes: 0,
            pulses: Vec::new(),
            dropped: None,
            history: VecDeque::from([(start, Vec::new())]),
        }
    }

    fn push(&mut self, bytes: &[u8]) {
        self.bytes += bytes.len() as u64;
        let (pulses, dropped) = (&mut self.pulses, &mut self.dropped);
        self.decoder.push(bytes, |ev| match ev {
            Event::Pulse(p) => {
                let c = p.channel as usize;
                if pulses.len() <= c {
                    pulses.resize(c + 1, 0);
                }
                pulses[c] += 1;
            }
            Event::Status(st) => *dropped = Some(st.dropped),
        });
    }

    fn status(&mut self, now: Instant) -> Status {
        while self.history.len() > 1 && now.duration_since(self.history[1].0) >= RATE_WINDOW {
            self.history.pop_front();
        }
        let (then, old) = &self.history[0];
        let dt = now.duration_since(*then).as_secs_f64();
        let rates = self
            .pulses
            .iter()
            .enumerate()
            .map(|(c, &n)| {
                let before = old.get(c).copied().unwrap_or(0);
                if dt > 0.0 {
                    (n - before) as f64 / dt
                } else {
                    0.0
                }
            })
            .collect();
        self.history.push_back((now, self.pulses.clone()));
        let stats = self.decoder.stats();
        Status {
            elapsed: now.duration_since(self.start),
            bytes: self.bytes,
            pulses: self.pulses.clone(),
            rates,
            statuses: stats.statuses,
            bad_frames: stats.bad_frames(),
            dropped: self.dropped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::recording::Sidecar;
    use lighthouse_wire::{Frame, PulseFrame, StatusFrame};
    use std::io;
    use std::path::Path;

    /// Hands out scripted read results, then times out forever.
    struct Script(VecDeque<io::Result<Vec<u8>>>);

    impl TimedRead for Script {
        fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
            match self.0.pop_front() {
                Some(Ok(bytes)) => {
                    buf[..bytes.len()].copy_from_slice(&bytes);
                    Ok(bytes.len())
                }
                Some(Err(e)) => Err(e),
                None => {
                    std::thread::sleep(timeout.min(Duration::from_millis(5)));
                    Err(io::Error::new(ErrorKind::TimedOut, "timed out"))
                }
            }
        }
    }

    fn stream() -> Vec<u8> {
        let mut bytes = vec![0x55, 0x13, 0x00]; // the cut tail of a frame sent before the recording
        for i in 0..30u32 {
            Frame::Pulse(PulseFrame {
                channel: (i % 3) as u8,
                rise: 1000 * i,
                width: 50,
            })
            .encode_into(&mut bytes);
        }
        Frame::Status(StatusFrame {
            now: 40_000,
            dropped: 7,
            clock_hz: 50_000_000,
            sensors: 3,
            version: 1,
        })
        .encode_into(&mut bytes);
        bytes
    }

    fn opts(dir: &Path, duration: Option<Duration>) -> RecordOptions {
        RecordOptions {
            port: "scripted".into(),
            baud: 115_200,
            out: dir.join("r.lhs"),
            duration,
        }
    }

    fn chunks(bytes: &[u8], size: usize) -> VecDeque<io::Result<Vec<u8>>> {
        bytes.chunks(size).map(|c| Ok(c.to_vec())).collect()
    }

    #[test]
    fn writes_exact_bytes_and_counts_frames_then_reports_the_hang_up() {
        let dir = tempfile::tempdir().unwrap();
        let bytes = stream();
        let mut script = chunks(&bytes, 7);
        script.insert(3, Err(io::Error::new(ErrorKind::Interrupted, "EINTR")));
        script.insert(5, Err(io::Error::new(ErrorKind::TimedOut, "idle")));
        script.push_back(Err(io::Error::new(ErrorKind::BrokenPipe, "EPIPE")));
        let stop = AtomicBool::new(false);
        let mut calls = 0;
        let o = opts(dir.path(), None);
        let s = record_from(Script(script), || false, &o, &stop, |_| calls += 1).unwrap();
        assert_eq!(std::fs::read(&o.out).unwrap(), bytes);
        assert!(
            matches!(&s.end, End::PortClosed { reason } if reason.contains("hung up")),
            "{:?}",
            s.end
        );
        assert_eq!(s.status.pulses, vec![10, 10, 10]);
        assert_eq!(s.status.statuses, 1);
        assert_eq!(s.status.dropped, Some(7));
        assert_eq!(s.status.bad_frames, 1, "the cut first frame");
        assert!(calls >= 1, "progress is reported at the end");
        let side: Sidecar = serde_json::from_str(&std::fs::read_to_string(&s.sidecar).unwrap()).unwrap();
        assert_eq!(side.latest.bytes, bytes.len() as u64);
        assert_eq!(side.latest.ended, "port closed");
        assert!(side.latest.error.unwrap().contains("hung up"));
        assert_eq!(side.latest.pulses, 30);
        assert_eq!(side.latest.dropped, Some(7));
    }

    #[test]
    fn zero_byte_read_and_vanished_node_both_end_as_port_closed() {
        let dir = tempfile::tempdir().unwrap();
        let stop = AtomicBool::new(false);
        let o = opts(dir.path(), None);
        let mut script = chunks(b"abc", 3);
        script.push_back(Ok(Vec::new()));
        let s = record_from(Script(script), || false, &o, &stop, |_| {}).unwrap();
        assert!(matches!(&s.end, End::PortClosed { reason } if reason.contains("end of file")));

        let o2 = RecordOptions {
            out: dir.path().join("v.lhs"),
            ..o
        };
        let s = record_from(Script(chunks(b"xy", 1)), || true, &o2, &stop, |_| {}).unwrap();
        assert!(matches!(&s.end, End::PortClosed { reason } if reason.contains("disappeared")));
        assert_eq!(std::fs::read(&o2.out).unwrap(), b"xy");
    }

    #[test]
    fn time_limit_and_stop_flag_end_cleanly_and_appending_keeps_earlier_sessions() {
        let dir = tempfile::tempdir().unwrap();
        let o = opts(dir.path(), Some(Duration::from_millis(150)));
        let stop = AtomicBool::new(false);
        let first = record_from(Script(chunks(b"hello ", 2)), || false, &o, &stop, |_| {}).unwrap();
        assert_eq!(first.end, End::TimeLimit);
        assert!(first.status.elapsed >= Duration::from_millis(150));

        stop.store(true, Ordering::SeqCst);
        let o2 = RecordOptions {
            duration: None,
            ..o.clone()
        };
        let second = record_from(Script(chunks(b"world", 5)), || false, &o2, &stop, |_| {}).unwrap();
        assert_eq!(second.end, End::Interrupted);
        assert_eq!(second.offset, 6);
        assert_eq!(second.status.bytes, 0, "stopped before reading");

        stop.store(false, Ordering::SeqCst);
        let third = record_from(Script(chunks(b"world", 5)), || false, &o, &stop, |_| {}).unwrap();
        assert_eq!(std::fs::read(&o.out).unwrap(), b"hello world");
        let side: Sidecar = serde_json::from_str(&std::fs::read_to_string(&third.sidecar).unwrap()).unwrap();
        assert_eq!(side.latest.offset, 6);
        assert_eq!(side.latest.bytes, 5);
        let ends: Vec<&str> = side.earlier.iter().map(|s| s.ended.as_str()).collect();
        assert_eq!(ends, ["time limit", "interrupted"]);
        assert_eq!(side.earlier[0].bytes, 6);
    }

    #[test]
    fn unreadable_sidecar_next_to_data_is_an_error_not_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let o = opts(dir.path(), Some(Duration::from_millis(10)));
        std::fs::write(&o.out, b"old").unwrap();
        std::fs::write(sidecar_path(&o.out), b"not json").unwrap();
        let stop = AtomicBool::new(false);
        let err = record_from(Script(VecDeque::new()), || false, &o, &stop, |_| {}).unwrap_err();
        assert!(format!("{err:#}").contains("not a recording sidecar"), "{err:#}");
        assert_eq!(std::fs::read(sidecar_path(&o.out)).unwrap(), b"not json");
    }

    #[test]
    fn rates_follow_the_last_second() {
        let t0 = Instant::now();
        let mut m = Meter::new(t0);
        let mut bytes = Vec::new();
        for i in 0..10 {
            Frame::Pulse(PulseFrame {
                channel: 2,
                rise: i,
                width: 1,
            })
            .encode_into(&mut bytes);
        }
        m.push(&bytes);
        let s = m.status(t0 + Duration::from_millis(500));
        assert_eq!(s.pulses, vec![0, 0, 10]);
        assert!((s.rates[2] - 20.0).abs() < 1e-9, "{:?}", s.rates);
        // Nothing new for well over a second: the rate falls to zero, the count stays.
        m.status(t0 + Duration::from_millis(1600));
        let s = m.status(t0 + Duration::from_millis(2700));
        assert_eq!(s.rates[2], 0.0);
        assert_eq!(s.total_pulses(), 10);
    }

    #[test]
    fn status_line_and_port_line_say_what_matters() {
        let s = Status {
            elapsed: Duration::from_millis(12_340),
            bytes: 45_600,
            pulses: vec![5, 0, 7],
            rates: vec![240.0, 0.0, 239.6],
            statuses: 3,
            bad_frames: 1,
            dropped: Some(0),
        };
        assert_eq!(
            format_status(&s),
            "  12.3 s  45.6 kB  pulses/s 0:240 2:240  bad 1  dropped 0"
        );
        assert!(format_status(&Status::default()).contains("pulses/s none  bad 0  dropped ? (no STATUS yet)"));
        let p = PortEntry {
            name: "/dev/ttyUSB0".into(),
            kind: "usb",
            usb: Some(UsbIds {
                vid: 0x0403,
                pid: 0x6001,
                serial_number: Some("A1B2".into()),
                manufacturer: Some("FTDI".into()),
                product: None,
            }),
        };
        assert_eq!(format_port(&p), "/dev/ttyUSB0  usb 0403:6001  serial A1B2  FTDI");
        assert_eq!(sidecar_path(Path::new("a/b.lhs")), PathBuf::from("a/b.lhs.json"));
    }
}

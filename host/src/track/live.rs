//! `track --port`: poses from a serial port as the bytes come.
//!
//! A reader thread owns the port and hands chunks over a channel, so the decoder and the
//! estimator never wait on a read and a quiet line is noticed. `LiveDecoder` turns bytes into
//! windows; each window's angles go to the same [`Tracker`] as a file's, and each pose is
//! written to the CSV (or standard output, `--out -`) and flushed at once — whatever ends the
//! run (Ctrl-C, the port vanishing, a stations-file id that does not match), the poses so far
//! are on disk.
//!
//! **Latency.** A window's pose is due when its sweep is over, but nothing on the line says so:
//! the next thing is the next window's flash, most of a window later. So a window is taken as
//! soon as every sensor that both of the same station's last two sweeps of the same axis hit is
//! in, or has been passed by the sweep ([`Expected`]): that is the moment the sweep's last pulse
//! arrives, for an object that is not entering or leaving the view. Sensors that come later in the window are not lost: they
//! follow when the window closes, at the next flash or after [`QUIET`] on the line, and join
//! the set expected next time (a sensor that left the view leaves it the same way).
//!
//! Stations become known as their OOTX blocks arrive (a few seconds into a session). A station
//! whose factory calibration is still unknown (none in the stations file, and not `--no-fcal`)
//! is not tracked until its block arrives: angles taken as ideal would give poses
//! centimetres off, with confidence. Without a stations file the station is `--station`, or
//! slot 0.

use super::input::{AngleHit, Ootx};
use super::object::{Object, UnknownChannels};
use super::report::RowWriter;
use super::setup::{FcalSource, Setup};
use super::{observations, TrackError, TrackOptions, TrackedPose, Tracker};
use crate::io::serial::{open_port, TimedRead};
use crate::io::track_csv;
use anyhow::{Context, Result};
use lighthouse_decode::{Hit, LiveDecoder, LiveEvent, Window};
use lighthouse_geometry::stations::StationsSpec;
use lighthouse_lh1::Slot;
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// A line quiet this long closes the open window.
pub const QUIET: Duration = Duration::from_millis(20);
/// The status line is redrawn this often.
pub const STATUS_PERIOD: Duration = Duration::from_millis(250);

/// One station's sweeps of one axis: the one handed out last (its number, and its channels
/// with their angles, added to while its parts come) and the two before it, newest first.
#[derive(Debug, Default)]
struct Sweeps {
    number: Option<u64>,
    now: Vec<(u8, f64)>,
    before: [Vec<(u8, f64)>; 2],
}

/// Per station and axis, the channels of its last sweeps.
#[derive(Debug, Default)]
struct Expected {
    /// `[slot][axis]`.
    sweeps: [[Sweeps; 2]; 2],
}

/// How far (radians) a sensor's angle may move between two sweeps of one kind (33 ms apart
/// with two stations) and still be known to lie behind a later hit: 90 °/s of a hand's turn
/// moves a sensor 5 cm off the centre by about 2 mrad, its sweep angle by no more.
const PASSED_MARGIN: f64 = 0.02;

impl Expected {
    /// A window's hits handed out (a window may come in parts).
    fn saw(&mut self, w: &Window, hits: &[Hit]) {
        let Sweeps { number, now, before } = &mut self.sweeps[w.slot.index()][w.axis.index()];
        if *number != Some(w.number) {
            if number.is_some_and(|n| n < w.number) {
                before.swap(0, 1);
                before[0] = std::mem::take(now);
            }
            now.clear();
            *number = Some(w.number);
        }
        now.extend(hits.iter().map(|h| (h.channel, h.angle)));
    }

    /// Whether the open window is as complete as it will get: it has hit every channel that
    /// both of the last two finished sweeps of its kind hit (the last one alone while there is
    /// one), but for those whose last angle the sweep has already passed — a rotor sweeps its
    /// angle upwards, so a sensor whose angle lies well below a hit already in is not coming
    /// (occluded, or turned away). A sensor at the edge of the view, seen in one sweep and not
    /// the next, holds nothing up either.
    fn complete<'a>(&self, w: &Window, hits: impl Iterator<Item = &'a Hit>) -> bool {
        let Sweeps { number, now, before } = &self.sweeps[w.slot.index()][w.axis.index()];
        // The last finished sweeps: the one handed out last, unless that is this window's own
        // first part.
        let (last, previous) = if *number == Some(w.number) {
            (&before[0], &before[1])
        } else {
            (now, &before[0])
        };
        let mut seen = [false; 256];
        let mut reached = f64::NEG_INFINITY;
        for h in hits {
            seen[h.channel as usize] = true;
            reached = reached.max(h.angle);
        }
        let required = |c: &&(u8, f64)| previous.is_empty() || previous.iter().any(|p| p.0 == c.0);
        !last.is_empty()
            && last
                .iter()
                .filter(required)
                .all(|&(c, angle)| seen[c as usize] || angle + PASSED_MARGIN < reached)
    }
}

/// What a live run needs.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    pub port: String,
    pub baud: u32,
    /// The poses' CSV; `-`: standard output.
    pub out: PathBuf,
    pub seconds: Option<Duration>,
    /// Take a window as soon as the sensors of its kind's last sweep are in (module doc);
    /// `false`: only when it closes, up to a window later.
    pub early_windows: bool,
}

/// How a live run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveEnd {
    Interrupted,
    TimeLimit,
    /// The port closed or vanished (the reason), poses so far kept.
    PortClosed(String),
    /// The input contradicted the setup (a stations-file id, a station it lacks).
    Refused(String),
}

/// The result of a live run.
#[derive(Debug, Clone)]
pub struct LiveRun {
    pub poses: Vec<TrackedPose>,
    pub tracker: Option<Tracker>,
    pub setup: Setup,
    pub unknown: UnknownChannels,
    pub span: f64,
    pub end: LiveEnd,
}

/// The status line.
pub fn status_line(
    elapsed: f64,
    bytes: u64,
    poses: usize,
    last: Option<&TrackedPose>,
    waiting: &str,
) -> String {
    let mut s = format!("{elapsed:6.1} s  {:>9} B  {poses} poses", bytes);
    if let Some(p) = last {
        let x = p.pose.translation;
        s.push_str(&format!(
            "  at ({:+.4}, {:+.4}, {:+.4}) m, rms {:.0} µrad",
            x.x,
            x.y,
            x.z,
            p.rms * 1e6
        ));
    }
    if !waiting.is_empty() {
        s.push_str("  ");
        s.push_str(waiting);
    }
    s
}

/// Tracks from the port until Ctrl-C (`stop`), `seconds`, or the port closes. `stations`: the
/// stations file and its name. Errors only for what prevents starting (port, output file).
pub fn run(
    opts: &LiveOptions,
    object: &Object,
    stations: Option<(&StationsSpec, &str)>,
    options: &TrackOptions,
    stop: &AtomicBool,
    mut status: impl FnMut(&str),
) -> Result<LiveRun> {
    let port = open_port(&opts.port, opts.baud)?;
    let node = PathBuf::from(&opts.port);
    let vanished = move || cfg!(unix) && !node.exists();
    run_from(port, vanished, opts, object, stations, options, stop, &mut status)
}

fn describe(e: &std::io::Error) -> String {
    match e.kind() {
        ErrorKind::BrokenPipe => format!("the far end hung up ({e})"),
        _ => format!("read failed: {e}"),
    }
}

/// [`run`] over any byte source.
#[allow(clippy::too_many_arguments)]
pub fn run_from(
    mut source: impl TimedRead + Send + 'static,
    vanished: impl Fn() -> bool + Send + 'static,
    opts: &LiveOptions,
    object: &Object,
    stations: Option<(&StationsSpec, &str)>,
    options: &TrackOptions,
    stop: &AtomicBool,
    status: &mut dyn FnMut(&str),
) -> Result<LiveRun> {
    let input = format!("serial port {}", opts.port);
    let file_name = stations.map_or(String::new(), |(_, f)| f.to_string());
    let mut setup = match stations {
        Some((spec, file)) => Setup::from_file(spec, &[None, None], options.fcal, file, &input)?,
        None => Setup::single(options.station.unwrap_or(Slot::First), None, options.fcal),
    };
    let to_stdout = track_csv::is_stdout(&opts.out);
    // The file is synced at the end through a second handle: the writer owns the first.
    let (sink, file): (Box<dyn Write>, Option<std::fs::File>) = if to_stdout {
        (Box::new(std::io::stdout()), None)
    } else {
        let f = std::fs::File::create(&opts.out)
            .with_context(|| format!("cannot create {}", opts.out.display()))?;
        let handle = f
            .try_clone()
            .with_context(|| format!("cannot create {}", opts.out.display()))?;
        (Box::new(f), Some(handle))
    };
    let mut csv = std::io::BufWriter::new(sink);
    writeln!(csv, "{}", track_csv::HEADER)
        .and_then(|_| csv.flush())
        .with_context(|| format!("cannot write {}", opts.out.display()))?;

    let (tx, rx) = mpsc::sync_channel::<Result<Vec<u8>, String>>(256);
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 16 * 1024];
        loop {
            let r = match source.read_timeout(&mut buf, QUIET) {
                Ok(0) => Err("the far end closed the port (end of file)".to_string()),
                Ok(n) => Ok(buf[..n].to_vec()),
                Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => {
                    if vanished() {
                        Err("the port disappeared".to_string())
                    } else {
                        continue;
                    }
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => Err(describe(&e)),
            };
            let last = r.is_err();
            if tx.send(r).is_err() || last {
                return;
            }
        }
    });

    let ready = |setup: &Setup| -> Vec<bool> {
        setup
            .fcal_source
            .iter()
            .map(|s| !options.fcal || *s != FcalSource::None)
            .collect()
    };
    let start = Instant::now();
    let mut decoder = LiveDecoder::new();
    let mut tracker: Option<Tracker> = None;
    let mut rows = RowWriter::default();
    let mut poses: Vec<TrackedPose> = Vec::new();
    let mut unknown = UnknownChannels::default();
    let mut bytes = 0u64;
    let mut first_time: Option<f64> = None;
    let mut last_time = 0.0;
    let mut next_status = start;
    let mut events = Vec::new();
    let mut expected = Expected::default();
    let end = 'run: loop {
        if stop.load(Ordering::SeqCst) {
            break LiveEnd::Interrupted;
        }
        if opts.seconds.is_some_and(|d| start.elapsed() >= d) {
            break LiveEnd::TimeLimit;
        }
        let mut closed = None;
        match rx.recv_timeout(QUIET) {
            Ok(Ok(b)) => {
                bytes += b.len() as u64;
                decoder.push(&b, &mut |e| events.push(e));
                if decoder
                    .open_window()
                    .is_some_and(|(w, hits)| opts.early_windows && expected.complete(w, hits))
                {
                    decoder.flush_window(&mut |e| events.push(e));
                }
            }
            Ok(Err(reason)) => closed = Some(reason),
            Err(mpsc::RecvTimeoutError::Timeout) => decoder.close_window(&mut |e| events.push(e)),
            Err(mpsc::RecvTimeoutError::Disconnected) => closed = Some("the reader stopped".to_string()),
        }
        if closed.is_some() {
            decoder.finish(&mut |e| events.push(e));
        }
        for e in events.drain(..) {
            match e {
                LiveEvent::Station(b) => {
                    if let Some(info) = b.info {
                        let o = Ootx {
                            id: info.id,
                            fcal: info.fcal,
                        };
                        match setup.learn(b.slot, o, options.fcal, &file_name, &input) {
                            Ok(_) => {}
                            Err(e) => break 'run LiveEnd::Refused(e.to_string()),
                        }
                    }
                }
                LiveEvent::Status(_) => {}
                LiveEvent::Window { window, hits } => {
                    expected.saw(&window, &hits);
                    let angles: Vec<AngleHit> = hits.iter().map(AngleHit::from).collect();
                    if let Some(h) = angles
                        .iter()
                        .find(|h| setup.frame_of.is_none() && setup.index(h.slot).is_none())
                    {
                        let e = TrackError::MissingStation {
                            file: file_name.clone(),
                            input: input.clone(),
                            slot: h.slot,
                        };
                        break 'run LiveEnd::Refused(e.to_string());
                    }
                    if tracker.is_none() && ready(&setup).iter().all(|&r| r) {
                        tracker = Some(Tracker::new(object, &setup, options));
                    }
                    let Some(t) = tracker.as_mut() else { continue };
                    let obs = observations(&angles, object, &setup, &mut unknown);
                    let mut new = Vec::new();
                    for w in obs.chunk_by(|a, b| a.window == b.window && a.station == b.station) {
                        first_time.get_or_insert(w[0].time);
                        last_time = w[w.len() - 1].time;
                        t.push(w, &mut new);
                    }
                    write_rows(&mut csv, &mut rows, &setup, &new, &opts.out)?;
                    poses.extend(new);
                }
            }
        }
        if let Some(reason) = closed {
            break LiveEnd::PortClosed(reason);
        }
        if Instant::now() >= next_status {
            let waiting = if tracker.is_none() {
                "waiting for the stations' OOTX blocks"
            } else {
                ""
            };
            status(&status_line(
                start.elapsed().as_secs_f64(),
                bytes,
                poses.len(),
                poses.last(),
                waiting,
            ));
            next_status = Instant::now() + STATUS_PERIOD;
        }
    };
    drop(rx);
    if let Some(t) = tracker.as_mut() {
        let mut new = Vec::new();
        t.finish(&mut new);
        write_rows(&mut csv, &mut rows, &setup, &new, &opts.out)?;
        poses.extend(new);
    }
    csv.flush()
        .and_then(|_| file.map_or(Ok(()), |f| f.sync_all()))
        .with_context(|| format!("cannot flush {}", opts.out.display()))?;
    Ok(LiveRun {
        poses,
        tracker,
        setup,
        unknown,
        span: first_time.map_or(0.0, |f| last_time - f),
        end,
    })
}

fn write_rows(
    csv: &mut impl Write,
    rows: &mut RowWriter,
    setup: &Setup,
    poses: &[TrackedPose],
    out: &Path,
) -> Result<()> {
    if poses.is_empty() {
        return Ok(());
    }
    for p in poses {
        csv.write_all(track_csv::row(&rows.row(setup, p)).as_bytes())
            .with_context(|| format!("cannot write {}", out.display()))?;
    }
    csv.flush()
        .with_context(|| format!("cannot write {}", out.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_decode::SyncSource;
    use lighthouse_lh1::Axis;

    fn window(number: u64, slot: Slot, axis: Axis) -> Window {
        Window {
            number,
            slot,
            axis,
            rise: 0.0,
            t0: 0.0,
            period: lighthouse_lh1::WINDOW_S,
            sync: SyncSource::Flash,
            flash: None,
        }
    }

    /// Hits of the channels, each at its own angle (channel × 50 mrad: the sweep's order).
    fn hits(channels: &[u8]) -> Vec<Hit> {
        channels
            .iter()
            .map(|&channel| Hit {
                time: 0.0,
                channel,
                axis: Axis::Theta,
                angle: channel as f64 * 0.05,
                width: 1e-6,
                slot: Slot::First,
                window: 0,
            })
            .collect()
    }

    /// A window is complete when it has every channel the last finished sweeps of the same
    /// station and axis had — parts of one window add up, other stations and axes do not count,
    /// nothing is complete before one sweep of its kind has finished, and a sensor the sweep
    /// has passed is not waited for.
    #[test]
    fn a_window_is_complete_with_the_channels_of_the_last_sweep_of_its_kind() {
        let mut e = Expected::default();
        let (a, b) = (Slot::First, Slot::Second);
        let w = |n| window(n, a, Axis::Theta);
        assert!(!e.complete(&w(0), hits(&[1, 2, 3]).iter()));
        // Window 0 in two parts.
        e.saw(&w(0), &hits(&[1, 2]));
        e.saw(&w(0), &hits(&[3]));
        e.saw(&window(1, b, Axis::Theta), &hits(&[7, 8, 9]));
        assert!(!e.complete(&w(4), hits(&[1, 2]).iter()));
        assert!(e.complete(&w(4), hits(&[3, 1, 2]).iter()));
        assert!(e.complete(&w(4), hits(&[1, 2, 3, 4]).iter()));
        assert!(!e.complete(&window(4, a, Axis::Phi), hits(&[1, 2, 3]).iter()));
        // Window 4's first part is out: the rest of it still answers to window 0.
        e.saw(&w(4), &hits(&[1, 2]));
        assert!(!e.complete(&w(4), hits(&[1, 2]).iter()));
        assert!(e.complete(&w(4), hits(&[1, 2, 3]).iter()));
        // Sensor 3 left the view: window 4 closed without it, and window 8 is complete without.
        assert!(e.complete(&w(8), hits(&[1, 2]).iter()));
        // Sensor 3 back in window 8: one sweep with it is not enough to wait for it …
        e.saw(&w(8), &hits(&[1, 2, 3]));
        assert!(e.complete(&w(12), hits(&[1, 2]).iter()));
        // … two are.
        e.saw(&w(12), &hits(&[1, 2, 3]));
        assert!(!e.complete(&w(16), hits(&[1, 2]).iter()));
        assert!(e.complete(&w(16), hits(&[1, 2, 3]).iter()));
        // A sensor the sweep has passed is not waited for; one still ahead of it is.
        e.saw(&w(16), &hits(&[1, 2, 3]));
        assert!(e.complete(&w(20), hits(&[2, 3]).iter()));
        assert!(!e.complete(&w(20), hits(&[1, 2]).iter()));
    }
}

//! Latency of `lighthouse track --port`: from the last byte of a sweep written to a
//! pseudo-terminal to that window's pose on the tracker's standard output (issue 13's
//! acceptance: ≤ 1 ms), against the named baseline `--wait-for-flash` (a window's pose given
//! only when the window closes, at the next flash — the tracker before windows were taken
//! early) in the same run, on the same bytes.
//!
//! `cargo bench -p lighthouse --bench track_latency` (criterion's time per iteration is the mean
//! latency of one window; the bench also prints the median, 90th and 99th percentiles and the
//! worst; `LATENCY_DEBUG=1` prints every window with the pose it was paired with).
//!
//! How: a simulated wand recording (two stations, 8 sensors, with its stations file so that no
//! OOTX block is needed) is cut into one chunk per window — a flash's frames and the sweep's
//! frames after them — and a writer thread plays the chunks into the pty master at the pace of
//! their stream times, as the board would. The tracker runs as a child process on the slave end
//! with `--out -`; a reader thread timestamps every pose line. A window's latency is the time
//! from its chunk's write (the sweep's last byte) to the first pose line whose time is at or
//! after the window's first sweep pulse. Windows without sweep pulses give no pose and are
//! skipped; the first second settles the filter.
#![cfg(unix)]

#[path = "../tests/common/pty.rs"]
mod pty;

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use lighthouse_decode::flashes::sync_range;
use lighthouse_wire::{Event, EventDecoder};
use std::io::{BufRead, BufReader, ErrorKind, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Seconds of recording played before the first latency counts (the filter's start).
const SETTLE_S: f64 = 2.0;
/// How long a window may wait for its pose before the run is taken as broken.
const PATIENCE: Duration = Duration::from_secs(5);

/// One window's bytes and what the harness needs to know of them.
struct Chunk {
    bytes: Vec<u8>,
    /// Stream time of the chunk's last pulse, seconds: when the board would send its last byte.
    end: f64,
    /// Stream time of the first sweep pulse, seconds (`None`: no sweep pulse, no pose).
    first_sweep: Option<f64>,
}

/// The recording cut into windows: a chunk ends where a run of sweep pulses gives way to the
/// next flash's pulses.
fn chunks(bytes: &[u8]) -> Vec<Chunk> {
    let mut events = EventDecoder::new();
    let (mut hz, mut origin) = (lighthouse_wire::DE0_NANO_CLOCK_HZ as f64, None::<u64>);
    let mut out: Vec<Chunk> = Vec::new();
    let mut cur = Chunk {
        bytes: Vec::new(),
        end: 0.0,
        first_sweep: None,
    };
    let mut in_sweep = false;
    for frame in bytes.split_inclusive(|&b| b == 0) {
        let mut pulse = None;
        events.push(frame, |e| match e {
            Event::Pulse(p) => pulse = Some(p),
            Event::Status(s) => {
                if s.clock_hz > 0 {
                    hz = s.clock_hz as f64;
                }
                origin.get_or_insert(s.now);
            }
        });
        if let Some(p) = pulse {
            let o = *origin.get_or_insert(p.rise);
            let t = (p.rise as f64 - o as f64) / hz;
            let sync = p.width as u64 >= sync_range(hz).0;
            if sync && in_sweep {
                out.push(std::mem::replace(
                    &mut cur,
                    Chunk {
                        bytes: Vec::new(),
                        end: t,
                        first_sweep: None,
                    },
                ));
                in_sweep = false;
            }
            if !sync {
                in_sweep = true;
                cur.first_sweep.get_or_insert(t);
            }
            cur.end = (p.rise + p.width as u64) as f64 / hz - o as f64 / hz;
        }
        cur.bytes.extend_from_slice(frame);
    }
    out.push(cur);
    out
}

/// A running tracker, the board playing into it, and the latencies as they come.
struct Session {
    child: Child,
    /// (write instant, first sweep time, the next window's first sweep time) per window.
    writes: mpsc::Receiver<(Instant, f64, f64)>,
    /// (arrival instant, pose time) per pose line.
    poses: mpsc::Receiver<(Instant, f64)>,
    /// A pose read but not yet taken: it belongs to a later window.
    held: Option<(Instant, f64)>,
    _pty: pty::Pty,
}

impl Session {
    fn start(dir: &Path, chunks: &'static [Chunk], baseline: bool) -> Session {
        let pty = pty::pty();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_lighthouse"));
        cmd.args(["track", "--frame"])
            .arg(dir.join("frame.toml"))
            .arg("--stations")
            .arg(dir.join("stations.toml"))
            .arg("--port")
            .arg(&pty.path)
            .args(["--out", "-"]);
        if baseline {
            cmd.arg("--wait-for-flash");
        }
        let mut child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the tracker starts");
        let stdout = child.stdout.take().expect("piped");
        let (ptx, poses) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { return };
                let at = Instant::now();
                if let Some(t) = line.split(',').next().and_then(|f| f.parse::<f64>().ok()) {
                    if ptx.send((at, t)).is_err() {
                        return;
                    }
                }
            }
        });
        let mut master = pty.master.try_clone().expect("the master end");
        let (wtx, writes) = mpsc::channel();
        std::thread::spawn(move || {
            // Let the tracker open the port before the first byte.
            std::thread::sleep(Duration::from_millis(300));
            let t0 = Instant::now();
            let s0 = chunks.first().map_or(0.0, |c| c.end);
            for (i, c) in chunks.iter().enumerate() {
                let due = t0 + Duration::from_secs_f64((c.end - s0).max(0.0));
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                let mut rest = &c.bytes[..];
                while !rest.is_empty() {
                    match master.write(rest) {
                        Ok(k) => rest = &rest[k..],
                        Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::yield_now(),
                        Err(_) => return,
                    }
                }
                if let Some(t) = c.first_sweep.filter(|&t| t >= s0 + SETTLE_S) {
                    let next = chunks[i + 1..]
                        .iter()
                        .find_map(|c| c.first_sweep)
                        .unwrap_or(f64::INFINITY);
                    if wtx.send((Instant::now(), t, next)).is_err() {
                        return;
                    }
                }
            }
        });
        Session {
            child,
            writes,
            poses,
            held: None,
            _pty: pty,
        }
    }

    /// The next window's latency (`Some(None)`: the window gave no pose, its angles all
    /// rejected or merged into a neighbour's); `None` when the recording is played out.
    fn next(&mut self) -> Option<Option<Duration>> {
        let (written, first, next) = self.writes.recv().ok()?;
        loop {
            let (at, t) = match self.held.take() {
                Some(p) => p,
                None => self.poses.recv_timeout(PATIENCE).expect("poses keep coming"),
            };
            if t >= next - 1e-4 {
                self.held = Some((at, t));
                return Some(None);
            }
            // A pose of this window or a later one (the window's own may be gated out).
            if std::env::var_os("LATENCY_DEBUG").is_some() {
                eprintln!(
                    "window at {first:.6} s, pose at {t:.6} s, {:?} after the write",
                    at.saturating_duration_since(written)
                );
            }
            if t >= first - 1e-4 {
                return Some(Some(at.saturating_duration_since(written)));
            }
        }
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Plays sessions one after the other, for as many windows as criterion asks.
struct Player {
    dir: tempfile::TempDir,
    chunks: &'static [Chunk],
    baseline: bool,
    session: Option<Session>,
    all: Vec<Duration>,
    /// Windows that gave no pose of their own.
    skipped: usize,
}

impl Player {
    fn latency(&mut self) -> Duration {
        loop {
            let s = self
                .session
                .get_or_insert_with(|| Session::start(self.dir.path(), self.chunks, self.baseline));
            match s.next() {
                Some(Some(d)) => {
                    self.all.push(d);
                    return d;
                }
                Some(None) => self.skipped += 1,
                None => self.session = None,
            }
        }
    }

    /// Starts the first session and lets the filter settle, outside criterion's timing.
    fn settle(&mut self) {
        for _ in 0..60 {
            self.latency();
        }
        self.all.clear();
        self.skipped = 0;
    }

    fn report(&self, name: &str) {
        let mut v = self.all.clone();
        if v.is_empty() {
            return;
        }
        v.sort();
        let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize].as_secs_f64() * 1e3;
        let over = v.iter().filter(|d| d.as_secs_f64() > 1e-3).count();
        eprintln!(
            "{name}: {} windows, median {:.3} ms, 90th percentile {:.3} ms, 99th {:.3} ms, worst {:.3} ms; \
             {over} over 1 ms ({:.1} %); {} windows without a pose of their own",
            v.len(),
            q(0.5),
            q(0.9),
            q(0.99),
            q(1.0),
            100.0 * over as f64 / v.len() as f64,
            self.skipped
        );
    }
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let o = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(["simulate", "--scene", "wand", "--duration", "40", "--out"])
        .arg(dir.path())
        .output()
        .expect("the simulator runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(dir.path().join("wand.lhs")).expect("the recording");
    let chunks: &'static [Chunk] = Vec::leak(chunks(&bytes));
    let mut g = c.benchmark_group("track --port latency, last sweep byte to pose on stdout");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_millis(20))
        .measurement_time(Duration::from_secs(3));
    let mut players = Vec::new();
    for (name, baseline) in [
        ("window taken when its sensors are in (current)", false),
        ("--wait-for-flash (baseline)", true),
    ] {
        let mut p = Player {
            dir: tempfile::tempdir().expect("a temporary directory"),
            chunks,
            baseline,
            session: None,
            all: Vec::new(),
            skipped: 0,
        };
        for f in ["frame.toml", "stations.toml"] {
            std::fs::copy(dir.path().join(f), p.dir.path().join(f)).expect("the scene's files");
        }
        p.settle();
        g.bench_function(name, |b| {
            b.iter_custom(|iters| (0..iters).map(|_| p.latency()).sum());
        });
        players.push((name, p));
    }
    g.finish();
    for (name, p) in &players {
        p.report(name);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

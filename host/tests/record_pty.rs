//! `lighthouse record` for real, through a pseudo-terminal pair: the recorder opens the slave end
//! as its serial port, the test plays the capture board on the master end.
//!
//! The slave end is put in raw mode when the pair is made and the test keeps its own slave
//! descriptor open throughout, so bytes written before the recorder has opened the port wait in
//! the pty untouched (no echo, no CR/LF mapping) and are not discarded by a last close.
#![cfg(unix)]

use lighthouse::io::recording::{sidecar_path, Sidecar};
use lighthouse::io::serial::{self, End, RecordOptions};
#[path = "common/pty.rs"]
mod pty;

use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use pty::pty;
use std::fs::File;
use std::io::{ErrorKind, Write};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const VECTOR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../data/vectors/swivel-paper/swivel-l1.lhs"
);
const VECTOR_PULSES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../data/vectors/swivel-paper/l1-pulses.csv"
);

/// Generous bound for anything the recorder must do; the tests normally take well under it.
const PATIENCE: Duration = Duration::from_secs(20);

fn vector() -> Vec<u8> {
    std::fs::read(VECTOR).expect("the shared test vector")
}

/// Writes `bytes` into the master end in random-sized chunks with small pauses, as a UART
/// would deliver them, waiting (up to [`PATIENCE`]) whenever the pty is full.
fn feed(master: &mut File, bytes: &[u8], seed: u64) {
    let mut rng = fastrand::Rng::with_seed(seed);
    let deadline = Instant::now() + PATIENCE;
    let mut rest = bytes;
    while !rest.is_empty() {
        let n = rng.usize(1..=2048).min(rest.len());
        match master.write(&rest[..n]) {
            Ok(k) => rest = &rest[k..],
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                assert!(Instant::now() < deadline, "the recorder stopped reading");
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => panic!("write to the pty master: {e}"),
        }
        if rng.u8(..4) == 0 {
            std::thread::sleep(Duration::from_micros(rng.u64(0..2000)));
        }
    }
}

fn lighthouse(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lighthouse"));
    c.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn record_cmd(port: &Path, out: &Path, extra: &[&str]) -> Child {
    let mut args = vec![
        "record",
        "--port",
        port.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    lighthouse(&args).spawn().expect("run lighthouse")
}

fn finish(mut child: Child) -> Output {
    let deadline = Instant::now() + PATIENCE;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            let out = child.wait_with_output().unwrap();
            panic!(
                "recorder did not stop; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

fn wait_until(what: &str, mut cond: impl FnMut() -> bool) {
    let deadline = Instant::now() + PATIENCE;
    while !cond() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn file_len(p: &Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

fn sidecar(out: &Path) -> Sidecar {
    let text = std::fs::read_to_string(sidecar_path(out)).expect("sidecar written");
    serde_json::from_str(&text).expect("sidecar is valid JSON with the documented fields")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn seconds_stop_saves_exactly_the_bytes_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.lhs");
    let mut pty = pty();
    let bytes = vector();
    let child = record_cmd(&pty.path, &out, &["--seconds", "2.5", "--baud", "115200"]);
    feed(&mut pty.master, &bytes, 1);
    let o = finish(child);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(
        std::fs::read(&out).unwrap() == bytes,
        "the file is exactly the byte stream"
    );
    let side = sidecar(&out);
    let s = &side.latest;
    assert_eq!(s.bytes, bytes.len() as u64);
    assert_eq!(s.offset, 0);
    assert_eq!(s.ended, "time limit");
    assert_eq!(s.error, None);
    assert_eq!(s.port, pty.path.to_str().unwrap());
    assert_eq!(s.baud, 115_200);
    assert_eq!(s.host_version, env!("CARGO_PKG_VERSION"));
    assert!(
        humantime::parse_rfc3339(&s.started).is_ok(),
        "start time is RFC 3339 UTC: {}",
        s.started
    );
    assert!(s.seconds >= 2.5 && s.seconds < 10.0, "{}", s.seconds);
    assert!(side.earlier.is_empty());
    // Not a terminal: no live line, only the closing summary.
    assert!(stderr(&o).starts_with("recorded "), "{}", stderr(&o));
}

#[test]
fn far_end_closing_is_exit_2_with_every_byte_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.lhs");
    let mut pty = pty();
    let part = &vector()[..60_000];
    let child = record_cmd(&pty.path, &out, &[]);
    feed(&mut pty.master, part, 2);
    // Bytes reach the disk as they arrive, not at the end.
    wait_until("the bytes on disk", || file_len(&out) == part.len() as u64);
    drop(pty.master);
    let o = finish(child);
    assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(
        err.starts_with("error: serial port ") && err.contains("closed"),
        "{err}"
    );
    assert!(err.contains(&format!("{} bytes saved", part.len())), "{err}");
    assert!(std::fs::read(&out).unwrap() == part);
    let s = sidecar(&out).latest;
    assert_eq!(s.ended, "port closed");
    assert_eq!(s.bytes, part.len() as u64);
    assert!(s.error.is_some());
}

#[test]
fn ctrl_c_stops_cleanly_and_recording_again_appends() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.lhs");
    let mut pty = pty();
    let bytes = vector();
    let (first, second) = bytes.split_at(50_000);

    let child = record_cmd(&pty.path, &out, &[]);
    feed(&mut pty.master, first, 3);
    wait_until("the bytes on disk", || file_len(&out) == first.len() as u64);
    kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
    let o = finish(child);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    assert!(std::fs::read(&out).unwrap() == first);
    let s = sidecar(&out).latest;
    assert_eq!((s.ended.as_str(), s.bytes), ("interrupted", first.len() as u64));

    let child = record_cmd(&pty.path, &out, &["--seconds", "1.5"]);
    feed(&mut pty.master, second, 4);
    let o = finish(child);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(
        std::fs::read(&out).unwrap() == bytes,
        "second recording appended to the first"
    );
    let side = sidecar(&out);
    assert_eq!(side.latest.offset, first.len() as u64);
    assert_eq!(side.latest.bytes, second.len() as u64);
    assert_eq!(side.earlier.len(), 1);
    assert_eq!(side.earlier[0], s);
}

#[test]
fn missing_port_is_a_clear_error_and_creates_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.lhs");
    let o = finish(record_cmd(Path::new("/dev/does-not-exist"), &out, &[]));
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.starts_with("error: cannot open serial port /dev/does-not-exist"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!out.exists());
}

#[test]
fn list_and_usage_errors() {
    let o = lighthouse(&["record", "--port", "list"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text == "no serial ports found\n" || text.lines().all(|l| !l.is_empty()),
        "{text}"
    );

    let o = lighthouse(&["record", "--port", "/dev/ttyUSB0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).starts_with("error: --out FILE.lhs is required"),
        "{}",
        stderr(&o)
    );

    for bad in ["0", "1e30", "NaN"] {
        let o = lighthouse(&["record", "--port", "x", "--out", "y.lhs", "--seconds", bad])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(
            stderr(&o).starts_with("error: --seconds must be a positive number"),
            "{bad}: {}",
            stderr(&o)
        );
    }

    let o = lighthouse(&["record", "--help"]).output().unwrap();
    assert!(String::from_utf8(o.stdout).unwrap().contains("appended"));
}

/// The library call the CLI wraps: the live counts must agree with the independent generator's
/// list of every pulse in the vector.
#[test]
fn live_counts_match_the_vector_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lib.lhs");
    let mut pty = pty();
    let bytes = vector();
    let opts = RecordOptions {
        port: pty.path.to_str().unwrap().into(),
        baud: 1_000_000,
        out,
        duration: None,
    };
    let stop = AtomicBool::new(false);
    let mut updates = Vec::new();
    let summary = std::thread::scope(|scope| {
        let recorder = scope.spawn(|| serial::record(&opts, &stop, |s| updates.push(s.clone())));
        feed(&mut pty.master, &bytes, 5);
        // Long enough for a few status updates with the whole stream in.
        wait_until("the bytes on disk", || file_len(&opts.out) == bytes.len() as u64);
        std::thread::sleep(Duration::from_millis(600));
        stop.store(true, Ordering::SeqCst);
        recorder.join().unwrap()
    })
    .unwrap();
    assert_eq!(summary.end, End::Interrupted);

    let mut truth = vec![0u64; 0];
    for line in std::fs::read_to_string(VECTOR_PULSES).unwrap().lines().skip(1) {
        let c: usize = line.split(',').next().unwrap().parse().unwrap();
        if truth.len() <= c {
            truth.resize(c + 1, 0);
        }
        truth[c] += 1;
    }
    let s = &summary.status;
    assert_eq!(s.bytes, bytes.len() as u64);
    assert_eq!(s.pulses, truth);
    let (frames, stats) = lighthouse_wire::decode_all(&bytes);
    assert_eq!(
        s.bad_frames,
        stats.bad_frames() - stats.truncated,
        "a recorder never calls the end a cut"
    );
    assert_eq!(s.statuses, stats.statuses);
    let last_dropped = frames.iter().rev().find_map(|f| match f {
        lighthouse_wire::Frame::Status(st) => Some(st.dropped),
        _ => None,
    });
    assert_eq!(s.dropped, last_dropped);
    assert!(
        updates.len() >= 3,
        "status refreshed while recording: {}",
        updates.len()
    );
    assert!(updates
        .windows(2)
        .all(|w| w[0].bytes <= w[1].bytes && w[0].elapsed <= w[1].elapsed));
    assert_eq!(updates.last().unwrap(), s);
}

/// On a terminal, stderr carries the live status line, redrawn in place about 4×/s.
#[test]
fn live_status_line_on_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.lhs");
    let mut port = pty();
    let mut terminal = pty();
    let bytes = &vector()[..100_000];
    let child = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args([
            "record",
            "--port",
            port.path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--seconds", "1.5"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(terminal._slave.try_clone().unwrap())
        .spawn()
        .unwrap();
    feed(&mut port.master, bytes, 6);
    let o = finish(child);
    assert_eq!(o.status.code(), Some(0));
    let mut screen = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match std::io::Read::read(&mut terminal.master, &mut buf) {
            Ok(0) => break,
            Ok(n) => screen.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == ErrorKind::WouldBlock => break,
            Err(e) => panic!("read the terminal: {e}"),
        }
    }
    let screen = String::from_utf8(screen).unwrap();
    let redraws = screen.matches("\r  ").count();
    assert!(
        (3..=12).contains(&redraws),
        "about 4 redraws a second for 1.5 s: {redraws} in {screen:?}"
    );
    assert!(
        screen.contains("pulses/s 0:") && screen.contains("bad 0  dropped 0"),
        "{screen:?}"
    );
    assert!(screen.contains("(time limit): 100000 bytes saved"), "{screen:?}");
}

/// Ctrl-C while the board is still sending (the other Ctrl-C test interrupts an idle port):
/// whatever the recorder had read is on disk, nothing else, and the sidecar says how much.
#[test]
fn ctrl_c_while_bytes_flow_flushes_every_byte_read() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.lhs");
    let mut pty = pty();
    let bytes = vector();
    let child = record_cmd(&pty.path, &out, &[]);
    let stop = AtomicBool::new(false);
    let o = std::thread::scope(|scope| {
        // The board: 512-byte chunks 2 ms apart (≥ 0.8 s for the whole vector), until told to
        // stop; a full pty (the recorder gone) just waits.
        let board = scope.spawn(|| {
            let mut rest = &bytes[..];
            while !rest.is_empty() && !stop.load(Ordering::SeqCst) {
                let n = rest.len().min(512);
                match pty.master.write(&rest[..n]) {
                    Ok(k) => rest = &rest[k..],
                    Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                    Err(e) => panic!("write to the pty master: {e}"),
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            bytes.len() - rest.len()
        });
        wait_until("the first bytes on disk", || file_len(&out) >= 20_000);
        kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
        let o = finish(child);
        stop.store(true, Ordering::SeqCst);
        let sent = board.join().unwrap();
        (o, sent)
    });
    let (o, sent) = o;
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    let got = std::fs::read(&out).unwrap();
    assert!(
        got.len() >= 20_000 && got.len() <= sent,
        "{} of {sent}",
        got.len()
    );
    assert!(
        got[..] == bytes[..got.len()],
        "the file is exactly the first bytes sent"
    );
    assert!(
        got.len() < bytes.len(),
        "interrupted while the board was still sending"
    );
    let s = sidecar(&out).latest;
    assert_eq!((s.ended.as_str(), s.bytes), ("interrupted", got.len() as u64));
    assert!(
        stderr(&o).contains(&format!("{} bytes saved", got.len())),
        "{}",
        stderr(&o)
    );
}

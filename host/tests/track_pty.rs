//! `lighthouse track --port` for real, through a pseudo-terminal pair (as `record_pty.rs`): the
//! tracker opens the slave end as its serial port, the test plays the capture board on the
//! master end with a simulated wand recording. Poses reach the CSV as they come; a port that
//! vanishes mid-run ends with one error line and exit 2, the poses so far kept; Ctrl-C ends
//! cleanly with exit 0.
#![cfg(unix)]

use lighthouse::io::track_csv;
#[path = "common/pty.rs"]
mod pty;

use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use pty::pty;
use std::fs::File;
use std::io::{ErrorKind, Write};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const PATIENCE: Duration = Duration::from_secs(30);

fn feed(master: &mut File, bytes: &[u8]) {
    let deadline = Instant::now() + PATIENCE;
    let mut rest = bytes;
    while !rest.is_empty() {
        let n = rest.len().min(1024);
        match master.write(&rest[..n]) {
            Ok(k) => rest = &rest[k..],
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                assert!(Instant::now() < deadline, "the tracker stopped reading");
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => panic!("write to the pty master: {e}"),
        }
    }
}

/// A 4 s wand recording and its frame and stations files (with the factory calibrations, so
/// tracking needs no OOTX block).
fn wand(dir: &Path) -> Vec<u8> {
    let o = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(["simulate", "--scene", "wand", "--duration", "4", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(o.status.success());
    std::fs::read(dir.join("wand.lhs")).unwrap()
}

fn track(dir: &Path, port: &Path, out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(["track", "--frame"])
        .arg(dir.join("frame.toml"))
        .arg("--stations")
        .arg(dir.join("stations.toml"))
        .arg("--port")
        .arg(port)
        .arg("--out")
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn finish(mut child: Child) -> Output {
    let deadline = Instant::now() + PATIENCE;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("the tracker did not stop");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

fn rows(out: &Path) -> usize {
    std::fs::read_to_string(out).map_or(0, |t| t.lines().count().saturating_sub(1))
}

fn wait_for_rows(out: &Path, n: usize) {
    let deadline = Instant::now() + PATIENCE;
    while rows(out) < n {
        assert!(Instant::now() < deadline, "no poses in {} yet", out.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A tracker on a pty fed half of a wand recording, once twenty poses are on disk (poses are
/// written as they come, not at the end).
fn tracking_halfway(dir: &Path) -> (pty::Pty, Child, std::path::PathBuf) {
    let bytes = wand(dir);
    let out = dir.join("poses.csv");
    let mut pty = pty();
    let child = track(dir, &pty.path, &out);
    feed(&mut pty.master, &bytes[..bytes.len() / 2]);
    wait_for_rows(&out, 20);
    (pty, child, out)
}

#[test]
fn port_vanishing_keeps_the_poses_so_far_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let (pty, child, out) = tracking_halfway(dir.path());
    drop(pty.master);
    let o = finish(child);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: serial port ") && err.contains(" closed: "),
        "{err}"
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let poses = track_csv::parse(&text, "poses.csv").unwrap();
    assert!(
        err.contains(&format!("; {} poses saved to ", poses.len())),
        "{err}"
    );
    println!("{} poses kept; {}", poses.len(), err.trim());
    assert!(poses.len() >= 20);
    assert!(poses.windows(2).all(|w| w[1].time >= w[0].time));
}

#[test]
fn ctrl_c_ends_cleanly_with_the_poses_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    let (_pty, child, out) = tracking_halfway(dir.path());
    kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
    let o = finish(child);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("tracking stopped (interrupted)"), "{err}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("track (EKF)"), "{stdout}");
    let poses = track_csv::parse(&std::fs::read_to_string(&out).unwrap(), "poses.csv").unwrap();
    assert!(poses.len() >= 20);
}

/// `--out -`: the poses are the CSV on standard output, flushed as they come (so a pipe sees
/// them before the run ends), and the summary and the closing line go to standard error.
#[test]
fn poses_go_to_standard_output_with_out_dash() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = wand(dir.path());
    let mut pty = pty();
    let mut child = track(dir.path(), &pty.path, Path::new("-"));
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        for line in std::io::BufRead::lines(std::io::BufReader::new(stdout)) {
            let line = line.unwrap();
            let _ = tx.send(());
            text.push_str(&line);
            text.push('\n');
        }
        text
    });
    feed(&mut pty.master, &bytes[..bytes.len() / 2]);
    // Rows arrive while the run goes on: the header and twenty poses.
    for _ in 0..21 {
        rx.recv_timeout(PATIENCE)
            .expect("pose rows on stdout before the end");
    }
    feed(&mut pty.master, &bytes[bytes.len() / 2..]);
    drop(pty.master);
    let o = finish(child);
    let text = reader.join().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let poses = track_csv::parse(&text, "stdout").unwrap();
    assert!(poses.len() >= 100, "{} poses", poses.len());
    assert!(poses.windows(2).all(|w| w[1].time >= w[0].time));
    assert!(err.contains("track (EKF)"), "{err}");
    let last = err.lines().last().unwrap();
    assert!(
        last.starts_with("error: serial port ")
            && last.ends_with(&format!("; {} poses written to standard output", poses.len())),
        "{last}"
    );
}

//! `lighthouse check --port` for real, through a pseudo-terminal pair (as `record_pty.rs`):
//! the check opens the slave end as its serial port; the test plays the board on the master
//! end with a simulated stream, sent through a UART line model (`lighthouse_sim::uart_line`)
//! at the board's true baud rate and read back as a receiver at the rate the check has set on
//! the slave would read it (`TCGETS2` on the master returns the slave's termios on Linux). The
//! board's faults come from the simulator's world (scene `[[fault]]`, a station facing away,
//! a lossy link), never from patched bytes.
//!
//! The feeder runs at [`PACE`] × real time (the check counts the board's clock), so each case
//! costs a second or two.
#![cfg(target_os = "linux")]

#[path = "common/pty.rs"]
mod pty;

use lighthouse_sim::pins::{PinFault, PinFaultKind};
use lighthouse_sim::uart_line::{idle_bits_per_frame, UartLine};
use lighthouse_sim::{damage, simulate, LinkFaults, Scene, SimOptions};
use std::fs::File;
use std::io::{ErrorKind, Write};
use std::os::fd::AsRawFd;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Board seconds fed per wall-clock second.
const PACE: f64 = 4.0;
const PATIENCE: Duration = Duration::from_secs(40);

/// The slave's output speed as the check set it (serialport sets it with `BOTHER`, so the
/// plain termios speed codes would not say it).
fn slave_baud(master: &File) -> f64 {
    // SAFETY: termios2 is plain data, and TCGETS2 fills it for a tty descriptor.
    let mut t: nix::libc::termios2 = unsafe { std::mem::zeroed() };
    let r = unsafe { nix::libc::ioctl(master.as_raw_fd(), nix::libc::TCGETS2, &mut t) };
    assert_eq!(r, 0, "TCGETS2 on the pty master");
    t.c_ospeed as f64
}

/// A simulated board: its clean stream and the rate and idle time of its line.
struct Board {
    bytes: Vec<u8>,
    line: UartLine,
}

fn board(scene: &Scene, seconds: f64) -> (Board, lighthouse_sim::Experiment) {
    let mut scene = scene.clone();
    if scene.free.is_none() {
        scene.swivel.legs = Some(vec![scene.frame.legs[0].name.clone()]);
    }
    let ex = simulate(
        &scene,
        &SimOptions {
            duration: Some(seconds),
            ..Default::default()
        },
    )
    .unwrap();
    let bytes = ex.recordings[0].1.clone();
    let params = scene.gateware_params();
    let tx = params.clock_hz as f64 / params.divisor() as f64;
    let line = UartLine::for_gateware(&params, idle_bits_per_frame(&bytes, seconds, tx));
    (Board { bytes, line }, ex)
}

/// Feeds `b` into the master at [`PACE`] × real time, re-reading the receiver's rate every few
/// bytes. `tuned` is raised once the receiver is at the board's rate (the check has found it);
/// `close_after` board seconds later the master is closed (the port vanishes). Once the stream
/// is over the master is held open until `done`.
fn feed(
    mut master: File,
    b: Board,
    close_after: Option<f64>,
    tuned: Arc<AtomicBool>,
    done: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    let Board { bytes, mut line } = b;
    std::thread::spawn(move || {
        let start = Instant::now();
        let tx = line.tx_baud();
        let mut line_bits = 0.0;
        let mut tuned_at = None;
        for chunk in bytes.chunks(16) {
            if done.load(Ordering::SeqCst) {
                return;
            }
            let rx = slave_baud(&master);
            let out = line.send(chunk, rx);
            line_bits += line_time_bits(chunk, &line);
            let board_time = line_bits / tx;
            if tuned_at.is_none() && (rx / tx - 1.0).abs() < 0.02 {
                tuned_at = Some(board_time);
                tuned.store(true, Ordering::SeqCst);
            }
            if close_after.is_some_and(|c| tuned_at.is_some_and(|t| board_time - t >= c)) {
                drop(master);
                return;
            }
            let ahead = board_time / PACE - start.elapsed().as_secs_f64();
            if ahead > 0.002 {
                std::thread::sleep(Duration::from_secs_f64(ahead));
            }
            let mut rest = &out[..];
            while !rest.is_empty() {
                match master.write(rest) {
                    Ok(k) => rest = &rest[k..],
                    Err(e) if e.kind() == ErrorKind::WouldBlock => {
                        if done.load(Ordering::SeqCst) {
                            return;
                        }
                        std::thread::sleep(Duration::from_millis(1));
                    }
                    Err(_) => return,
                }
            }
        }
        while !done.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(5));
        }
    })
}

/// Sender bit times `chunk` occupies on the line, its share of idle included.
fn line_time_bits(chunk: &[u8], line: &UartLine) -> f64 {
    chunk.len() as f64 * 10.0 + chunk.iter().filter(|&&x| x == 0).count() as f64 * line.idle_bits_per_frame()
}

/// Runs `check --port` on a pty fed by `b`; returns the output and the JSON report.
fn check(b: Board, args: &[&str], close_after: Option<f64>) -> (Output, Option<serde_json::Value>) {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("check.json");
    let p = pty::pty();
    let done = Arc::new(AtomicBool::new(false));
    let child = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .arg("check")
        .arg("--port")
        .arg(&p.path)
        .arg("--json")
        .arg(&json)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let tuned = Arc::new(AtomicBool::new(false));
    let feeder = feed(p.master, b, close_after, tuned, done.clone());
    let out = finish(child);
    done.store(true, Ordering::SeqCst);
    feeder.join().unwrap();
    drop(p._slave);
    let report = std::fs::read_to_string(&json)
        .ok()
        .map(|t| serde_json::from_str(&t).unwrap());
    (out, report)
}

fn finish(mut child: std::process::Child) -> Output {
    let deadline = Instant::now() + PATIENCE;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("check did not stop");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn fault_lines(o: &Output) -> Vec<String> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter(|l| l.starts_with("fault: "))
        .map(str::to_string)
        .collect()
}

fn kinds(report: &serde_json::Value) -> Vec<String> {
    report["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["kind"].as_str().unwrap().to_string())
        .collect()
}

/// Every fault line has the promised shape.
fn assert_shape(o: &Output) {
    for l in fault_lines(o) {
        assert!(l.contains(" — likely ") && l.contains("; fix: "), "{l}");
    }
}

fn paper_at(baud: u32) -> Scene {
    let mut s = Scene::paper();
    s.gateware.baud = baud;
    s
}

fn with_faults(faults: Vec<PinFault>) -> Scene {
    let mut s = Scene::paper();
    s.faults = faults;
    s
}

fn find_baud(baud: u32) {
    let (b, _) = board(&paper_at(baud), 8.0);
    let (o, report) = check(b, &["--seconds", "1.5"], None);
    let r = report.unwrap_or_else(|| panic!("no report: {}", text(&o)));
    assert_eq!(r["link"]["found"], baud, "{}", text(&o));
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(kinds(&r), ["wrong-baud"], "{}", text(&o));
    assert_shape(&o);
    let lines = fault_lines(&o);
    assert!(lines[0].contains(&format!("--baud {baud}")), "{lines:?}");
    // Every rate tried before the board's gave no intact frame.
    let probes = r["link"]["probes"].as_array().unwrap();
    for p in &probes[..probes.len() - 1] {
        assert_eq!(p["good_frames"], 0, "{p}");
    }
    assert!(r["facts"]["good_frames"].as_u64().unwrap() > 100);
    println!(
        "{baud}: {}",
        String::from_utf8_lossy(&o.stdout).lines().next().unwrap()
    );
}

#[test]
fn finds_115200() {
    find_baud(115_200);
}

#[test]
fn finds_460800() {
    find_baud(460_800);
}

#[test]
fn finds_2000000() {
    find_baud(2_000_000);
}

#[test]
fn a_healthy_board_at_the_asked_rate_has_no_fault() {
    let (b, _) = board(&paper_at(460_800), 3.0);
    let (o, report) = check(b, &["--seconds", "1.5", "--baud", "460800"], None);
    let r = report.unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("\nno faults\n"));
    assert_eq!(r["link"]["probes"].as_array().unwrap().len(), 1, "no search");
    let ch = r["facts"]["channels"].as_array().unwrap();
    assert_eq!(ch.len(), 4);
    assert!(ch
        .iter()
        .all(|c| c["flashes"].as_u64().unwrap() > 100 && c["sweeps"].as_u64().unwrap() > 100));
    assert_eq!(r["facts"]["clock_hz"], 50_000_000);
    assert_eq!(r["facts"]["version"], 1);
}

#[test]
fn inverted_polarity_is_named_once_for_the_board() {
    let (b, _) = board(
        &with_faults(vec![PinFault {
            channels: vec![0, 1, 2, 3],
            kind: PinFaultKind::Inverted,
            from: 0.0,
        }]),
        4.0,
    );
    let (o, report) = check(b, &["--seconds", "2"], None);
    let r = report.unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(kinds(&r), ["inverted"], "{}", text(&o));
    assert_shape(&o);
    let l = &fault_lines(&o)[0];
    assert!(
        l.contains("lit most of the time") && l.contains("inverted polarity") && l.contains("--active-high"),
        "{l}"
    );
    println!("{l}");
}

#[test]
fn a_dead_and_a_stuck_channel_are_named_apart() {
    let (b, _) = board(
        &with_faults(vec![
            PinFault {
                channels: vec![1],
                kind: PinFaultKind::Dark,
                from: 0.0,
            },
            PinFault {
                channels: vec![2],
                kind: PinFaultKind::Lit,
                from: 0.5,
            },
        ]),
        4.0,
    );
    let (o, report) = check(b, &["--seconds", "2.5"], None);
    let r = report.unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(kinds(&r), ["dead", "stuck"], "{}", text(&o));
    assert_shape(&o);
    let lines = fault_lines(&o);
    assert!(
        lines[0].starts_with("fault: channel 1 saw no pulse at all while channels 0, 2, 3 saw flashes"),
        "{lines:?}"
    );
    assert!(
        lines[1].starts_with("fault: channel 2 stopped (2 at "),
        "{lines:?}"
    );
    // It stopped where its light stuck (0.5 s after reset; the check started a little later).
    let last = |c: usize| r["facts"]["channels"][c]["last"].as_f64().unwrap();
    assert!(last(2) < 0.5 && last(0) > 2.0, "stopped at {} s", last(2));
    println!("{}\n{}", lines[0], lines[1]);
}

#[test]
fn no_base_station_in_view() {
    let mut s = Scene::paper();
    // The station faces away from the frame: no flash reaches a sensor.
    let st = &mut s.stations[0];
    st.look_at = Some(lighthouse_geometry::frames::Point::new(0.0, -20.0, 0.5));
    let (b, _) = board(&s, 3.0);
    let (o, report) = check(b, &["--seconds", "1.5"], None);
    let r = report.unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(kinds(&r), ["no-station"], "{}", text(&o));
    assert_shape(&o);
    assert!(
        r["facts"]["status_frames"].as_u64().unwrap() >= 5,
        "STATUS frames still come"
    );
    println!("{}", fault_lines(&o)[0]);
}

#[test]
fn two_base_stations_are_reported_with_their_ids() {
    let (b, ex) = board(&Scene::shipped_named("two-stations").unwrap(), 9.0);
    let (o, report) = check(b, &["--seconds", "7"], None);
    let r = report.unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let ids: Vec<u64> = r["facts"]["stations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_u64().unwrap())
        .collect();
    let truth: Vec<u64> = ex.truth.stations.iter().map(|s| s.id as u64).collect();
    assert_eq!(ids, truth);
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out.lines().find(|l| l.starts_with("base stations")).unwrap();
    for id in truth {
        assert!(line.contains(&format!("0x{id:08X}")), "{line}");
    }
    println!("{out}");
}

#[test]
fn garbage_on_the_line_is_counted_and_blamed_on_the_link() {
    let (mut b, _) = board(&Scene::paper(), 3.0);
    let d = damage(
        &b.bytes,
        &LinkFaults {
            corrupt: 2e-3,
            seed: 7,
            ..LinkFaults::default()
        },
    )
    .unwrap();
    b.bytes = d.bytes;
    let (o, report) = check(b, &["--seconds", "2"], None);
    let r = report.unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(kinds(&r), ["garbage"], "{}", text(&o));
    assert_shape(&o);
    let bad = r["facts"]["bad_frames"].as_u64().unwrap();
    assert!(bad >= 10, "{bad} bad frames");
    assert!(fault_lines(&o)[0].contains("lossy link"));
    println!("{}", fault_lines(&o)[0]);
}

#[test]
fn a_port_that_vanishes_mid_check_is_one_error_line_and_exit_2() {
    let (b, _) = board(&Scene::paper(), 4.0);
    let (o, report) = check(b, &["--seconds", "3"], Some(1.0));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: serial port ") && err.contains(" closed during the check: "),
        "{err}"
    );
    assert!(report.is_none(), "no report for a check that could not finish");
    println!("{}", err.trim());
}

#[test]
fn a_recording_gives_the_same_report_without_a_search() {
    let dir = tempfile::tempdir().unwrap();
    let (b, _) = board(
        &with_faults(vec![PinFault {
            channels: vec![3],
            kind: PinFaultKind::Dark,
            from: 0.0,
        }]),
        3.0,
    );
    let rec = dir.path().join("r.lhs");
    std::fs::write(&rec, &b.bytes).unwrap();
    let file = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(["check", "--file"])
        .arg(&rec)
        .arg("--json")
        .arg(dir.path().join("f.json"))
        .output()
        .unwrap();
    let fr: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("f.json")).unwrap()).unwrap();
    assert_eq!(file.status.code(), Some(1), "{}", text(&file));
    assert_eq!(fr["link"]["source"], "file");
    let (o, pr) = check(b, &["--seconds", "2"], None);
    let pr = pr.unwrap();
    assert_eq!(kinds(&fr), kinds(&pr), "{}\n{}", text(&file), text(&o));
    assert_eq!(kinds(&fr), ["dead"]);
    // The line names the same fault in the same words.
    assert_eq!(fault_lines(&file), fault_lines(&o));
    assert!(Path::new(&rec).exists());
}

#[test]
fn what_prevents_a_check_is_one_error_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.lhs");
    let empty = dir.path().join("empty.lhs");
    std::fs::write(&empty, b"").unwrap();
    let m = missing.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["check"], "--port"),
        (&["check", "--file", m], "cannot read"),
        (
            &["check", "--port", "/dev/no-such-tty"],
            "cannot open serial port /dev/no-such-tty",
        ),
        (
            &["check", "--file", m, "--baud", "115200"],
            "--baud applies to --port only",
        ),
        (&["check", "--port", "/dev/null", "--seconds", "0"], "--seconds"),
        (
            &["check", "--port", "/dev/null", "--file", m],
            "cannot be used with",
        ),
    ];
    for (args, says) in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(says),
            "{args:?}: {err}"
        );
    }
    // An empty recording is checked (nothing in it is a finding, not an error).
    let o = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(["check", "--file"])
        .arg(&empty)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("fault: the recording is empty"),
        "{}",
        text(&o)
    );
}

#[test]
fn ctrl_c_ends_the_check_early_with_the_report_so_far() {
    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;
    let (b, _) = board(&Scene::paper(), 12.0);
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("c.json");
    let p = pty::pty();
    let done = Arc::new(AtomicBool::new(false));
    let child = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(["check", "--seconds", "10", "--port"])
        .arg(&p.path)
        .arg("--json")
        .arg(&json)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let tuned = Arc::new(AtomicBool::new(false));
    let feeder = feed(p.master, b, None, tuned.clone(), done.clone());
    let deadline = Instant::now() + PATIENCE;
    while !tuned.load(Ordering::SeqCst) {
        assert!(Instant::now() < deadline, "the check never set the board's rate");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(600));
    kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
    let o = finish(child);
    done.store(true, Ordering::SeqCst);
    feeder.join().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.lines().next().unwrap().ends_with(" — stopped by Ctrl-C"),
        "{out}"
    );
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let secs = r["facts"]["seconds"].as_f64().unwrap();
    assert!(secs > 1.0 && secs < 9.0, "{secs} s of the board's clock");
}

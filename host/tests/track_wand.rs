//! `lighthouse track` on issue 13's moving scene (`simulate --scene wand`): the filter with the
//! scene's stations file against the true trajectory, and against `--filter none` on the same
//! data. The frame is the calibrated one (the true sensor positions of truth.json): the scene's
//! frame.toml holds the design positions, 0.2 mm off by manufacturing, which alone tilt a pose
//! by ~0.3°.
//!
//! Both the 30 s scene and a 4 s span (a start-up-dominated run) are checked;
//! `cargo test -p lighthouse --test track_wand -- --nocapture` prints the figures.

use lighthouse::io::{frame_file, stations_file, track_csv};
use lighthouse::track::object::Object;
use lighthouse::track::{input, setup_for, track_angles, FilterKind, TrackOptions, TrackedPose};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

fn simulate(dir: &Path, seconds: Option<f64>) {
    let args = lighthouse::cli::simulate::Args {
        scene: "wand".into(),
        out: dir.to_path_buf(),
        seed: None,
        turns: None,
        duration: seconds,
        gateware: false,
        vcd: None,
        hits: false,
        corrupt: 0.0,
        drop_runs: 0.0,
    };
    assert_eq!(lighthouse::cli::simulate::run(args).unwrap(), 0);
}

/// The scene's frame with the true sensor positions.
fn true_frame(dir: &Path) -> lighthouse_geometry::rig::FrameSpec {
    let mut frame = frame_file::read_object(&dir.join("frame.toml")).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    for t in truth["sensors"].as_array().unwrap() {
        let c = t["channel"].as_u64().unwrap() as u8;
        let p: Vec<f64> = t["position"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let s = frame.sensors.iter_mut().find(|s| s.channel == c).unwrap();
        s.position = lighthouse_geometry::frames::Point::new(p[0], p[1], p[2]);
    }
    frame
}

struct Truth {
    time: Vec<f64>,
    p: Vec<Vector3<f64>>,
    q: Vec<UnitQuaternion<f64>>,
}

/// truth.csv (columns time,x,y,z,qw,qx,qy,qz: frame B's origin in W and R_WB, the decoder's
/// time base), interpolated to `t`.
fn truth(dir: &Path) -> Truth {
    let text = std::fs::read_to_string(dir.join("truth.csv")).unwrap();
    assert!(text.starts_with("time,x,y,z,qw,qx,qy,qz"));
    let rows = track_csv::parse(&text, "truth.csv").unwrap();
    Truth {
        time: rows.iter().map(|r| r.time).collect(),
        p: rows.iter().map(|r| Vector3::from(r.position)).collect(),
        q: rows
            .iter()
            .map(|r| {
                let [w, x, y, z] = r.quaternion;
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
            })
            .collect(),
    }
}

impl Truth {
    fn at(&self, t: f64) -> Option<(Vector3<f64>, UnitQuaternion<f64>)> {
        let k = self.time.partition_point(|&x| x <= t);
        if k == 0 || k >= self.time.len() {
            return None;
        }
        let u = (t - self.time[k - 1]) / (self.time[k] - self.time[k - 1]);
        Some((
            self.p[k - 1] + (self.p[k] - self.p[k - 1]) * u,
            self.q[k - 1].slerp(&self.q[k], u),
        ))
    }

    /// Position (m) and rotation (rad) error RMS of the poses after `skip` seconds.
    fn errors(&self, poses: &[TrackedPose], skip: f64) -> (f64, f64, usize) {
        let (mut p2, mut r2, mut n) = (0.0, 0.0, 0);
        for p in poses.iter().filter(|p| p.time > skip) {
            let Some((tp, tq)) = self.at(p.time) else { continue };
            p2 += (p.pose.translation - tp).norm_squared();
            r2 += (tq.inverse() * p.pose.quaternion()).angle().powi(2);
            n += 1;
        }
        ((p2 / n as f64).sqrt(), (r2 / n as f64).sqrt(), n)
    }
}

/// EKF and unfiltered errors: ((position, rotation) EKF, (position, rotation) none).
fn run(seconds: Option<f64>) -> ((f64, f64), (f64, f64)) {
    let dir = tempfile::tempdir().unwrap();
    simulate(dir.path(), seconds);
    let object = Object::from_frame(&true_frame(dir.path()), "frame").unwrap();
    let stations = stations_file::read(&dir.path().join("stations.toml")).unwrap();
    let angles = input::from_recording(&dir.path().join("wand.lhs")).unwrap();
    let truth = truth(dir.path());
    let mut out = Vec::new();
    for filter in [FilterKind::Ekf, FilterKind::None] {
        let options = TrackOptions {
            filter,
            ..TrackOptions::default()
        };
        let setup = setup_for(&angles, &object, Some((&stations, "stations.toml")), &options).unwrap();
        let r = track_angles(&angles, &object, &setup, &options);
        // The first half second: the start and the filter settling.
        let (p, a, n) = truth.errors(&r.poses, 0.5);
        let st = r.tracker.stats();
        println!(
            "{filter:?}: {} poses ({n} scored), position error RMS {:.3} mm, rotation {:.4}°; restarts {}; residual RMS {:.1} / {:.1} µrad",
            r.poses.len(),
            p * 1e3,
            a.to_degrees(),
            st.restarts,
            st.station(0).rms().unwrap_or(f64::NAN) * 1e6,
            st.station(1).rms().unwrap_or(f64::NAN) * 1e6
        );
        if filter == FilterKind::Ekf {
            // The sensor the scene biases by 0.7 mrad from one station is rejected: it is the
            // only sensor of either station gated most of the time.
            let bad: Vec<(usize, usize)> = (0..2)
                .flat_map(|s| (0..object.channels.len()).map(move |j| (s, j)))
                .filter(|&(s, j)| st.sensor(s, j).gated_fraction() > 0.5)
                .collect();
            println!("sensors gated over half the time (station, sensor): {bad:?}");
            assert_eq!(bad.len(), 1, "{bad:?}");
            // A hand-held object never gets the near-still model's pose.
            if let lighthouse::track::Tracker::Ekf(f) = &r.tracker {
                println!(
                    "near-still model's pose in {} of {} windows",
                    f.still_windows, f.model_windows
                );
                assert!(f.model_windows > 0 && f.still_windows * 100 <= f.model_windows);
            }
            assert!(r
                .poses
                .iter()
                .all(|p| p.covariance.diagonal().iter().all(|&v| v > 0.0)));
        }
        out.push((p, a));
    }
    (out[0], out[1])
}

#[test]
fn wand_short_span_ekf_within_bounds_and_better_than_none() {
    let ((p, a), (pn, an)) = run(Some(4.0));
    assert!(p <= 0.5e-3, "EKF position error {p}");
    assert!(a <= 0.1f64.to_radians(), "EKF rotation error {}°", a.to_degrees());
    assert!(p <= 0.7 * pn, "EKF {p} against none {pn}");
    assert!(a <= 0.7 * an, "EKF {a} against none {an}");
}

/// The acceptance on the whole 30 s scene (0.4 s of test time even in debug).
#[test]
fn wand_30s_acceptance() {
    let ((p, a), (pn, an)) = run(None);
    assert!(p <= 0.5e-3, "EKF position error {p}");
    assert!(a <= 0.1f64.to_radians(), "EKF rotation error {}°", a.to_degrees());
    assert!(p <= 0.7 * pn && a <= 0.7 * an);
}

/// The third wand bound: the filter with the stations solved by `lighthouse stations`
/// from the same recording (slot 0 kept where the scene's file has it, so the poses are in the
/// same W as the truth) within 1.5× of its error with the scene's own stations.
#[test]
fn wand_30s_with_stations_from_the_stations_command() {
    let dir = tempfile::tempdir().unwrap();
    simulate(dir.path(), None);
    let frame = true_frame(dir.path());
    let object = Object::from_frame(&frame, "frame").unwrap();
    let scene_stations = stations_file::read(&dir.path().join("stations.toml")).unwrap();
    let channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
    let segment = lighthouse::stations::input::read(&dir.path().join("wand.lhs"), &channels).unwrap();
    let slot0 = scene_stations
        .station(lighthouse_lh1::Slot::First)
        .unwrap()
        .clone();
    let options = lighthouse::stations::Options {
        world: lighthouse::stations::World::Slot0Of(slot0, "stations.toml".into()),
        ..Default::default()
    };
    let solved = lighthouse::stations::solve(&frame, &[segment], &options)
        .unwrap()
        .stations;
    let angles = input::from_recording(&dir.path().join("wand.lhs")).unwrap();
    let truth = truth(dir.path());
    let ekf = TrackOptions::default();
    let mut errors = Vec::new();
    for (name, stations) in [
        ("scene's stations", &scene_stations),
        ("solved stations", &solved),
    ] {
        let setup = setup_for(&angles, &object, Some((stations, "stations.toml")), &ekf).unwrap();
        let r = track_angles(&angles, &object, &setup, &ekf);
        let (p, a, n) = truth.errors(&r.poses, 0.5);
        println!(
            "EKF with the {name}: {n} poses scored, position error RMS {:.3} mm, rotation {:.4}°",
            p * 1e3,
            a.to_degrees()
        );
        errors.push((p, a));
    }
    let ((p, a), (ps, as_)) = (errors[0], errors[1]);
    assert!(
        ps <= 1.5 * p,
        "position error with solved stations {ps} against {p}"
    );
    assert!(
        as_ <= 1.5 * a,
        "rotation error with solved stations {as_} against {a}"
    );
}

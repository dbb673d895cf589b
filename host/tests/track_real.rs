//! `lighthouse track` on real light: the libsurvive recording of a Vive tracker lying still in
//! front of two base stations (`data/real/libsurvive-lh1/T20.rec.gz`), imported here as a user
//! would (`import libsurvive`), tracked from each station alone (no stations file: poses in
//! that station's frame C, the recording's OOTX factory calibration).
//!
//! What is checked, generally (nothing here names a sensor or a station of this recording
//! except by the OOTX id the acceptance bounds are stated for): the per-station angle residual
//! with the factory calibration and without it, the scatter of the still tracker's position,
//! and that exactly one sensor of one station is rejected most of the time — the recording has
//! one ~1 mrad off.
//!
//! `cargo test -p lighthouse --test track_real -- --nocapture` prints the figures.

use lighthouse::io::{frame_file, libsurvive};
use lighthouse::track::object::Object;
use lighthouse::track::{input, setup_for, track_angles, FilterKind, TrackOptions, TrackRun};
use lighthouse_lh1::Slot;
use nalgebra::Vector3;
use std::path::Path;

const REC: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../data/real/libsurvive-lh1/T20.rec.gz"
);

struct Real {
    object: Object,
    angles: input::Angles,
}

fn real() -> Real {
    let rec = libsurvive::read(Path::new(REC)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = libsurvive::import(&rec, Path::new(REC), dir.path(), None).unwrap();
    let dev = summary.devices.iter().find(|d| d.pulses > 0).unwrap();
    let frame = frame_file::read_object(&dir.path().join(format!("{}.frame.toml", dev.name))).unwrap();
    Real {
        object: Object::from_frame(&frame, "frame").unwrap(),
        angles: input::from_recording(&dir.path().join(format!("{}.lhs", dev.name))).unwrap(),
    }
}

fn track(r: &Real, slot: Slot, filter: FilterKind, fcal: bool) -> TrackRun {
    let options = TrackOptions {
        filter,
        station: Some(slot),
        fcal,
        ..TrackOptions::default()
    };
    let setup = setup_for(&r.angles, &r.object, None, &options).unwrap();
    track_angles(&r.angles, &r.object, &setup, &options)
}

/// RMS distance of the positions after the first second from their mean.
fn scatter(run: &TrackRun) -> f64 {
    let p: Vec<Vector3<f64>> = run
        .poses
        .iter()
        .filter(|p| p.time > 1.0)
        .map(|p| p.pose.translation)
        .collect();
    let m = p.iter().sum::<Vector3<f64>>() / p.len() as f64;
    (p.iter().map(|x| (x - m).norm_squared()).sum::<f64>() / p.len() as f64).sqrt()
}

/// The (sensor, gated fraction) of every sensor gated over half the time.
fn mostly_gated(r: &Real, run: &TrackRun) -> Vec<(usize, f64)> {
    (0..r.object.channels.len())
        .map(|j| (j, run.tracker.stats().sensor(0, j).gated_fraction()))
        .filter(|&(_, f)| f > 0.5)
        .collect()
}

/// Residuals with and without the factory calibration and the static scatter, unfiltered,
/// per station; the off sensor rejected.
#[test]
fn real_tracker_from_each_station_unfiltered() {
    let r = real();
    let bounds = [(0x0AA5_4F65u32, 45e-6), (0xF77E_21F3, 105e-6)];
    let mut off = Vec::new();
    for slot in Slot::BOTH {
        let id = r.angles.ootx[slot.index()].expect("OOTX of both stations").id;
        let with = track(&r, slot, FilterKind::None, true);
        let without = track(&r, slot, FilterKind::None, false);
        let (a, b) = (
            with.tracker.stats().station(0).rms().unwrap(),
            without.tracker.stats().station(0).rms().unwrap(),
        );
        let sigma = scatter(&with);
        let gated = mostly_gated(&r, &with);
        println!(
            "slot {slot} (0x{id:08X}), no filter: {} poses, residual RMS {:.1} µrad with fcal, {:.1} without ({:.0} % less); static σ {:.3} mm; sensors gated over half the time {:?}",
            with.poses.len(),
            a * 1e6,
            b * 1e6,
            (1.0 - a / b) * 100.0,
            sigma * 1e3,
            gated
        );
        let bound = bounds
            .iter()
            .find(|(i, _)| *i == id)
            .map(|b| b.1)
            .expect("a station of the bounds");
        assert!(a <= bound, "0x{id:08X}: {a} rad");
        assert!(a <= 0.8 * b, "0x{id:08X}: {a} with fcal, {b} without");
        assert!(sigma <= 0.8e-3, "0x{id:08X}: σ {sigma}");
        off.extend(gated.into_iter().map(|(j, f)| (slot, j, f)));
    }
    // One sensor of one station, rejected nearly always.
    assert_eq!(off.len(), 1, "{off:?}");
    assert!(off[0].2 > 0.9, "{off:?}");
}

/// The "static σ lower with the EKF", one station at a time (measured, docs/track.md:
/// unfiltered 0.71 mm for 0xF77E21F3 and 0.54 mm for 0x0AA54F65, the filter 0.24 and 0.22 mm).
/// It rests on the tracker's pairing rule (an angle used only when its sensor's other axis was
/// seen and not rejected) and on its near-still model being selected by the evidence of the
/// innovations (`host/src/track/filtered.rs`); before either the filter scattered 1.32 and
/// 2.01 mm.
#[test]
fn real_tracker_ekf_static_sigma_below_unfiltered() {
    let r = real();
    for slot in Slot::BOTH {
        let none = scatter(&track(&r, slot, FilterKind::None, true));
        let ekf_run = track(&r, slot, FilterKind::Ekf, true);
        let ekf = scatter(&ekf_run);
        // The still tracker gets the near-still model's pose once its evidence is in.
        let (still, windows) = match &ekf_run.tracker {
            lighthouse::track::Tracker::Ekf(f) => (f.still_windows, f.model_windows),
            _ => unreachable!(),
        };
        println!("slot {slot}: near-still model's pose in {still} of {windows} windows");
        assert!(still as f64 > 0.9 * windows as f64, "{still} of {windows}");
        println!(
            "slot {slot}: static σ {:.3} mm unfiltered, {:.3} mm filtered; filter gated {:?}",
            none * 1e3,
            ekf * 1e3,
            mostly_gated(&r, &ekf_run)
        );
        assert!(ekf < none, "slot {slot}: EKF σ {ekf} against {none}");
    }
}

/// Issue 13: the two-station pose with the stations solved by `lighthouse stations` from the
/// same recording stays within 1 mm of each single-station pose's mean, once each station's
/// mean is moved into W by the solved stations. Measured: 0.10 / 0.24 mm unfiltered, 0.00 /
/// 0.19 mm with the filter (0xF77E21F3 / 0x0AA54F65). It was 4.4 mm from 0xF77E21F3's: the
/// survey used a sensor that station sees in θ only (220 µrad off, which no θ/φ sample can use)
/// and a Huber knee at the a-priori 40 µrad against the station's ~100 µrad of honest
/// residuals; it now keeps paired angles only and each station's knee at its own scale.
#[test]
fn real_tracker_two_station_pose_agrees_with_each_station() {
    let rec = libsurvive::read(Path::new(REC)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = libsurvive::import(&rec, Path::new(REC), dir.path(), None).unwrap();
    let dev = summary.devices.iter().find(|d| d.pulses > 0).unwrap();
    let frame = frame_file::read_object(&dir.path().join(format!("{}.frame.toml", dev.name))).unwrap();
    let lhs = dir.path().join(format!("{}.lhs", dev.name));
    let channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
    let segment = lighthouse::stations::input::read(&lhs, &channels).unwrap();
    let outcome = lighthouse::stations::solve(&frame, &[segment], &Default::default()).unwrap();
    println!(
        "stations: residual RMS {:.1} / {:.1} µrad, {} angles rejected",
        outcome.solution.rms[0] * 1e6,
        outcome.solution.rms[1] * 1e6,
        outcome.solution.rejected.len()
    );
    let solved = outcome.stations;
    let r = Real {
        object: Object::from_frame(&frame, "frame").unwrap(),
        angles: input::from_recording(&lhs).unwrap(),
    };
    let mean = |run: &TrackRun| {
        let p: Vec<Vector3<f64>> = run
            .poses
            .iter()
            .filter(|p| p.time > 1.0)
            .map(|p| p.pose.translation)
            .collect();
        assert!(p.len() > 100, "{} poses", p.len());
        p.iter().sum::<Vector3<f64>>() / p.len() as f64
    };
    for filter in [FilterKind::None, FilterKind::Ekf] {
        let options = TrackOptions {
            filter,
            ..TrackOptions::default()
        };
        let setup = setup_for(&r.angles, &r.object, Some((&solved, "stations.toml")), &options).unwrap();
        let joint = mean(&track_angles(&r.angles, &r.object, &setup, &options));
        for slot in Slot::BOTH {
            let single = mean(&track(&r, slot, FilterKind::None, true));
            let st = solved.station(slot).unwrap();
            let in_w = st.rotation.matrix() * single + st.origin.coords;
            let d = (joint - in_w).norm();
            println!(
                "{filter:?} with both stations: {:.3} mm from station {slot}'s own mean (unfiltered), in W",
                d * 1e3
            );
            assert!(d <= 1e-3, "{filter:?}, slot {slot}: {:.3} mm", d * 1e3);
        }
    }
}

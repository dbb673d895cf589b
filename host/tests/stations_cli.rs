//! `lighthouse stations` end to end, through the real binary.
//!
//! * The simulator's `wand` scene (a hand-held object, two stations; a few seconds of it):
//!   station 1's pose solved from the recording against the scene's true stations, both
//!   expressed in slot 0's frame C; the motion model decided from the data (moving).
//! * The real libsurvive recording of a still tracker (`data/real/libsurvive-lh1/T20.rec.gz`,
//!   imported): the motion decided as static; the device's pose from each station alone agrees
//!   in the solved world; compared with libsurvive's own stations; W taken from libsurvive's
//!   stations file (`--world-from`) keeps its slot 0 exactly; the recording given twice (two
//!   segments) gives the same stations.
//!
//! `cargo test -p lighthouse --test stations_cli -- --nocapture` prints the figures.

use lighthouse::io::{frame_file, libsurvive, stations_file};
use lighthouse_decode::decode_recording;
use lighthouse_geometry::frames::{CToW, Point, B};
use lighthouse_geometry::stations::StationsSpec;
use lighthouse_geometry::track::joint::{closed_form_pose, joint_pose, JointOptions};
use lighthouse_geometry::track::{Observation, Station};
use lighthouse_lh1::Slot;
use std::path::Path;
use std::process::Command;

fn lighthouse(dir: &Path, args: &[&str]) -> (String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    assert!(o.status.success(), "lighthouse {args:?}: {err}");
    (out, err)
}

/// Station 1 relative to station 0: `T_C0C1`, as a station in slot 0's frame C.
fn relative(spec: &StationsSpec) -> CToW {
    let [s0, s1] = Slot::BOTH.map(|s| Station::from_spec(spec.station(s).unwrap()));
    (s0.pose.inverse() * s1.pose).renamed()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn wand_scene_station_one_against_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A short span keeps the debug-mode suite fast (the scene's path is the same as in 30 s);
    // 8 s so that both stations' OOTX frames (one bit per flash) arrive whole.
    let args = lighthouse::cli::simulate::Args {
        scene: "wand".into(),
        out: d.to_path_buf(),
        seed: None,
        turns: None,
        duration: Some(8.0),
        gateware: false,
        vcd: None,
        hits: false,
        corrupt: 0.0,
        drop_runs: 0.0,
    };
    assert_eq!(lighthouse::cli::simulate::run(args).unwrap(), 0);
    // The known object: the scene's frame.toml holds the design positions, which the simulated
    // sensors miss by ~0.5 mm (a frame to be calibrated); `stations` wants the true ones.
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("truth.json")).unwrap()).unwrap();
    let mut frame = frame_file::read_object(&d.join("frame.toml")).unwrap();
    for s in &mut frame.sensors {
        let t = truth["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["channel"].as_u64() == Some(u64::from(s.channel)))
            .unwrap();
        let p: Vec<f64> = t["position"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        s.position = [p[0], p[1], p[2]].into();
    }
    frame_file::write(&d.join("true.toml"), &frame, "the wand's true sensor positions").unwrap();
    let (out, err) = lighthouse(
        d,
        &[
            "stations",
            "--frame",
            "true.toml",
            "wand.lhs",
            "--out",
            "solved.toml",
            "--json",
            "solved.json",
        ],
    );
    print!("{out}");
    assert!(err.is_empty(), "{err}");
    let truth = stations_file::read(&d.join("stations.toml")).unwrap();
    let solved = stations_file::read(&d.join("solved.toml")).unwrap();
    // The ids and factory calibrations from OOTX.
    for slot in Slot::BOTH {
        let (t, s) = (truth.station(slot).unwrap(), solved.station(slot).unwrap());
        assert_eq!(s.id, t.id, "slot {slot}");
        assert_eq!(s.fcal, t.fcal, "slot {slot}");
    }
    let (dp, dr) = relative(&solved).error_to(&relative(&truth));
    let report = json(&d.join("solved.json"));
    let sigma: Vec<f64> = report["relative"]["sigma_position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    println!(
        "wand 8 s: station 1 {:.3} mm and {:.4}° from the truth in slot 0's frame (σ {:.3} mm), {} samples, {} rejected",
        dp * 1e3,
        dr.to_degrees(),
        sigma.iter().map(|x| x * x).sum::<f64>().sqrt() * 1e3,
        report["samples"].as_array().unwrap().len(),
        report["rejected"].as_array().unwrap().len()
    );
    assert_eq!(report["motion"], "moving");
    // Measured: 0.05 mm and 0.004° (the reported σ, 0.5 mm, is conservative: the a-priori
    // 40 µrad against 11 µrad of residual).
    assert!(dp < 0.5e-3, "{dp} m");
    assert!(dr < 0.01f64.to_radians(), "{dr} rad");
}

const REC: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../data/real/libsurvive-lh1/T20.rec.gz"
);

/// The device's pose from each station alone, moved into W by `stations`: how far apart.
fn single_station_disagreement(
    object: &[Point<B>],
    obs: &[Observation],
    stations: &[Station; 2],
) -> (f64, f64) {
    // As the survey takes them: angles whose sensor the station saw on both axes, the Huber
    // knee at the station's own residual scale.
    let paired = lighthouse_geometry::track::paired(obs);
    let mut poses = Vec::new();
    for k in 0..2 {
        let only: Vec<Observation> = obs
            .iter()
            .zip(&paired)
            .filter(|(o, &p)| o.station == k && p)
            .map(|(o, _)| *o)
            .collect();
        let start = closed_form_pose(object, stations, k, &only[..200]).unwrap();
        let mut options = JointOptions::default();
        let mut pose = start;
        for _ in 0..3 {
            let j = joint_pose(object, stations, &only, &pose, &options).unwrap();
            pose = j.pose;
            let r = only.iter().map(|o| {
                o.angle
                    - lighthouse_geometry::track::model::predict_angle(
                        &stations[k],
                        &pose,
                        &object[o.sensor],
                        o.axis,
                    )
                    .unwrap()
            });
            options.sigma = lighthouse_geometry::track::robust::scale(r, JointOptions::default().sigma);
        }
        poses.push(pose);
    }
    poses[0].error_to(&poses[1])
}

#[test]
fn real_still_tracker_stations() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = libsurvive::read(Path::new(REC)).unwrap();
    let summary = libsurvive::import(&rec, Path::new(REC), d, None).unwrap();
    let dev = summary.devices.iter().find(|x| x.pulses > 0).unwrap();
    let frame_name = format!("{}.frame.toml", dev.name);
    let lhs = format!("{}.lhs", dev.name);
    let (out, _) = lighthouse(
        d,
        &[
            "stations",
            "--frame",
            &frame_name,
            &lhs,
            "--out",
            "solved.toml",
            "--json",
            "solved.json",
        ],
    );
    print!("{out}");
    let report = json(&d.join("solved.json"));
    assert_eq!(report["motion"], "static");
    let solved = stations_file::read(&d.join("solved.toml")).unwrap();
    let theirs = stations_file::read(&d.join("stations.toml")).unwrap();
    for slot in Slot::BOTH {
        assert_eq!(solved.station(slot).unwrap().id, theirs.station(slot).unwrap().id);
        assert!(solved.station(slot).unwrap().fcal.is_some());
    }

    // The device from each station alone, in the solved world and in libsurvive's.
    let frame = frame_file::read_object(&d.join(&frame_name)).unwrap();
    let object: Vec<Point<B>> = frame.sensors.iter().map(|s| s.position).collect();
    let channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
    let decoded = decode_recording(&std::fs::read(d.join(&lhs)).unwrap());
    let obs: Vec<Observation> = decoded
        .hits
        .iter()
        .filter_map(|h| {
            Some(Observation {
                time: h.time,
                window: h.window,
                station: h.slot.index(),
                sensor: channels.iter().position(|&c| c == h.channel)?,
                axis: h.axis,
                angle: h.angle,
            })
        })
        .collect();
    let world = |spec: &StationsSpec| {
        let fcal = Slot::BOTH.map(|s| solved.station(s).unwrap().fcal);
        [Station::reference(fcal[0]), Station::new(relative(spec), fcal[1])]
    };
    let ours = single_station_disagreement(&object, &obs, &world(&solved));
    let libs = single_station_disagreement(&object, &obs, &world(&theirs));
    let (dp, dr) = relative(&solved).error_to(&relative(&theirs));
    println!(
        "T20: the device from each station alone {:.2} µm / {:.5}° apart with the solved stations, {:.1} mm / {:.2}° with libsurvive's; station 1 {:.1} mm and {:.2}° from libsurvive's",
        ours.0 * 1e6,
        ours.1.to_degrees(),
        libs.0 * 1e3,
        libs.1.to_degrees(),
        dp * 1e3,
        dr.to_degrees()
    );
    // One still pose and station 1's six unknowns: the static solve makes the two views agree
    // nearly by construction (what is left is the robust weighting and the rejected angles;
    // the survey's last knee is that of its previous pass).
    assert!(ours.0 < 1e-3 && ours.1 < 0.05f64.to_radians(), "{ours:?}");
    assert!(dp < 0.15 && dr < 3f64.to_radians());

    // W from libsurvive's stations file: its slot 0 kept, the pair the same.
    lighthouse(
        d,
        &[
            "stations",
            "--frame",
            &frame_name,
            &lhs,
            "--out",
            "in-theirs.toml",
            "--world-from",
            "stations.toml",
        ],
    );
    let moved = stations_file::read(&d.join("in-theirs.toml")).unwrap();
    let (a, b) = (
        Station::from_spec(moved.station(Slot::First).unwrap()),
        Station::from_spec(theirs.station(Slot::First).unwrap()),
    );
    assert!((a.pose.translation - b.pose.translation).norm() < 1e-6);
    assert!(lighthouse_geometry::so3::angle_between(a.pose.matrix(), b.pose.matrix()) < 1e-6);
    let (dp, dr) = relative(&moved).error_to(&relative(&solved));
    assert!(dp < 1e-6 && dr < 1e-6, "{dp} {dr}");

    // The recording twice: two segments, each its own still pose, the same stations.
    lighthouse(
        d,
        &[
            "stations",
            "--frame",
            &frame_name,
            &lhs,
            &lhs,
            "--out",
            "twice.toml",
            "--json",
            "twice.json",
        ],
    );
    let twice = stations_file::read(&d.join("twice.toml")).unwrap();
    let (dp, dr) = relative(&twice).error_to(&relative(&solved));
    assert!(dp < 1e-5 && dr < 1e-5, "{dp} {dr}");
    assert_eq!(
        json(&d.join("twice.json"))["samples"].as_array().unwrap().len(),
        2
    );

    // The same angles as a hits CSV: no OOTX, so no ids and no factory calibration (warned).
    lighthouse(d, &["decode", &lhs, "--csv", "hits.csv"]);
    let (_, err) = lighthouse(
        d,
        &[
            "stations",
            "--frame",
            &frame_name,
            "hits.csv",
            "--out",
            "csv.toml",
        ],
    );
    assert!(err.contains("warning: no OOTX data from station slot 0"), "{err}");
    let csv = stations_file::read(&d.join("csv.toml")).unwrap();
    assert!(csv.stations.iter().all(|s| s.id.is_none() && s.fcal.is_none()));
    let (dp, dr) = relative(&csv).error_to(&relative(&solved));
    println!(
        "T20 from its hits CSV (no factory calibration): station 1 {:.1} mm and {:.2}° from the solve with it",
        dp * 1e3,
        dr.to_degrees()
    );
    // Measured 53 mm and 4.9°: the OOTX phase offsets of 0x0AA54F65 alone are 3.4° and 3.6°.
    assert!(dp < 0.2 && dr < 8f64.to_radians());

    // W = slot 1's frame: the same pair.
    lighthouse(
        d,
        &[
            "stations",
            "--frame",
            &frame_name,
            &lhs,
            "--out",
            "w1.toml",
            "--world",
            "slot1",
        ],
    );
    let w1 = stations_file::read(&d.join("w1.toml")).unwrap();
    let s1 = Station::from_spec(w1.station(Slot::Second).unwrap());
    assert!(s1.pose.translation.norm() < 1e-9);
    let (dp, dr) = relative(&w1).error_to(&relative(&solved));
    assert!(dp < 1e-6 && dr < 1e-6, "{dp} {dr}");
}

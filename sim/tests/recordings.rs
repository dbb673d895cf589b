//! Acceptance of issue 4: simulated recordings decode cleanly, their angles are the true
//! angles to within the tick quantisation, and the base station's OOTX id comes through.

mod common;

use lighthouse_lh1::BaseStationInfo;
use lighthouse_sim::{simulate, Experiment, Scene, SimOptions};

fn noise_free_paper() -> Scene {
    let mut s = Scene::paper();
    s.sensors.edge_jitter = 0.0;
    s
}

fn run(scene: &Scene, duration: f64, seed: u64) -> Experiment {
    let opts = SimOptions {
        seed: Some(seed),
        duration: Some(duration),
        ..Default::default()
    };
    simulate(scene, &opts).expect("simulation")
}

/// Decoded hits in (window, channel) order (they decode in order of time).
fn sorted(mut h: Vec<common::DecodedHit>) -> Vec<common::DecodedHit> {
    h.sort_by_key(|h| (h.flash, h.channel));
    h
}

fn sorted_truth(h: &[lighthouse_sim::Hit]) -> Vec<lighthouse_sim::Hit> {
    let mut v = h.to_vec();
    v.sort_by_key(|h| (h.window * 2 + h.station, h.channel));
    v
}

/// 20 ns of the 50 MHz clock at ω = 120π rad/s is 7.5 µrad.
const QUANTISATION: f64 = 10e-6;

#[test]
fn decoded_angles_match_the_true_angles_within_the_tick() {
    let scene = noise_free_paper();
    let ex = run(&scene, 7.0, 11);
    assert_eq!(ex.recordings.len(), 4);
    for ((leg, bytes), truth) in ex.recordings.iter().zip(&ex.runs) {
        let d = common::decode(bytes);
        assert_eq!(d.stats.bad_frames(), 0, "{leg}: bad frames");
        assert_eq!(d.other, 0, "{leg}: pulses that are neither sync nor sweep");
        assert_eq!(
            d.stats.pulses as usize,
            truth.pulses.len(),
            "{leg}: every pin pulse became a frame"
        );
        // One flash per window, each seen by at least one sensor.
        assert_eq!(d.flashes.len(), truth.windows.len(), "{leg}");
        for (f, w) in d.flashes.iter().zip(&truth.windows) {
            assert_eq!(f.code, w.codes[0], "{leg}: window {} code", w.index);
        }
        let wt = d.window_ticks(1);
        let hits = sorted(d.hits(wt));
        let truth_hits = sorted_truth(&truth.hits);
        assert_eq!(hits.len(), truth.hits.len(), "{leg}: every true hit decoded once");
        let mut worst: f64 = 0.0;
        for (h, t) in hits.iter().zip(&truth_hits) {
            assert_eq!(
                (h.flash, h.channel, h.axis),
                (t.window, t.channel, t.axis),
                "{leg}: hit order"
            );
            worst = worst.max((h.angle - t.angle).abs());
        }
        assert!(worst < QUANTISATION, "{leg}: worst angle error {worst:e} rad");
        // The scene's factory calibration is applied: the swept angle is not the ideal one.
        let moved = truth
            .hits
            .iter()
            .map(|t| (t.angle - t.ideal[t.axis as usize]).abs())
            .fold(0.0, f64::max);
        assert!(moved > 1e-3, "fcal distortion visible ({moved})");
        // OOTX: at least one complete frame in 7 s, carrying the station's id.
        let payloads = d.ootx(0, 1);
        assert!(!payloads.is_empty(), "{leg}: no OOTX frame");
        let info = BaseStationInfo::from_payload(&payloads[0]).unwrap();
        assert_eq!(info.id, ex.truth.base_station_id);
        assert_eq!(info.id, 0x7E3A_51C9);
        assert_eq!(info.fcal, ex.truth.lighthouse.fcal);
    }
}

#[test]
fn jittered_angles_scatter_as_the_edge_jitter_says() {
    let mut scene = Scene::paper();
    scene.sensors.edge_jitter = 40e-9;
    let ex = run(&scene, 2.0, 5);
    let (_, bytes) = &ex.recordings[0];
    let d = common::decode(bytes);
    assert_eq!(d.stats.bad_frames(), 0);
    let hits = sorted(d.hits(d.window_ticks(1)));
    let truth = &sorted_truth(&ex.runs[0].hits);
    assert_eq!(hits.len(), truth.len());
    let n = hits.len() as f64;
    let rms = (hits
        .iter()
        .zip(truth)
        .map(|(h, t)| (h.angle - t.angle).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    // Centre (two edges averaged) and the sync rise: sqrt(1/2 + 1)·40 ns ≈ 49 ns ≈ 18 µrad,
    // plus the quantisation.
    let expect = 1.5f64.sqrt() * 40e-9 * lighthouse_lh1::OMEGA;
    assert!(
        rms > 0.7 * expect && rms < 1.4 * expect,
        "rms {rms:e} vs {expect:e}"
    );
}

#[test]
fn same_scene_and_seed_give_identical_files() {
    let scene = Scene::paper();
    let a = run(&scene, 1.0, 3);
    let b = run(&scene, 1.0, 3);
    let c = run(&scene, 1.0, 4);
    assert_eq!(a.recordings, b.recordings);
    assert_eq!(
        serde_json::to_string(&a.truth).unwrap(),
        serde_json::to_string(&b.truth).unwrap()
    );
    assert_eq!(a.frame, b.frame);
    assert_ne!(a.recordings, c.recordings);
    let (da, db) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    a.write(da.path()).unwrap();
    b.write(db.path()).unwrap();
    let mut names: Vec<_> = std::fs::read_dir(da.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "frame.toml",
            "stations.toml",
            "swivel-l1.lhs",
            "swivel-l2.lhs",
            "swivel-l3.lhs",
            "swivel-l4.lhs",
            "truth.json"
        ]
    );
    assert_eq!(
        a.file_names().len(),
        names.len(),
        "file_names lists what write writes"
    );
    for n in &names {
        assert_eq!(
            std::fs::read(da.path().join(n)).unwrap(),
            std::fs::read(db.path().join(n)).unwrap()
        );
    }
    // The frame file is what a user writes: it parses with the rig schema and validates.
    let text = std::fs::read_to_string(da.path().join("frame.toml")).unwrap();
    let frame: lighthouse_geometry::rig::FrameSpec = toml::from_str(&text).unwrap();
    frame.validate().unwrap();
    assert_eq!(frame.distances.len(), 6);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(da.path().join("truth.json")).unwrap()).unwrap();
    for key in ["sensors", "legs", "lighthouse", "base_station_id", "runs"] {
        assert!(truth.get(key).is_some(), "truth.json lacks {key}");
    }
    assert_eq!(truth["runs"][1]["file"], "swivel-l2.lhs");
    assert_eq!(truth["runs"][1]["anchor"].as_array().unwrap().len(), 3);
    assert_eq!(truth["lighthouse"]["rotation"].as_array().unwrap().len(), 3);
    // The stations file holds the true pose, R_WC by rows: p_W = R·p_C + origin.
    let text = std::fs::read_to_string(da.path().join("stations.toml")).unwrap();
    let st: lighthouse_geometry::stations::StationsSpec = toml::from_str(&text).unwrap();
    st.validate().unwrap();
    assert_eq!(st.stations.len(), 1);
    assert_eq!(st.stations[0].id, Some(a.truth.base_station_id));
    let r_cw = *a.truth.lighthouse.rotation.matrix();
    let r_wc = *st.stations[0].rotation.matrix();
    assert!((r_wc - r_cw.transpose()).norm() < 1e-15);
}

#[test]
fn changing_the_turns_leaves_the_frame_as_built() {
    let scene = Scene::paper();
    let a = simulate(
        &scene,
        &SimOptions {
            turns: Some(1),
            duration: Some(0.2),
            ..Default::default()
        },
    )
    .unwrap();
    let b = simulate(
        &scene,
        &SimOptions {
            turns: Some(3),
            duration: Some(0.2),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(
        serde_json::to_value(&a.truth.sensors).unwrap(),
        serde_json::to_value(&b.truth.sensors).unwrap()
    );
    assert_eq!(a.frame, b.frame);
}

#[test]
fn sensors_circle_the_swivel_axis_at_their_true_radius() {
    let mut scene = Scene::paper();
    scene.manufacturing.tilt_deg = 0.5;
    scene.manufacturing.sensor_height_sigma = 0.001;
    let ex = run(&scene, 4.0, 8);
    let t = &ex.truth;
    let r = *t.lighthouse.rotation.matrix();
    let up_c = r * nalgebra::Vector3::z();
    for (run, rt) in ex.runs.iter().zip(&t.runs) {
        let leg = t.legs.iter().find(|l| l.name == run.leg).unwrap();
        let anchor = nalgebra::Vector3::from(rt.anchor.unwrap());
        for h in &run.hits {
            let s = t.sensors.iter().find(|s| s.channel == h.channel).unwrap();
            let rel_b = nalgebra::Vector3::from(s.position) - nalgebra::Vector3::from(leg.position);
            let rel_c = nalgebra::Vector3::from(h.position_c) - anchor;
            // Rigid motion about the anchor: the distance to the swivel point is kept …
            assert!((rel_c.norm() - rel_b.norm()).abs() < 1e-9);
            // … and so is the height above the table (rotation about the table's up axis).
            let tilt = *t.frame_tilt.matrix();
            assert!((rel_c.dot(&up_c) - (tilt * rel_b).z).abs() < 1e-9);
            // The stored angles are those of the stored position.
            let p = h.position_c;
            assert!((h.ideal[0] - p.x().atan2(p.z())).abs() < 1e-12);
            assert!((h.ideal[1] - p.y().atan2(p.z())).abs() < 1e-12);
        }
    }
}

#[test]
fn a_sensor_facing_away_is_never_seen() {
    let mut scene = noise_free_paper();
    scene.frame.sensors[2].normal = [0.0, 0.0, -1.0].into();
    let ex = run(&scene, 0.5, 1);
    for run in &ex.runs {
        assert!(run.pulses.iter().all(|p| p.channel != 2));
        assert!(run.pulses.iter().any(|p| p.channel == 1));
    }
}

#[test]
fn two_stations_interleave_and_both_ids_arrive() {
    // The ideal light of the two-stations scene (its real light is the host decoder's test,
    // tests/tests/decode_sim.rs); the reference decoder here reads it.
    let mut scene = Scene::from_toml_str(lighthouse_sim::scene::TWO_STATIONS_TOML)
        .unwrap()
        .ideal_light();
    scene.sensors.edge_jitter = 0.0;
    let ex = run(&scene, 8.0, 2);
    let (_, bytes) = &ex.recordings[0];
    let truth = &ex.runs[0];
    let d = common::decode(bytes);
    assert_eq!(d.stats.bad_frames(), 0);
    assert_eq!(d.flashes.len(), 2 * truth.windows.len());
    for (k, w) in truth.windows.iter().enumerate() {
        assert_eq!(d.flashes[2 * k].code, w.codes[0]);
        assert_eq!(d.flashes[2 * k + 1].code, w.codes[1]);
        // Exactly one of the two sweeps, in the real order A0, A1, B0, B1; both flashes of a
        // window carry its axis bit.
        assert_eq!(w.codes[0].skip, w.station == 1);
        assert_eq!(w.codes[1].skip, w.station == 0);
        assert_eq!((w.codes[0].axis, w.codes[1].axis), (w.axis, w.axis));
        if k > 0 {
            let prev = &truth.windows[k - 1];
            assert_eq!(w.axis, prev.axis.other());
            // A station sweeps θ then φ, then the other station does.
            let same = prev.axis == lighthouse_lh1::Axis::Theta;
            assert_eq!(w.station == prev.station, same, "window {k}");
        }
        // Slot 1 flashes 20,000 ticks at 48 MHz (417 µs) after slot 0.
        assert!((w.flash_times[1] - w.flash_times[0] - 20_000.0 / 48e6).abs() < 1e-12);
    }
    let hits = sorted(d.hits(d.window_ticks(2)));
    assert_eq!(hits.len(), truth.hits.len());
    for (h, t) in hits.iter().zip(&sorted_truth(&truth.hits)) {
        assert_eq!(
            (h.flash, h.channel, h.axis),
            (2 * t.window + t.station, t.channel, t.axis)
        );
        assert!((h.angle - t.angle).abs() < QUANTISATION);
    }
    for (s, st) in ex.truth.stations.iter().enumerate() {
        let p = d.ootx(s, 2);
        assert!(!p.is_empty(), "station {s}: no OOTX frame");
        assert_eq!(BaseStationInfo::from_payload(&p[0]).unwrap().id, st.id);
    }
    assert_ne!(ex.truth.stations[0].id, ex.truth.stations[1].id);
}

#[test]
fn the_paper_scene_has_the_papers_proportions() {
    let scene = Scene::paper();
    let ex = simulate(
        &scene,
        &SimOptions {
            turns: Some(1),
            ..Default::default()
        },
    )
    .unwrap();
    let run = &ex.runs[0];
    // ~1,000 samples (θ window + φ window) per turn.
    let samples = run.windows.len() as f64 / 2.0;
    assert!(
        (850.0..1150.0).contains(&samples),
        "{samples} samples in one turn"
    );
    let st = &ex.truth.lighthouse;
    let a = nalgebra::Vector3::from(scene.swivel.anchor);
    let p = nalgebra::Vector3::from(st.position);
    assert!((0.4..=0.6).contains(&(p - a).z));
    assert!((0.8..=0.9).contains(&((p - a).xy().norm())));
    // Every sensor seen in (nearly) every window: 4 flashes and 4 hits a window.
    let per_window = run.hits.len() as f64 / run.windows.len() as f64;
    assert!(per_window > 3.9, "{per_window} hits a window");
}

/// The software model and the rust-hdl simulation of the real top level give the same bytes.
/// One leg, 55 ms (six sync flashes and their sweeps on four sensors, and a STATUS frame):
/// the rust-hdl simulation steps every one of the 2.75 million clock cycles (~40 s here).
#[test]
fn software_model_and_gateware_simulation_give_identical_bytes() {
    let mut scene = Scene::paper();
    scene.swivel.legs = Some(vec!["l3".into()]);
    let mut opts = SimOptions {
        duration: Some(0.055),
        seed: Some(21),
        gateware: true,
        ..Default::default()
    };
    let hdl = simulate(&scene, &opts).unwrap();
    opts.gateware = false;
    let model = simulate(&scene, &opts).unwrap();
    let (a, b) = (&hdl.recordings[0].1, &model.recordings[0].1);
    let d = common::decode(a);
    assert_eq!(d.stats.bad_frames(), 0);
    assert!(d.flashes.len() >= 5, "{} flashes", d.flashes.len());
    assert_eq!(d.stats.pulses as usize, model.runs[0].pulses.len());
    assert!(
        a == b,
        "gateware simulation and software model differ ({} vs {} bytes)",
        a.len(),
        b.len()
    );
}

#[test]
fn every_shipped_swivel_scene_decodes_cleanly_in_ideal_light() {
    for (name, text) in Scene::shipped() {
        let mut scene = Scene::from_toml_str(text).unwrap().ideal_light();
        if scene.free.is_some() {
            continue; // a free object turns sensors away: the host decoder's test covers it
        }
        scene.sensors.edge_jitter = 0.0;
        let stations = scene.stations.len();
        let ex = run(&scene, 1.0, 9);
        for ((leg, bytes), truth) in ex.recordings.iter().zip(&ex.runs) {
            let d = common::decode(bytes);
            assert_eq!(d.stats.bad_frames(), 0, "{name} {leg}");
            assert_eq!(d.flashes.len(), stations * truth.windows.len(), "{name} {leg}");
            let hits = sorted(d.hits(d.window_ticks(stations)));
            assert_eq!(hits.len(), truth.hits.len(), "{name} {leg}");
            assert!(!hits.is_empty(), "{name} {leg}: no hits");
            for (h, t) in hits.iter().zip(&sorted_truth(&truth.hits)) {
                assert!((h.angle - t.angle).abs() < QUANTISATION, "{name} {leg}");
            }
        }
    }
}

#[test]
fn the_swivel_point_stays_put_unless_the_cap_has_play() {
    let mut scene = Scene::paper();
    let ex = run(&scene, 1.0, 2);
    for (run, rt) in ex.runs.iter().zip(&ex.truth.runs) {
        for w in &run.windows {
            let d = w.swivel_c.distance(&rt.anchor.unwrap());
            assert!(d < 1e-12);
        }
        assert_eq!(rt.anchor, Some(rt.anchor_by_station[0]));
    }
    scene.swivel.anchor_play = 0.0005;
    scene.swivel.rest = 0.0;
    let ex = run(&scene, 3.0, 2);
    let rt = &ex.truth.runs[0];
    let r = *ex.truth.lighthouse.rotation.matrix();
    let centre = nalgebra::Vector3::from(rt.anchor_by_station[0]);
    let mut spread: f64 = 0.0;
    for w in &ex.runs[0].windows {
        let off = nalgebra::Vector3::from(w.swivel_c) - centre;
        // On a horizontal circle of radius `anchor_play` about the anchor.
        assert!((off.norm() - 0.0005).abs() < 1e-12);
        assert!((r.transpose() * off).z.abs() < 1e-12);
        spread = spread.max(off.norm());
    }
    assert!(spread > 0.0);
}

#[test]
fn hits_csv_has_one_row_per_hit() {
    let ex = run(&Scene::paper(), 0.5, 1);
    let dir = tempfile::tempdir().unwrap();
    ex.write_hits(dir.path()).unwrap();
    for run in &ex.runs {
        let text = std::fs::read_to_string(dir.path().join(format!("swivel-{}.hits.csv", run.leg))).unwrap();
        assert_eq!(text.lines().count(), run.hits.len() + 1);
        let second: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(second.len(), 12);
        assert!((second[4].parse::<f64>().unwrap() - run.hits[0].angle).abs() < 1e-11);
        assert!((second[9].parse::<f64>().unwrap() - run.hits[0].distorted).abs() < 1e-11);
    }
}

#[test]
fn bad_options_are_errors_not_panics() {
    let scene = Scene::paper();
    for d in [-1.0, 0.0, f64::NAN, 1e9] {
        let e = simulate(
            &scene,
            &SimOptions {
                duration: Some(d),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("duration"), "{e}");
    }
    let mut s = Scene::paper();
    s.gateware.baud = 3;
    assert!(simulate(&s, &SimOptions::default())
        .unwrap_err()
        .to_string()
        .contains("baud"));
    // A recording too short for one window holds STATUS frames only, and decodes cleanly.
    let ex = simulate(
        &scene,
        &SimOptions {
            duration: Some(0.004),
            ..Default::default()
        },
    )
    .unwrap();
    let (_, stats) = lighthouse_wire::decode_all(&ex.recordings[0].1);
    assert_eq!((stats.bad_frames(), stats.pulses), (0, 0));
    assert!(stats.statuses >= 1);
}

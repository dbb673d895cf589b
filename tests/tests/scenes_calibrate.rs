//! Issue 5's acceptance on the simulator's own scenes: the shipped paper, wide and six-sensor
//! experiments, simulated, decoded and calibrated with the default options, give every
//! sensor-to-leg distance within 0.15 mm of the simulator's truth, and validate (the swivel
//! point's σ) like the true positions do.

use lighthouse::calibrate::{calibrate_decoded, Calibration, Options};
use lighthouse::validate::{self, validate_decoded};
use lighthouse_decode::{decode_recording, Decoded};
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::rig::FrameSpec;
use lighthouse_sim::{recording_name, simulate, Experiment, Scene, SimOptions, Truth};

fn shipped(name: &str) -> Scene {
    let (_, text) = Scene::shipped().into_iter().find(|(n, _)| *n == name).unwrap();
    Scene::from_toml_str(text).unwrap()
}

fn experiment(scene: &Scene) -> (Experiment, Vec<(String, Decoded)>) {
    let opts = SimOptions {
        seed: None,
        turns: None,
        duration: None,
        gateware: false,
        progress: false,
    };
    let ex = simulate(scene, &opts).unwrap();
    let decoded = ex
        .recordings
        .iter()
        .map(|(l, b)| (l.clone(), decode_recording(b)))
        .collect();
    (ex, decoded)
}

/// The user's frame file with the simulator's true positions in place of the design.
fn true_frame(frame: &FrameSpec, truth: &Truth) -> FrameSpec {
    let mut f = frame.clone();
    for s in &mut f.sensors {
        s.position = truth
            .sensors
            .iter()
            .find(|t| t.channel == s.channel)
            .unwrap()
            .position;
    }
    for l in &mut f.legs {
        l.position = truth.legs.iter().find(|t| t.name == l.name).unwrap().position;
    }
    f
}

fn dist(a: &Point<B>, b: &Point<B>) -> f64 {
    ((a.x() - b.x()).powi(2) + (a.y() - b.y()).powi(2) + (a.z() - b.z()).powi(2)).sqrt()
}

/// Largest error of a sensor-to-leg distance of `frame` against `truth` (matched by channel
/// and name).
fn worst_distance_error(frame: &FrameSpec, truth: &FrameSpec) -> f64 {
    let mut worst = 0.0f64;
    for (s, st) in frame.sensors.iter().zip(&truth.sensors) {
        for (l, lt) in frame.legs.iter().zip(&truth.legs) {
            worst = worst.max((dist(&s.position, &l.position) - dist(&st.position, &lt.position)).abs());
        }
    }
    worst
}

fn check(name: &str) {
    let scene = shipped(name);
    let (ex, decoded) = experiment(&scene);
    for (leg, d) in &decoded {
        assert_eq!(d.stats.bad_frames(), 0, "{name} {leg}");
    }
    let files: Vec<String> = decoded.iter().map(|(l, _)| recording_name(l)).collect();
    let runs: Vec<(&str, &Decoded, Option<&str>)> = decoded
        .iter()
        .zip(&files)
        .map(|((l, d), f)| (l.as_str(), d, Some(f.as_str())))
        .collect();
    let cal: Calibration = calibrate_decoded(&ex.frame, &runs, &Options::default(), &mut |_| {}).unwrap();
    assert!(cal.bundle.refined, "{name}: {:?}", cal.bundle.reason);
    let truth = true_frame(&ex.frame, &ex.truth);
    let worst = worst_distance_error(&cal.frame, &truth);

    let mut design = ex.frame.clone();
    for s in &mut design.sensors {
        s.position = s.design.unwrap_or(s.position);
    }
    let worst_design = worst_distance_error(&design, &truth);

    let vruns: Vec<(&str, &Decoded)> = decoded.iter().map(|(l, d)| (l.as_str(), d)).collect();
    let vopts = validate::Options::default();
    let v_cal = validate_decoded(&cal.frame, &vruns, &vopts).unwrap();
    let v_true = validate_decoded(&truth, &vruns, &vopts).unwrap();
    let v_design = validate_decoded(&design, &vruns, &vopts).unwrap();
    eprintln!(
        "{name}: worst sensor-to-leg error {:.3} mm calibrated, {:.3} mm design",
        worst * 1e3,
        worst_design * 1e3
    );
    for ((c, t), d) in v_cal.legs.iter().zip(&v_true.legs).zip(&v_design.legs) {
        eprintln!(
            "{name} {}: σ calibrated {:.1} µm, true {:.1} µm, design {:.1} µm",
            c.name,
            c.measured.sigma * 1e6,
            t.measured.sigma * 1e6,
            d.measured.sigma * 1e6
        );
        assert!(
            c.measured.sigma <= 1.15 * t.measured.sigma,
            "{name} leg {}: σ calibrated {:.1} µm > 1.15 × σ true {:.1} µm",
            c.name,
            c.measured.sigma * 1e6,
            t.measured.sigma * 1e6
        );
    }
    assert!(
        worst < 0.15e-3,
        "{name}: worst sensor-to-leg error {:.3} mm",
        worst * 1e3
    );
    assert!(
        worst_design > 3.0 * worst,
        "{name}: the design is not worse than the calibration"
    );
}

#[test]
fn paper_scene() {
    check("paper");
}

#[test]
fn wide_scene() {
    check("wide");
}

#[test]
fn six_sensor_scene() {
    check("six");
}

/// Issue 12: `calibrate` and `validate` keep working on one station of a two-station session.
/// The two-stations scene is the paper's experiment under real light (flicker, late rises,
/// lost flashes, wandering rotors) seen by two stations in A/B mode. Each station alone must
/// calibrate the frame as the one-station scenes do and validate like the true positions.
///
/// The shipped scene also has station B see sensor s3 1 mrad off. With four sensors nothing
/// can single that sensor out (`geometry::consistency` needs five), and its offset changes the
/// frame's apparent size, so each pose's depth, by ~1 % at 2.2 m: station B's swivel points
/// then scatter by millimetres, with the true positions as with the calibrated ones. That case
/// is checked for what it is (the calibration's distances still hold; the spread is that of
/// the true positions), and the same scene without the bias for station B's own accuracy.
/// Per station: the slot, the worst sensor-to-leg error, and per leg (σ calibrated, σ true).
type PerStation = Vec<(lighthouse_lh1::Slot, f64, Vec<(f64, f64)>)>;

fn one_station_at_a_time(scene: &Scene) -> PerStation {
    let (ex, decoded) = experiment(scene);
    let truth = true_frame(&ex.frame, &ex.truth);
    let runs: Vec<(&str, &Decoded, Option<&str>)> =
        decoded.iter().map(|(l, d)| (l.as_str(), d, None)).collect();
    let vruns: Vec<(&str, &Decoded)> = decoded.iter().map(|(l, d)| (l.as_str(), d)).collect();
    let mut out = Vec::new();
    for slot in lighthouse_lh1::Slot::BOTH {
        let mut opts = Options::default();
        opts.samples.slot = Some(slot);
        let cal = calibrate_decoded(&ex.frame, &runs, &opts, &mut |_| {}).unwrap();
        let mut vopts = validate::Options::default();
        vopts.samples.slot = Some(slot);
        let v_cal = validate_decoded(&cal.frame, &vruns, &vopts).unwrap();
        let v_true = validate_decoded(&truth, &vruns, &vopts).unwrap();
        let worst = worst_distance_error(&cal.frame, &truth);
        eprintln!(
            "{} slot {slot}: worst sensor-to-leg error {:.3} mm, bundle adjustment kept: {}",
            scene.name,
            worst * 1e3,
            cal.bundle.refined
        );
        let mut sigmas = Vec::new();
        for (c, t) in v_cal.legs.iter().zip(&v_true.legs) {
            assert_eq!(c.station, slot);
            assert_eq!(t.station, slot);
            eprintln!(
                "{} slot {slot} {}: σ calibrated {:.1} µm, true {:.1} µm",
                scene.name,
                c.name,
                c.measured.sigma * 1e6,
                t.measured.sigma * 1e6
            );
            sigmas.push((c.measured.sigma, t.measured.sigma));
        }
        out.push((slot, worst, sigmas));
    }
    out
}

#[test]
fn two_stations_scene_one_station_at_a_time() {
    let scene = shipped("two-stations");
    assert!(
        !scene.sensors.bias.is_empty(),
        "the shipped scene has its biased sensor"
    );
    let biased_slots: Vec<usize> = scene.sensors.bias.iter().map(|b| b.station).collect();
    for (slot, worst, sigmas) in one_station_at_a_time(&scene) {
        assert!(
            worst < 0.15e-3,
            "slot {slot}: worst sensor-to-leg error {:.3} mm",
            worst * 1e3
        );
        for (cal, truth) in sigmas {
            assert!(
                cal.is_finite() && cal <= 1.15 * truth,
                "slot {slot}: σ {cal} vs true {truth}"
            );
            if biased_slots.contains(&slot.index()) {
                assert!(
                    truth > 1e-3,
                    "slot {slot}: the biased sensor should show ({truth})"
                );
            } else {
                assert!(truth < 0.2e-3, "slot {slot}: σ true {truth}");
            }
        }
    }
    let mut unbiased = scene.clone();
    unbiased.sensors.bias.clear();
    unbiased.name = "two-stations without the bias".into();
    for (slot, worst, sigmas) in one_station_at_a_time(&unbiased) {
        assert!(
            worst < 0.15e-3,
            "slot {slot}: worst sensor-to-leg error {:.3} mm",
            worst * 1e3
        );
        for (cal, truth) in sigmas {
            assert!(
                cal <= 1.15 * truth && truth < 0.2e-3,
                "slot {slot}: σ {cal} vs true {truth}"
            );
        }
    }
}

//! The joint pose of one instant's angles from one or two stations.

use super::ekf::{mean, nees};
use crate::track::joint::*;
use crate::track::synthetic::{self, Noise};
use crate::track::{Observation, Station};

/// The first A/B cycle of the static scene (four windows, both stations, both axes).
fn cycle(noise: &Noise) -> (synthetic::Scene, Vec<Observation>) {
    let scene = synthetic::static_scene();
    let obs = synthetic::sweep(&scene, noise, 0, 4);
    (scene, obs)
}

/// Exact angles give the true pose from a closed-form start (station 0's), to 1e-9.
#[test]
fn recovers_the_truth_from_exact_angles() {
    let mut noise = Noise::plain(1);
    noise.angle_sigma = 0.0;
    let (scene, obs) = cycle(&noise);
    let truth = scene.path.centre;
    let start = closed_form_pose(&scene.object, &scene.stations, 0, &obs).unwrap();
    let (p0, r0) = start.error_to(&truth);
    let s = joint_pose(
        &scene.object,
        &scene.stations,
        &obs,
        &start,
        &JointOptions::default(),
    )
    .unwrap();
    let (p, r) = s.pose.error_to(&truth);
    println!(
        "exact angles, {} of both stations: start {:.2e} m / {:.2e} rad off, joint pose {p:.1e} m / {r:.1e} rad, rms {:.1e}, {} iterations",
        obs.len(),
        p0,
        r0,
        s.rms,
        s.iterations
    );
    assert!(p < 1e-9 && r < 1e-9);
    assert!(s.rejected.is_empty());
    assert_eq!(s.used, obs.len());
    assert!(s.rms_per_station.iter().all(|r| r.unwrap() < 1e-9));
}

/// With 30 µrad of noise, over 200 cycles: the error is as the covariance says (NEES ≈ 6),
/// nothing is rejected, and the two stations together beat either alone in depth.
#[test]
fn noisy_angles_give_errors_the_covariance_predicts() {
    let mut all = Vec::new();
    let (mut joint, mut single) = (Vec::new(), Vec::new());
    let mut rejected = 0;
    let options = JointOptions {
        sigma: 30e-6,
        ..JointOptions::default()
    };
    for seed in 0..200 {
        let (scene, obs) = cycle(&Noise::plain(1000 + seed));
        let truth = scene.path.centre;
        let start = closed_form_pose(&scene.object, &scene.stations, 0, &obs).unwrap();
        let s = joint_pose(&scene.object, &scene.stations, &obs, &start, &options).unwrap();
        rejected += s.rejected.len();
        all.push(nees(&s.pose, &s.covariance, &truth));
        joint.push(s.pose.error_to(&truth).0);
        let only: Vec<Observation> = obs.iter().filter(|o| o.station == 0).copied().collect();
        let one = joint_pose(&scene.object, &scene.stations, &only, &start, &options).unwrap();
        single.push(one.pose.error_to(&truth).0);
    }
    let (m, j, o) = (mean(&all), super::rms(&joint), super::rms(&single));
    println!(
        "200 static cycles, 30 µrad: NEES {m:.2}, position error {:.3} mm with both stations, {:.3} mm with station 0 alone; {rejected} angles rejected",
        j * 1e3,
        o * 1e3
    );
    assert!((4.5..7.5).contains(&m), "{m}");
    assert!(j < 0.5 * o);
    // A 5-scale rejection of Gaussian residuals drops almost nothing.
    assert!(rejected < 20, "{rejected}");
}

/// A sensor that station 1 sees 1 mrad off is rejected (both its angles, nothing else), and the
/// pose is as good as without it.
#[test]
fn rejects_a_grossly_wrong_sensor() {
    let (bs, bj) = (1, 3);
    let mut worst: f64 = 0.0;
    for seed in 0..50 {
        let mut noise = Noise::plain(2000 + seed);
        noise.biased = Some((bs, bj, 1e-3));
        let (scene, obs) = cycle(&noise);
        let truth = scene.path.centre;
        // The closed form of station 1, which sees the bad sensor, as the start.
        let start = closed_form_pose(&scene.object, &scene.stations, 1, &obs).unwrap();
        let s = joint_pose(
            &scene.object,
            &scene.stations,
            &obs,
            &start,
            &JointOptions::default(),
        )
        .unwrap();
        let bad: Vec<usize> = (0..obs.len())
            .filter(|&i| obs[i].station == bs && obs[i].sensor == bj)
            .collect();
        assert!(!bad.is_empty());
        assert_eq!(s.rejected, bad, "seed {seed}");
        let clean: Vec<Observation> = obs
            .iter()
            .enumerate()
            .filter(|(i, _)| !bad.contains(i))
            .map(|(_, o)| *o)
            .collect();
        let c = joint_pose(
            &scene.object,
            &scene.stations,
            &clean,
            &start,
            &JointOptions::default(),
        )
        .unwrap();
        let (dp, dr) = s.pose.error_to(&c.pose);
        // The same pose, to the solver's tolerance.
        assert!(dp < 1e-7 && dr < 1e-7, "{dp} {dr}");
        worst = worst.max(s.pose.error_to(&truth).0);
        if seed == 0 {
            println!(
                "1 mrad sensor: rejected {:?} (station {bs}, sensor {bj}); rms {:.1} µrad; error {:.3} mm",
                s.rejected,
                s.rms * 1e6,
                s.pose.error_to(&truth).0 * 1e3
            );
        }
    }
    assert!(worst < 1e-3);
}

/// With one station the joint pose is the single-station refinement with the calibration
/// forward: on exact angles it is the truth, as is `pose::solve` on corrected angles.
#[test]
fn one_station_is_the_calibrated_single_station_refinement() {
    let mut noise = Noise::plain(3);
    noise.angle_sigma = 0.0;
    let (scene, obs) = cycle(&noise);
    let only: Vec<Observation> = obs.iter().filter(|o| o.station == 1).copied().collect();
    let start = closed_form_pose(&scene.object, &scene.stations, 1, &only).unwrap();
    let truth = scene.path.centre;
    assert!(start.error_to(&truth).0 < 1e-9);
    // From a start 5 mm and 10 mrad off.
    let off = crate::frames::BToW::new(
        start.rotation
            * crate::frames::Rotation::from(nalgebra::Rotation3::new(nalgebra::Vector3::new(
                0.01, 0.0, -0.005,
            ))),
        start.translation + nalgebra::Vector3::new(0.005, 0.0, 0.003),
    );
    let s = joint_pose(
        &scene.object,
        &scene.stations,
        &only,
        &off,
        &JointOptions::default(),
    )
    .unwrap();
    let (p, r) = s.pose.error_to(&truth);
    assert!(p < 1e-9 && r < 1e-9, "{p} {r}");
    assert_eq!(s.rms_per_station[0], None);
}

#[test]
fn bad_inputs_are_errors() {
    let (scene, obs) = cycle(&Noise::plain(4));
    let start = scene.path.centre;
    let o = JointOptions::default();
    assert_eq!(
        joint_pose(&scene.object, &scene.stations, &obs[..5], &start, &o),
        Err(JointError::TooFewAngles(5))
    );
    let mut bad = obs.clone();
    bad[0].station = 7;
    assert_eq!(
        joint_pose(&scene.object, &scene.stations, &bad, &start, &o),
        Err(JointError::UnknownStation(7))
    );
    let mut bad = obs.clone();
    bad[0].sensor = 70;
    assert_eq!(
        joint_pose(&scene.object, &scene.stations, &bad, &start, &o),
        Err(JointError::UnknownSensor(70))
    );
    let mut bad = obs.clone();
    bad[1].angle = f64::INFINITY;
    assert_eq!(
        joint_pose(&scene.object, &scene.stations, &bad, &start, &o),
        Err(JointError::NotFinite)
    );
    // Only θ angles of one station: the pose is not determined.
    let theta: Vec<Observation> = obs.iter().filter(|o| o.window == 0).copied().collect();
    assert!(theta.len() >= 6);
    assert_eq!(
        joint_pose(&scene.object, &scene.stations, &theta, &start, &o),
        Err(JointError::Singular)
    );
    let behind = crate::frames::BToW::new(start.rotation, -start.translation);
    assert_eq!(
        joint_pose(&scene.object, &scene.stations, &obs, &behind, &o),
        Err(JointError::Behind)
    );
    let _ = Station::reference(None);
}

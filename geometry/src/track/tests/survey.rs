//! Solving station 1's pose in station 0's frame from a known object, static and moving; and
//! the filter with the solved stations.

use super::ekf::{mean, run};
use super::rms;
use crate::track::ekf::{EkfOptions, MotionModel};
use crate::track::survey::*;
use crate::track::synthetic::{self, Noise, Scene};
use crate::track::{Observation, Station};
use std::time::Instant;

fn fcal(scene: &Scene) -> [Option<lighthouse_lh1::Fcal>; 2] {
    [scene.stations[0].fcal, scene.stations[1].fcal]
}

/// Position (m) and rotation (rad) error of a solved station against the truth, and the
/// Mahalanobis distance of the error under the reported covariance.
fn station_error(solved: &SurveySolution, truth: &Station) -> (f64, f64, f64) {
    let s = &solved.station;
    let dp = truth.pose.origin() - s.pose.origin();
    let dr = crate::so3::log((s.pose.rotation.inverse() * truth.pose.rotation).matrix());
    let e = nalgebra::Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
    let m = (e.transpose() * solved.covariance.cholesky().unwrap().inverse() * e)[0];
    (dp.norm(), dr.norm(), m.sqrt())
}

fn report(name: &str, s: &SurveySolution, truth: &Station, seconds: f64) -> (f64, f64) {
    let (p, r, m) = station_error(s, truth);
    let (sp, sr) = (
        s.covariance.fixed_view::<3, 3>(0, 0).trace().sqrt(),
        s.covariance.fixed_view::<3, 3>(3, 3).trace().sqrt(),
    );
    let (p0, r0, _) = station_error(
        &SurveySolution {
            station: s.start,
            ..s.clone()
        },
        truth,
    );
    println!(
        "{name}: station 1 off by {:.3} mm, {:.5}° (reported σ {:.3} mm, {:.5}°; {:.1}σ); start {:.1} mm, {:.3}°; rms {:.1} / {:.1} µrad; {} samples, {} angles, {} rejected; {} iterations, {:.0} ms",
        p * 1e3,
        r.to_degrees(),
        sp * 1e3,
        sr.to_degrees(),
        m,
        p0 * 1e3,
        r0.to_degrees(),
        s.rms[0] * 1e6,
        s.rms[1] * 1e6,
        s.samples.len(),
        s.used,
        s.rejected.len(),
        s.iterations,
        seconds * 1e3
    );
    (p, r)
}

fn solve(scene: &Scene, obs: &[Observation], options: &SurveyOptions) -> (SurveySolution, f64) {
    let t = Instant::now();
    let s = solve_stations(&scene.object, fcal(scene), obs, options).unwrap();
    (s, t.elapsed().as_secs_f64())
}

/// A static object for 30 s (one pose): station 1 to well under a millimetre and 0.01°. (A
/// tracker-sized object at 2.3 m pins station 1's rotation to ~0.02° in 5 s, ~0.005° in 30 s:
/// the station sits on an arc about the object whose position along it is the object's tilt
/// as station 1 sees it, times 2.4 m.)
#[test]
fn static_object_gives_the_station_pose() {
    let scene = synthetic::static_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(7), 0, 3600);
    let options = SurveyOptions {
        motion: Motion::Static,
        sigma: 30e-6,
        ..SurveyOptions::default()
    };
    let (s, secs) = solve(&scene, &obs, &options);
    let (p, r) = report("static, 30 s", &s, &scene.stations[1], secs);
    assert!(p < 0.5e-3 && r < 0.01f64.to_radians(), "{p} {r}");
    assert_eq!(s.samples.len(), 1);
    assert!(s.rejected.is_empty());
    // The object's pose too.
    let (dp, dr) = s.samples[0].pose.error_to(&scene.path.centre);
    assert!(dp < 0.2e-3 && dr < 1e-3, "{dp} {dr}");
}

/// A hand-held object moving at ~0.5 m/s and ~90°/s for 20 s (600 samples of one A/B cycle,
/// each with its rates, tied by the motion prior): station 1 to under a millimetre and 0.01°,
/// the object's poses to a tenth of a millimetre. Without the rates (each angle at the pose of
/// its cycle) the motion goes into the station pose.
#[test]
fn moving_object_gives_the_station_pose() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(8), 0, 2400);
    let options = SurveyOptions {
        sigma: 30e-6,
        ..SurveyOptions::default()
    };
    let (s, secs) = solve(&scene, &obs, &options);
    let (p, r) = report(
        "moving, 20 s, pose and rates per cycle",
        &s,
        &scene.stations[1],
        secs,
    );
    assert!(p < 0.5e-3 && r < 0.01f64.to_radians(), "{p} {r}");
    assert_eq!(s.samples.len(), 600);
    // The samples' poses and rates follow the path.
    let (mut ep, mut er, mut ev) = (Vec::new(), Vec::new(), Vec::new());
    for x in &s.samples {
        let (dp, dr) = x.pose.error_to(&scene.path.pose(x.time));
        ep.push(dp);
        er.push(dr);
        ev.push((x.velocity - scene.path.rates(x.time).0).norm());
    }
    println!(
        "  object poses {:.3} mm, {:.4}° RMS, velocities {:.1} mm/s RMS",
        rms(&ep) * 1e3,
        rms(&er).to_degrees(),
        rms(&ev) * 1e3
    );
    assert!(rms(&ep) < 0.2e-3);
    // The first 10 s with a pose per cycle and no rates.
    let nearest = SurveyOptions {
        motion: Motion::NearestPose,
        ..options
    };
    let half: Vec<Observation> = obs.iter().filter(|o| o.window < 1200).copied().collect();
    let (n, secs) = solve(&scene, &half, &nearest);
    let (pn, rn) = report(
        "moving, 10 s, nearest pose per cycle (no rates)",
        &n,
        &scene.stations[1],
        secs,
    );
    assert!(
        pn > 10.0 * p && rn > 10.0 * r,
        "the rates should matter: {pn} {rn}"
    );
}

/// The motion prior's densities: the station's error against them (`--ignored --nocapture`).
#[test]
#[ignore]
fn prior_tuning() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(8), 0, 1200);
    for (q, w) in [(3.0, 30.0), (30.0, 300.0), (300.0, 3000.0), (3000.0, 30000.0)] {
        let options = SurveyOptions {
            sigma: 30e-6,
            jerk_psd: q,
            angular_jerk_psd: w,
            ..SurveyOptions::default()
        };
        let (s, secs) = solve(&scene, &obs, &options);
        report(
            &format!("10 s, jerk {q}, angular jerk {w}"),
            &s,
            &scene.stations[1],
            secs,
        );
    }
}

/// A sensor that station 1 sees 1 mrad off is rejected by the survey, which stays accurate.
#[test]
fn the_survey_rejects_a_biased_sensor() {
    let scene = synthetic::moving_scene();
    let mut noise = Noise::plain(9);
    noise.biased = Some((1, 3, 1e-3));
    let obs = synthetic::sweep(&scene, &noise, 0, 600);
    let (s, secs) = solve(&scene, &obs, &SurveyOptions::default());
    let (p, r) = report("moving, 5 s, a 1 mrad sensor", &s, &scene.stations[1], secs);
    let bad = obs.iter().filter(|o| o.station == 1 && o.sensor == 3).count();
    let caught = s
        .rejected
        .iter()
        .filter(|&&i| obs[i].station == 1 && obs[i].sensor == 3)
        .count();
    println!(
        "  rejected {caught} of the bad sensor's {bad} angles, {} others",
        s.rejected.len() - caught
    );
    assert!(caught as f64 > 0.95 * bad as f64);
    assert!(((s.rejected.len() - caught) as f64) < 0.01 * obs.len() as f64);
    assert!(p < 1e-3 && r < 0.01f64.to_radians(), "{p} {r}");
}

/// The filter with the stations solved from the same recording tracks nearly as well as with
/// the true stations (the acceptance bound: 1.5×).
#[test]
fn tracking_with_solved_stations() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(8), 0, 1200);
    let (s, _) = solve(&scene, &obs, &SurveyOptions::default());
    let mut solved = scene.clone();
    solved.stations[1] = s.station;
    let o = EkfOptions {
        model: MotionModel::ConstantAcceleration,
        ..EkfOptions::default()
    };
    let t = run(&scene, &obs, o, 0.5);
    let u = run(&solved, &obs, o, 0.5);
    // Compare with the truth of the original scene (W is station 0's frame in both).
    let (pt, rt) = (rms(&t.position), rms(&t.rotation));
    let (pu, ru) = (rms(&u.position), rms(&u.rotation));
    println!(
        "EKF with true stations {:.3} mm, {:.4}°; with solved stations {:.3} mm, {:.4}° ({:.2}×, {:.2}×); NEES {:.2} / {:.2}",
        pt * 1e3,
        rt.to_degrees(),
        pu * 1e3,
        ru.to_degrees(),
        pu / pt,
        ru / rt,
        mean(&t.nees),
        mean(&u.nees)
    );
    assert!(pu < 1.5 * pt && ru < 1.5 * rt);
}

/// A thousand samples stay fast: the elimination keeps a step linear in the samples.
#[test]
fn many_samples_stay_fast() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(10), 0, 4000);
    let (s, secs) = solve(&scene, &obs, &SurveyOptions::default());
    report("moving, 33 s, 1000 samples", &s, &scene.stations[1], secs);
    assert_eq!(s.samples.len(), 1000);
    // Generous for a debug-profile build on a shared machine; the figure is printed.
    assert!(secs < 20.0);
}

#[test]
fn bad_inputs_are_errors() {
    let scene = synthetic::static_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(11), 0, 8);
    let f = fcal(&scene);
    let o = SurveyOptions::default();
    let mut bad = obs.clone();
    bad[0].station = 2;
    assert_eq!(
        solve_stations(&scene.object, f, &bad, &o),
        Err(SurveyError::UnknownStation(2))
    );
    let mut bad = obs.clone();
    bad[0].sensor = 40;
    assert_eq!(
        solve_stations(&scene.object, f, &bad, &o),
        Err(SurveyError::UnknownSensor(40))
    );
    let mut bad = obs.clone();
    bad[0].angle = f64::NAN;
    assert_eq!(
        solve_stations(&scene.object, f, &bad, &o),
        Err(SurveyError::NotFinite)
    );
    // Station 0 only: nothing in common.
    let only: Vec<Observation> = obs.iter().filter(|o| o.station == 0).copied().collect();
    assert_eq!(
        solve_stations(&scene.object, f, &only, &o),
        Err(SurveyError::NoCommonSample)
    );
}

/// The station's covariance is honest: over 8 static 5-s recordings the squared Mahalanobis
/// distance of the error averages near its 6 degrees of freedom.
#[test]
fn the_station_covariance_is_consistent() {
    let scene = synthetic::static_scene();
    let mut m2 = Vec::new();
    for seed in 0..8 {
        let obs = synthetic::sweep(&scene, &Noise::plain(300 + seed), 0, 600);
        let options = SurveyOptions {
            motion: Motion::Static,
            sigma: 30e-6,
            ..SurveyOptions::default()
        };
        let (s, _) = solve(&scene, &obs, &options);
        m2.push(station_error(&s, &scene.stations[1]).2.powi(2));
    }
    let m = mean(&m2);
    println!("8 static 5-s recordings: mean squared Mahalanobis distance of station 1 {m:.2} (6 expected)");
    assert!((3.0..10.0).contains(&m), "{m}");
}

/// `paired`: an angle counts when its sensor's other axis from the same station is in an
/// adjacent window; and a still object's survey leaves out a sensor one station sees on one
/// axis only (its angles biased, as at the edge of a real station's view), so the object's
/// pose stays where the θ/φ pairs put it.
#[test]
fn one_axis_sensors_are_left_out() {
    use crate::track::paired;
    use lighthouse_lh1::Axis;
    let o = |window, station, sensor, axis| Observation {
        time: 0.0,
        window,
        station,
        sensor,
        axis,
        angle: 0.0,
    };
    let obs = [
        o(10, 0, 1, Axis::Theta),
        o(11, 0, 1, Axis::Phi),
        o(10, 0, 2, Axis::Theta), // φ only from station 1
        o(11, 1, 2, Axis::Phi),
        o(14, 0, 3, Axis::Theta), // its φ 4 windows on: not adjacent
        o(18, 0, 3, Axis::Phi),
        o(14, 0, 1, Axis::Theta), // the φ of window 11, 3 before
    ];
    assert_eq!(paired(&obs), [true, true, false, false, false, false, true]);

    let scene = synthetic::static_scene();
    let mut obs = synthetic::sweep(&scene, &Noise::plain(7), 0, 1200);
    // Sensor 2 seen by station 0 in θ only, 200 µrad off.
    obs.retain(|o| !(o.station == 0 && o.sensor == 2 && o.axis == Axis::Phi));
    for o in obs.iter_mut().filter(|o| o.station == 0 && o.sensor == 2) {
        o.angle += 200e-6;
    }
    let options = SurveyOptions {
        motion: Motion::Static,
        sigma: 30e-6,
        ..SurveyOptions::default()
    };
    let (s, _) = solve(&scene, &obs, &options);
    let one_axis = obs.iter().filter(|o| o.station == 0 && o.sensor == 2).count();
    assert!(s.unpaired >= one_axis, "{} {one_axis}", s.unpaired);
    let (dp, dr) = s.samples[0].pose.error_to(&scene.path.centre);
    assert!(dp < 0.2e-3 && dr < 1e-3, "{dp} {dr}");
}

//! The filter on the synthetic two-station recording: 8 sensors, ~0.5 m/s and ~90°/s, every
//! angle at its own sweep time, 30 µrad of angle noise (`synthetic`). `cargo test -p
//! lighthouse-geometry --lib track::tests::ekf -- --nocapture` prints the figures.

use super::rms;
use crate::frames::{BToW, Rotation};
use crate::track::ekf::*;
use crate::track::joint::{closed_form_pose, joint_pose, JointOptions};
use crate::track::synthetic::{self, Noise, Scene};
use crate::track::Observation;
use nalgebra::{Matrix6, Vector6};

/// The truth's error state against an estimate: `(p_true − p̂, log(R̂ᵀ·R_true))`.
pub(super) fn error_state(est: &BToW, truth: &BToW) -> Vector6<f64> {
    let dp = truth.translation - est.translation;
    let dr = crate::so3::log((est.rotation.inverse() * truth.rotation).matrix());
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

pub(super) fn nees(est: &BToW, cov: &Matrix6<f64>, truth: &BToW) -> f64 {
    let e = error_state(est, truth);
    let inv = cov.cholesky().expect("covariance positive definite").inverse();
    (e.transpose() * inv * e)[0]
}

pub(super) fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len().max(1) as f64
}

/// Errors of one filter run, sampled after every window once `settle` seconds have passed.
pub(super) struct Run {
    pub position: Vec<f64>,
    pub rotation: Vec<f64>,
    pub nees: Vec<f64>,
    pub accepted: usize,
    pub gated: usize,
    pub filter: Ekf,
}

/// The filter's start as a caller makes it: the closed-form pose of station 0's first θ/φ
/// window pair (moved into W), at the time of its last angle.
pub(super) fn closed_form_start(scene: &Scene, obs: &[Observation]) -> (f64, BToW) {
    let first: Vec<Observation> = obs.iter().filter(|o| o.window < 2).copied().collect();
    let pose = closed_form_pose(&scene.object, &scene.stations, 0, &first).expect("closed form");
    (first.last().unwrap().time, pose)
}

pub(super) fn run(scene: &Scene, obs: &[Observation], options: EkfOptions, settle: f64) -> Run {
    run_with(scene, obs, options, settle, false)
}

/// [`run`], angle by angle or (`by_window`) window by window.
pub(super) fn run_with(
    scene: &Scene,
    obs: &[Observation],
    options: EkfOptions,
    settle: f64,
    by_window: bool,
) -> Run {
    let (t0, start) = closed_form_start(scene, obs);
    let mut f = Ekf::new(&scene.object, &scene.stations, options);
    f.initialise(t0, &start, None);
    let mut out = Run {
        position: Vec::new(),
        rotation: Vec::new(),
        nees: Vec::new(),
        accepted: 0,
        gated: 0,
        filter: f.clone(),
    };
    for w in obs.chunk_by(|a, b| a.window == b.window) {
        if by_window {
            let w: Vec<Observation> = w.iter().filter(|o| o.time >= t0).copied().collect();
            let u = f.update_window(&w);
            assert_eq!(u.skipped, 0);
            out.accepted += u.accepted;
            out.gated += u.gated + u.outliers;
        } else {
            for o in w.iter().filter(|o| o.time >= t0) {
                match f.update(o) {
                    Update::Accepted { .. } => out.accepted += 1,
                    Update::Gated { .. } => out.gated += 1,
                    Update::Skipped(s) => panic!("{s:?}"),
                }
            }
        }
        if f.time() - t0 >= settle {
            let truth = scene.path.pose(f.time());
            let (dp, dr) = f.pose().error_to(&truth);
            out.position.push(dp);
            out.rotation.push(dr);
            out.nees.push(nees(&f.pose(), &f.pose_covariance(), &truth));
        }
    }
    out.filter = f;
    out
}

/// No filter: one pose per group of windows (`per` windows of one station, or a whole A/B
/// cycle), its angles taken as simultaneous, against the truth at their mean time.
fn unfiltered(scene: &Scene, obs: &[Observation], per: u64, settle: f64) -> (Vec<f64>, Vec<f64>) {
    let (t0, start) = closed_form_start(scene, obs);
    let mut pose = start;
    let (mut ep, mut er) = (Vec::new(), Vec::new());
    for g in obs.chunk_by(|a, b| a.window / per == b.window / per) {
        let Ok(s) = joint_pose(&scene.object, &scene.stations, g, &pose, &JointOptions::default()) else {
            continue;
        };
        pose = s.pose;
        let t = g.iter().map(|o| o.time).sum::<f64>() / g.len() as f64;
        if t - t0 >= settle {
            let (dp, dr) = s.pose.error_to(&scene.path.pose(t));
            ep.push(dp);
            er.push(dr);
        }
    }
    (ep, er)
}

fn options(model: MotionModel) -> EkfOptions {
    // The simulation's noise: 30 µrad per angle, no common-mode error.
    EkfOptions {
        model,
        angle_sigma: 30e-6,
        window_sigma: 0.0,
        ..EkfOptions::default()
    }
}

/// From a closed-form start the filter converges within a fraction of a second and then tracks
/// the moving object well below a millimetre; the per-window-pair poses (θ and φ of one
/// station, 8.33 ms apart, taken as simultaneous) and the per-cycle joint poses of both
/// stations are far worse.
#[test]
fn tracks_the_moving_object_below_a_millimetre() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(5), 0, 1200);
    let settle = 0.5;
    let (pp, pr) = unfiltered(&scene, &obs, 2, settle);
    let (cp, cr) = unfiltered(&scene, &obs, 4, settle);
    println!(
        "10 s, {} angles; no filter, per window pair: position {:.3} mm, rotation {:.4}° RMS; per A/B cycle (joint): {:.3} mm, {:.4}°",
        obs.len(),
        rms(&pp) * 1e3,
        rms(&pr).to_degrees(),
        rms(&cp) * 1e3,
        rms(&cr).to_degrees()
    );
    for (model, max_p, max_r) in [
        (MotionModel::ConstantAcceleration, 0.3e-3, 0.12f64.to_radians()),
        (MotionModel::ConstantVelocity, 0.8e-3, 0.14f64.to_radians()),
    ] {
        let r = run(&scene, &obs, options(model), settle);
        let (p, q) = (rms(&r.position), rms(&r.rotation));
        println!(
            "{model:?}: position {:.3} mm RMS (max {:.3} mm), rotation {:.4}° RMS; {:.2}× / {:.2}× the per-window-pair error; NEES {:.2}; {} accepted, {} gated",
            p * 1e3,
            r.position.iter().fold(0.0f64, |m, x| m.max(*x)) * 1e3,
            q.to_degrees(),
            p / rms(&pp),
            q / rms(&pr),
            mean(&r.nees),
            r.accepted,
            r.gated
        );
        assert!(p < max_p && q < max_r, "{model:?}: {p} m, {q} rad");
        assert!(p < 0.7 * rms(&pp) && q < 0.7 * rms(&pr));
        assert_eq!(r.gated, 0);
        // Window by window: the same track (the screen drops nothing here).
        let w = run_with(&scene, &obs, options(model), settle, true);
        println!(
            "  window by window: position {:.3} mm, rotation {:.4}°, {} gated",
            rms(&w.position) * 1e3,
            rms(&w.rotation).to_degrees(),
            w.gated
        );
        assert!((rms(&w.position) - p).abs() < 0.05 * p && w.gated < 10);
        // Converged within the settling time: the worst error after it is still small.
        assert!(r.position.iter().all(|&e| e < 4.0 * max_p));
    }
}

/// NEES: over 16 independent noise streams the normalised estimation error squared of the
/// 6-D pose averages near its 6 degrees of freedom (a consistent filter) — neither
/// overconfident (≫ 6) nor needlessly pessimistic (≪ 6).
#[test]
fn nees_is_consistent_with_the_covariance() {
    let scene = synthetic::moving_scene();
    for model in [MotionModel::ConstantAcceleration, MotionModel::ConstantVelocity] {
        let mut all = Vec::new();
        let mut above = 0usize;
        for seed in 0..16 {
            let obs = synthetic::sweep(&scene, &Noise::plain(100 + seed), 0, 240);
            let r = run(&scene, &obs, options(model), 0.5);
            // The 99 % point of χ²(6).
            above += r.nees.iter().filter(|&&x| x > 16.81).count();
            all.extend(r.nees);
        }
        let m = mean(&all);
        let frac = above as f64 / all.len() as f64;
        println!(
            "{model:?}: mean NEES {m:.2} (6 expected) over {} samples, {:.1} % above χ²₆'s 99 % point",
            all.len(),
            frac * 100.0
        );
        assert!((3.0..9.0).contains(&m), "{model:?}: mean NEES {m}");
        assert!(frac < 0.05, "{model:?}: {frac}");
    }
}

/// With every window's angles shifted by one common error (35 µrad, a sync flash's), the
/// window state keeps the filter consistent; treating the same error as independent noise
/// believes each window eight times over.
#[test]
fn the_window_state_absorbs_common_mode_errors() {
    let scene = synthetic::moving_scene();
    let mut noise = Noise::plain(9);
    noise.window_sigma = 35e-6;
    let obs = synthetic::sweep(&scene, &noise, 0, 1200);
    let with = EkfOptions {
        window_sigma: 35e-6,
        ..options(MotionModel::ConstantAcceleration)
    };
    let without = EkfOptions {
        angle_sigma: (30e-6f64.powi(2) + 35e-6f64.powi(2)).sqrt(),
        ..options(MotionModel::ConstantAcceleration)
    };
    let a = run(&scene, &obs, with, 0.5);
    let b = run(&scene, &obs, without, 0.5);
    println!(
        "common mode 35 µrad: with the window state {:.3} mm, {:.4}°, NEES {:.2}; without {:.3} mm, {:.4}°, NEES {:.2}",
        rms(&a.position) * 1e3,
        rms(&a.rotation).to_degrees(),
        mean(&a.nees),
        rms(&b.position) * 1e3,
        rms(&b.rotation).to_degrees(),
        mean(&b.nees)
    );
    assert!(mean(&a.nees) < 9.0 && mean(&b.nees) > mean(&a.nees) * 1.5);
    assert!(rms(&a.position) <= rms(&b.position));
}

/// A sensor that station 1 sees 1 mrad off (both axes) is gated nearly every time, and the
/// count shows it; every other sensor's angles pass, and the track is as good as without it.
#[test]
fn gates_a_biased_sensor_and_counts_it() {
    let scene = synthetic::moving_scene();
    let (bs, bj) = (1, 3);
    let mut noise = Noise::plain(5);
    noise.biased = Some((bs, bj, 1e-3));
    let obs = synthetic::sweep(&scene, &noise, 0, 1200);
    // Realistic tuning: the defaults' 40 µrad against the simulation's 30, the 5σ gate.
    let o = EkfOptions {
        model: MotionModel::ConstantAcceleration,
        ..EkfOptions::default()
    };
    let r = run(&scene, &obs, o, 0.5);
    let f = &r.filter;
    let bad = f.gate_count(bs, bj);
    println!(
        "biased sensor {bj} from station {bs}: {} of {} angles gated ({:.1} %); position {:.3} mm, rotation {:.4}°",
        bad.gated,
        bad.gated + bad.accepted,
        bad.gated_fraction() * 100.0,
        rms(&r.position) * 1e3,
        rms(&r.rotation).to_degrees()
    );
    assert!(bad.gated_fraction() > 0.98, "{bad:?}");
    let mut worst = 0.0f64;
    for s in 0..2 {
        for j in 0..scene.object.len() {
            if (s, j) != (bs, bj) {
                let c = f.gate_count(s, j);
                assert!(c.accepted > 400, "{s} {j} {c:?}");
                worst = worst.max(c.gated_fraction());
            }
        }
    }
    println!(
        "worst gated fraction of the other sensors: {:.2} %",
        worst * 100.0
    );
    assert!(worst < 0.01);
    // The same sensor from station 0 is fine.
    assert!(f.gate_count(0, bj).gated_fraction() < 0.01);
    assert!(rms(&r.position) < 0.3e-3);
}

/// After two seconds without light the track is reported lost (silent); initialised again
/// from a closed-form pose of the first angles after the gap, it converges as before.
#[test]
fn reinitialises_after_a_gap() {
    let scene = synthetic::moving_scene();
    let noise = Noise::plain(5);
    let before = synthetic::sweep(&scene, &noise, 0, 480);
    let after = synthetic::sweep(&scene, &noise, 720, 480);
    let o = options(MotionModel::ConstantAcceleration);
    let criteria = LossCriteria::default();
    let (t0, start) = closed_form_start(&scene, &before);
    let mut f = Ekf::new(&scene.object, &scene.stations, o);
    assert_eq!(f.loss(0.0, &criteria), Some(Loss::NotInitialised));
    assert_eq!(f.update(&before[0]), Update::Skipped(Skip::NotInitialised));
    f.initialise(t0, &start, None);
    for ob in before.iter().filter(|o| o.time >= t0) {
        f.update(ob);
    }
    let end = f.time();
    assert_eq!(f.loss(end + 0.01, &criteria), None);
    // During the gap: first the uncertainty grows, then silence trips.
    let gap = after[0].time;
    let lost = f.loss(gap, &criteria);
    assert!(matches!(lost, Some(Loss::Silent(s)) if s > 1.9), "{lost:?}");
    let (_, cov) = f.pose_at(end + 0.15);
    assert!(cov.fixed_view::<3, 3>(0, 0).trace().sqrt() > 1e-3);
    // Without re-initialising, the stale track would gate the new angles (it extrapolates
    // two seconds of constant acceleration).
    let mut stale = f.clone();
    let gated = after[..40]
        .iter()
        .filter(|o| matches!(stale.update(o), Update::Gated { .. }))
        .count();
    println!("stale track after the gap: {gated} of 40 angles gated");
    // Start again from the first window pair after the gap.
    let first: Vec<Observation> = after.iter().filter(|o| o.window < 722).copied().collect();
    let pose = closed_form_pose(&scene.object, &scene.stations, 0, &first).unwrap();
    let t1 = first.last().unwrap().time;
    f.initialise(t1, &pose, None);
    assert_eq!(f.loss(t1, &criteria), None);
    let mut errors = Vec::new();
    for ob in after.iter().filter(|o| o.time >= t1) {
        f.update(ob);
        if f.time() - t1 > 0.5 {
            errors.push(f.pose().error_to(&scene.path.pose(f.time())).0);
        }
    }
    println!("after re-initialising: position {:.3} mm RMS", rms(&errors) * 1e3);
    assert!(rms(&errors) < 0.3e-3);
}

/// The filter is as good from a start 20 mm and 3° off (given as such in the covariance), and
/// its covariance stays symmetric and positive definite throughout.
#[test]
fn converges_from_a_poor_start_with_a_sound_covariance() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(21), 0, 360);
    let t0 = obs[0].time;
    let truth = scene.path.pose(t0);
    let start = BToW::new(
        truth.rotation
            * Rotation::from(nalgebra::Rotation3::new(nalgebra::Vector3::new(
                0.03, -0.04, 0.02,
            ))),
        truth.translation + nalgebra::Vector3::new(0.012, -0.01, 0.013),
    );
    let cov = Matrix6::from_diagonal(&Vector6::new(4e-4, 4e-4, 4e-4, 3e-3, 3e-3, 3e-3));
    let mut f = Ekf::new(
        &scene.object,
        &scene.stations,
        options(MotionModel::ConstantAcceleration),
    );
    f.initialise(t0, &start, Some(&cov));
    let mut errors = Vec::new();
    for (i, o) in obs.iter().enumerate() {
        f.update(o);
        if i % 50 == 0 {
            let c = f.pose_covariance();
            assert!((c - c.transpose()).norm() <= 1e-12 * c.norm());
            assert!(c.symmetric_eigenvalues().min() > 0.0);
        }
        if o.time - t0 > 1.0 {
            errors.push(f.pose().error_to(&scene.path.pose(f.time())).0);
        }
    }
    println!(
        "from 20 mm / 3° off: position {:.3} mm RMS after 1 s",
        rms(&errors) * 1e3
    );
    assert!(rms(&errors) < 0.3e-3);
}

/// What the filter refuses, and why.
#[test]
fn refuses_what_it_cannot_use() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(5), 0, 8);
    let mut f = Ekf::new(&scene.object, &scene.stations, EkfOptions::default());
    f.initialise(obs[0].time, &scene.path.pose(obs[0].time), None);
    let mut o = obs[3];
    assert!(matches!(f.update(&o), Update::Accepted { .. }));
    o.time -= 1e-3;
    assert_eq!(f.update(&o), Update::Skipped(Skip::OutOfOrder));
    o.time += 1e-3 - 10e-6;
    assert!(matches!(f.update(&o), Update::Accepted { .. }), "within max_lag");
    let mut o = obs[4];
    o.station = 2;
    assert_eq!(f.update(&o), Update::Skipped(Skip::UnknownStation));
    o.station = 0;
    o.sensor = 99;
    assert_eq!(f.update(&o), Update::Skipped(Skip::UnknownSensor));
    o.sensor = obs[4].sensor;
    o.angle = f64::NAN;
    assert_eq!(f.update(&o), Update::Skipped(Skip::NotFinite));
    o.angle = obs[4].angle + 0.01;
    assert!(matches!(f.update(&o), Update::Gated { distance, .. } if distance > 5.0));
    // Behind the station: an object pose behind station 0.
    let mut g = f.clone();
    let p = scene.path.pose(obs[5].time);
    g.initialise(obs[5].time, &BToW::new(p.rotation, -p.translation), None);
    assert_eq!(g.update(&obs[5]), Update::Skipped(Skip::Behind));
}

/// The tuning behind the defaults: the error on the synthetic path against the process noise
/// densities, for both motion models (`--ignored --nocapture`).
#[test]
#[ignore]
fn tuning() {
    let scene = synthetic::moving_scene();
    let obs = synthetic::sweep(&scene, &Noise::plain(5), 0, 1200);
    for (model, qs, ws) in [
        (
            MotionModel::ConstantVelocity,
            [0.01, 0.03, 0.1, 0.3, 1.0, 4.0],
            [0.3, 1.0, 3.0, 10.0, 40.0, 160.0],
        ),
        (
            MotionModel::ConstantAcceleration,
            [1.0, 3.0, 10.0, 30.0, 100.0, 1000.0],
            [10.0, 30.0, 100.0, 300.0, 1000.0, 10000.0],
        ),
    ] {
        for (&q, &w) in qs.iter().zip(&ws) {
            let o = EkfOptions {
                acceleration_psd: q,
                angular_acceleration_psd: w,
                jerk_psd: q,
                angular_jerk_psd: w,
                ..options(model)
            };
            let r = run(&scene, &obs, o, 0.5);
            println!(
                "{model:?} q {q:7} q_rot {w:7}: position {:.3} mm, rotation {:.4}°, NEES {:.2}",
                rms(&r.position) * 1e3,
                rms(&r.rotation).to_degrees(),
                mean(&r.nees)
            );
        }
    }
}

/// The biased sensor is the first of its windows: angle by angle, right after the start it
/// passes the gate, the state follows it and the good angles after it are gated (the track
/// is lost); window by window, screened against the window's other angles, it is gated
/// whatever the order.
#[test]
fn the_window_consensus_gates_a_bad_first_angle() {
    let scene = synthetic::moving_scene();
    let clean = synthetic::sweep(&scene, &Noise::plain(5), 0, 1200);
    // The sensor most often first in station 1's φ windows.
    let mut first = vec![0usize; scene.object.len()];
    for w in clean.chunk_by(|a, b| a.window == b.window) {
        if w[0].station == 1 && w[0].axis == lighthouse_lh1::Axis::Phi {
            first[w[0].sensor] += 1;
        }
    }
    let bj = (0..first.len()).max_by_key(|&j| first[j]).unwrap();
    let mut noise = Noise::plain(5);
    noise.biased = Some((1, bj, 1.2e-3));
    let obs = synthetic::sweep(&scene, &noise, 0, 1200);
    let o = EkfOptions {
        model: MotionModel::ConstantAcceleration,
        ..EkfOptions::default()
    };
    let (t0, start) = closed_form_start(&scene, &obs);
    let mut by_angle = Ekf::new(&scene.object, &scene.stations, o);
    let mut by_window = by_angle.clone();
    by_angle.initialise(t0, &start, None);
    by_window.initialise(t0, &start, None);
    let (mut ea, mut ew) = (Vec::new(), Vec::new());
    for w in obs.chunk_by(|a, b| a.window == b.window) {
        let w: Vec<Observation> = w.iter().filter(|o| o.time > t0).copied().collect();
        for ob in &w {
            by_angle.update(ob);
        }
        by_window.update_window(&w);
        if by_window.time() - t0 > 0.5 {
            let truth = scene.path.pose(by_window.time());
            ea.push(by_angle.pose().error_to(&truth).0);
            ew.push(by_window.pose().error_to(&truth).0);
        }
    }
    let (ga, gw) = (by_angle.gate_count(1, bj), by_window.gate_count(1, bj));
    println!(
        "sensor {bj}, first in {} of station 1's φ windows, 1.2 mrad off: angle by angle {:.1} % gated, {:.3} mm; window by window {:.1} % gated, {:.3} mm",
        first[bj],
        ga.gated_fraction() * 100.0,
        rms(&ea) * 1e3,
        gw.gated_fraction() * 100.0,
        rms(&ew) * 1e3
    );
    assert!(gw.gated_fraction() > 0.98);
    assert!(rms(&ew) < 0.3e-3);
    for j in (0..scene.object.len()).filter(|&j| j != bj) {
        assert!(by_window.gate_count(1, j).gated_fraction() < 0.01, "{j}");
        assert!(by_window.gate_count(0, j).gated_fraction() < 0.01, "{j}");
    }
}

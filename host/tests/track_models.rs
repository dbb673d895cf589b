//! The filter's two motion models on a synthetic object that lies still for 2 s and then is
//! picked up (the hand-held path of `lighthouse_geometry::track::synthetic`, each sinusoid
//! started at its crest: from rest, with its full acceleration of 1–2.5 m/s² and 3–5 rad/s²):
//! the near-still model's pose while still, the hand-held model's as soon as it moves, and the
//! error of the switch.

use lighthouse::track::filtered::Filtered;
use lighthouse::track::TrackedPose;
use lighthouse_geometry::frames::BToW;
use lighthouse_geometry::track::ekf::{EkfOptions, LossCriteria};
use lighthouse_geometry::track::synthetic::{self, Noise, Path};
use lighthouse_lh1::WINDOW_S;

const STILL_WINDOWS: u64 = 240; // 2 s

fn pose_at(moving: &Path, t0: f64, t: f64) -> BToW {
    if t < t0 {
        moving.pose(t0)
    } else {
        moving.pose(t)
    }
}

#[test]
fn still_then_moving() {
    let t0 = STILL_WINDOWS as f64 * WINDOW_S;
    let mut scene = synthetic::moving_scene();
    // Phases so that every sinusoid is at its crest (at rest) at t0.
    for axis in scene
        .path
        .position
        .iter_mut()
        .chain(scene.path.rotation.iter_mut())
    {
        axis[2] = std::f64::consts::FRAC_PI_2 - axis[1] * t0;
    }
    let moving = scene.path;
    let mut still = scene.clone();
    still.path = Path::still(moving.pose(t0));
    let noise = Noise::plain(5);
    let mut obs = synthetic::sweep(&still, &noise, 0, STILL_WINDOWS);
    obs.extend(synthetic::sweep(&scene, &noise, STILL_WINDOWS, 480));
    for stations in [1usize, 2] {
        let obs: Vec<_> = obs.iter().filter(|o| o.station < stations).copied().collect();
        let mut f = Filtered::new(
            &scene.object,
            &scene.stations[..stations],
            EkfOptions::default(),
            LossCriteria::default(),
            None,
        );
        let mut poses: Vec<TrackedPose> = Vec::new();
        let mut selected = Vec::new();
        for w in obs.chunk_by(|a, b| a.window == b.window && a.station == b.station) {
            let n = poses.len();
            f.push(w, &mut poses);
            if poses.len() > n {
                selected.push(f.still_selected());
            }
        }
        let err = |p: &TrackedPose| p.pose.error_to(&pose_at(&moving, t0, p.time));
        let rms = |a: f64, b: f64| {
            let e: Vec<(f64, f64)> = poses
                .iter()
                .filter(|p| p.time >= a && p.time < b)
                .map(err)
                .collect();
            let n = e.len() as f64;
            (
                (e.iter().map(|x| x.0 * x.0).sum::<f64>() / n).sqrt(),
                (e.iter().map(|x| x.1 * x.1).sum::<f64>() / n).sqrt(),
            )
        };
        let frac = |a: f64, b: f64| {
            let s: Vec<bool> = poses
                .iter()
                .zip(&selected)
                .filter(|(p, _)| p.time >= a && p.time < b)
                .map(|(_, &s)| s)
                .collect();
            s.iter().filter(|&&x| x).count() as f64 / s.len() as f64
        };
        let (still_p, still_r) = rms(1.0, t0);
        let (move_p, move_r) = rms(t0 + 0.1, t0 + 4.0);
        let switch_max = poses
            .iter()
            .filter(|p| p.time >= t0 && p.time < t0 + 0.1)
            .map(|p| err(p).0)
            .fold(0.0, f64::max);
        let last_still = poses
            .iter()
            .zip(&selected)
            .filter(|(p, &s)| s && p.time >= t0)
            .map(|(p, _)| p.time - t0)
            .fold(0.0, f64::max);
        println!(
            "{stations} station(s): still {:.3} mm, {:.4}° (near-still model {:.0} %); moving {:.3} mm, {:.4}° ({:.0} %); the near-still pose {:.1} ms into the motion at the latest, worst error in the first 0.1 s {:.2} mm",
            still_p * 1e3,
            still_r.to_degrees(),
            frac(1.0, t0) * 100.0,
            move_p * 1e3,
            move_r.to_degrees(),
            frac(t0 + 0.1, t0 + 4.0) * 100.0,
            last_still * 1e3,
            switch_max * 1e3
        );
        assert_eq!(f.stats.restarts, 0);
        assert!(frac(1.0, t0) > 0.9);
        assert!(frac(t0 + 0.1, t0 + 4.0) < 0.01);
        assert!(last_still < 0.05, "{last_still}");
        assert!(switch_max < 3e-3, "{switch_max}");
        if stations == 2 {
            assert!(still_p < 0.1e-3 && move_p < 0.5e-3, "{still_p} {move_p}");
        }
    }
}

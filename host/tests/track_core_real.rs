//! The tracking core (`lighthouse_geometry::track`) on real light: the libsurvive recording of
//! a Vive tracker lying still in front of two base stations (`data/real/libsurvive-lh1`),
//! imported and decoded by this project. Whatever the synthetic tests say about the angle
//! model, the factory calibration's signs and the gating, this is where they meet real angles.
//!
//! `cargo test -p lighthouse --test track_core_real -- --nocapture` prints the figures.

use lighthouse::io::{frame_file, libsurvive, stations_file};
use lighthouse_decode::decode_recording;
use lighthouse_geometry::frames::{BToW, CToW, Point, B};
use lighthouse_geometry::track::ekf::{Ekf, EkfOptions, LossCriteria, MotionModel};
use lighthouse_geometry::track::joint::{closed_form_pose, joint_pose, JointOptions, JointSolution};
use lighthouse_geometry::track::survey::{solve_stations, Motion, SurveyOptions};
use lighthouse_geometry::track::{Observation, Station};
use lighthouse_lh1::{Fcal, Slot};
use nalgebra::Vector3;
use std::path::Path;

const REC: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../data/real/libsurvive-lh1/T20.rec.gz"
);

struct Real {
    object: Vec<Point<B>>,
    channels: Vec<u8>,
    observations: Vec<Observation>,
    fcal: [Option<Fcal>; 2],
    ids: [Option<u32>; 2],
    /// libsurvive's stations, by slot, in its world.
    libsurvive: [Station; 2],
}

fn real() -> Real {
    let rec = libsurvive::read(Path::new(REC)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = libsurvive::import(&rec, Path::new(REC), dir.path(), None).unwrap();
    let dev = summary.devices.iter().find(|d| d.pulses > 0).unwrap();
    let frame = frame_file::read_object(&dir.path().join(format!("{}.frame.toml", dev.name))).unwrap();
    let stations = stations_file::read(&dir.path().join("stations.toml")).unwrap();
    let bytes = std::fs::read(dir.path().join(format!("{}.lhs", dev.name))).unwrap();
    let d = decode_recording(&bytes);
    let mut fcal = [None; 2];
    let mut ids = [None; 2];
    for b in &d.base_stations {
        if let Some(info) = &b.info {
            fcal[b.slot.index()] = Some(info.fcal);
            ids[b.slot.index()] = Some(info.id);
        }
    }
    let channels: Vec<u8> = frame.sensors.iter().map(|s| s.channel).collect();
    let observations = d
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
    let libsurvive = Slot::BOTH.map(|s| Station::from_spec(stations.station(s).unwrap()));
    Real {
        object: frame.sensors.iter().map(|s| s.position).collect(),
        channels,
        observations,
        fcal,
        ids,
        libsurvive,
    }
}

/// The device's pose from each station alone, moved into W by `stations`: how far apart
/// (m, rad). The sensor station 1 sees ~1 mrad off is left out (the joint pose would reject it
/// anyway). The angles as the survey takes them: a sensor's only when the station saw it on
/// both axes, the Huber knee at the station's own residual scale.
fn single_station_disagreement(r: &Real, stations: &[Station; 2]) -> (f64, f64) {
    let paired = lighthouse_geometry::track::paired(&r.observations);
    let mut poses = Vec::new();
    for k in 0..2 {
        let only: Vec<Observation> = r
            .observations
            .iter()
            .zip(&paired)
            .filter(|(o, &p)| o.station == k && p)
            .map(|(o, _)| *o)
            .collect();
        let mut pose = closed_form_pose(&r.object, stations, k, &only[..200]).unwrap();
        let mut options = JointOptions::default();
        for _ in 0..3 {
            pose = joint_pose(&r.object, stations, &only, &pose, &options)
                .unwrap()
                .pose;
            let res = only.iter().map(|o| {
                o.angle
                    - lighthouse_geometry::track::model::predict_angle(
                        &stations[k],
                        &pose,
                        &r.object[o.sensor],
                        o.axis,
                    )
                    .unwrap()
            });
            options.sigma = lighthouse_geometry::track::robust::scale(res, JointOptions::default().sigma);
        }
        poses.push(pose);
    }
    poses[0].error_to(&poses[1])
}

/// Station 1 solved from the still tracker (one pose, both stations' angles with their
/// factory calibrations forward): the device as each station alone sees it then agrees, which
/// libsurvive's own station poses of the same recording do only to ~10 mm and ~1.8°; then the
/// filter in that world, window by window with each station's noise from the survey: the
/// tracker's scatter against the joint pose per cycle's, and the one sensor that station
/// 0x0AA54F65 sees 1.2 mrad off in φ gated.
#[test]
fn real_tracker_survey_and_track() {
    let r = real();
    assert!(r.fcal.iter().all(|f| f.is_some()), "both stations' OOTX");
    println!(
        "{} angles of {} sensors, stations {:08X?}",
        r.observations.len(),
        r.object.len(),
        r.ids
    );
    let options = SurveyOptions {
        motion: Motion::Static,
        ..SurveyOptions::default()
    };
    let s = solve_stations(&r.object, r.fcal, &r.observations, &options).unwrap();
    // libsurvive's T_C0C1.
    let [l0, l1] = r.libsurvive;
    let rel: CToW = (l0.pose.inverse() * l1.pose).renamed();
    let dp = (s.station.pose.translation - rel.translation).norm();
    let dr = lighthouse_geometry::so3::angle_between(s.station.pose.matrix(), rel.matrix());
    let sigma = s.covariance.fixed_view::<3, 3>(0, 0).trace().sqrt();
    let rejected_channels: std::collections::BTreeSet<(usize, u8)> = s
        .rejected
        .iter()
        .map(|&i| (r.observations[i].station, r.channels[r.observations[i].sensor]))
        .collect();
    println!(
        "survey: station 1 at {:.1} m, {:.1} mm and {:.3}° from libsurvive's (σ {:.2} mm); rms {:.1} / {:.1} µrad; {} of {} angles rejected, (slot, channel) {:?}",
        s.station.pose.translation.norm(),
        dp * 1e3,
        dr.to_degrees(),
        sigma * 1e3,
        s.rms[0] * 1e6,
        s.rms[1] * 1e6,
        s.rejected.len(),
        r.observations.len(),
        rejected_channels
    );
    let ours = single_station_disagreement(&r, &[Station::reference(r.fcal[0]), s.station]);
    let theirs =
        single_station_disagreement(&r, &[Station::reference(r.fcal[0]), Station::new(rel, r.fcal[1])]);
    println!(
        "the device from each station alone: {:.2} mm and {:.4}° apart with our station 1, {:.1} mm and {:.3}° with libsurvive's",
        ours.0 * 1e3,
        ours.1.to_degrees(),
        theirs.0 * 1e3,
        theirs.1.to_degrees()
    );
    assert!(ours.0 < 1e-3 && ours.1 < 0.05f64.to_radians());
    // The same world as libsurvive's to a few degrees (a flipped convention would be metres
    // and tens of degrees off).
    assert!(
        dp < 0.15 && dr < 3f64.to_radians(),
        "{dp} m, {dr} rad from libsurvive"
    );
    // The residuals are the real recording's (station 0x0AA54F65 ~50 µrad, F77E21F3 ~110 µrad:
    // sensor offsets of up to ~250 µrad that no pose removes).
    assert!(s.rms.iter().all(|&x| x < 150e-6));

    // The filter in W = station 0's frame, each station's angle noise its survey residual,
    // started from the joint pose of the first cycle; lost tracks started again the same way.
    let stations = [Station::reference(r.fcal[0]), s.station];
    let mut sorted = r.observations.clone();
    // The filter takes angles in time order (the decoder hands them over by window).
    sorted.sort_by(|a, b| a.time.total_cmp(&b.time));
    // A quarter above the survey's residual: they are not white noise (per-sensor offsets).
    let sigma = s.rms.map(|x| 1.25 * x);
    let (f, poses, counts) = track(&r, &stations, &sorted, Some(sigma));
    let scatter = scatter_of(&poses);
    let mut worst = (0.0, 0, 0u8, 0);
    for st in 0..2 {
        for (j, &c) in r.channels.iter().enumerate() {
            for (axis, g) in f.gate_counts(st, j).into_iter().enumerate() {
                if g.accepted + g.gated > 50 && g.gated_fraction() > worst.0 {
                    worst = (g.gated_fraction(), st, c, axis);
                }
            }
        }
    }
    let distance = poses[0].translation.norm();
    println!(
        "filter (σ {:.0} / {:.0} µrad): {} angles used, {} gated, {} restarts; the still tracker's origin scatters by {:.3} mm RMS at {:.2} m; most gated: channel {} of slot {}, axis {} ({:.0} % of its angles)",
        sigma[0] * 1e6,
        sigma[1] * 1e6,
        counts[0],
        counts[1],
        counts[2],
        scatter * 1e3,
        distance,
        worst.2,
        worst.1,
        worst.3,
        worst.0 * 100.0
    );
    // The sensor the spec names: ~1 mrad off from 0x0AA54F65 (in φ), nearly always gated.
    let bad_slot = r.ids.iter().position(|&id| id == Some(0x0AA5_4F65)).unwrap();
    assert_eq!((worst.1, worst.2, worst.3), (bad_slot, 9, 1));
    assert!(worst.0 > 0.9);
    assert!(scatter < 0.5e-3);
    assert_eq!(counts[2], 0);
    // With the default 40 µrad for both stations the residuals of F77E21F3 (~110 µrad, with
    // per-sensor offsets up to 240 µrad) are partly out of the gate.
    let (_, dpose, dcounts) = track(&r, &stations, &sorted, None);
    println!(
        "filter with the default 40 µrad: {} used, {} gated, {} restarts; scatter {:.3} mm",
        dcounts[0],
        dcounts[1],
        dcounts[2],
        scatter_of(&dpose) * 1e3
    );

    // No filter: the joint pose of each cycle's angles, for comparison.
    let mut joint = Vec::new();
    let mut pose = s.samples[0].pose;
    for cyc in r.observations.chunk_by(|a, b| a.window / 4 == b.window / 4) {
        if let Ok(j) = joint_pose(&r.object, &stations, cyc, &pose, &JointOptions::default()) {
            pose = j.pose;
            joint.push(j.pose.translation);
        }
    }
    let jm = joint.iter().sum::<Vector3<f64>>() / joint.len() as f64;
    let js = (joint.iter().map(|p| (p - jm).norm_squared()).sum::<f64>() / joint.len() as f64).sqrt();
    println!(
        "joint pose per A/B cycle (no filter): scatter {:.3} mm RMS over {} cycles; the filter's is {:.2}× that",
        js * 1e3,
        joint.len(),
        scatter / js
    );
    assert!(scatter < js);
}

/// RMS distance of the poses' positions from their mean.
fn scatter_of(poses: &[BToW]) -> f64 {
    let mean = poses.iter().map(|p| p.translation).sum::<Vector3<f64>>() / poses.len() as f64;
    (poses
        .iter()
        .map(|p| (p.translation - mean).norm_squared())
        .sum::<f64>()
        / poses.len() as f64)
        .sqrt()
}

/// Runs the filter over `sorted` as a tracker would: started (and, when [`Ekf::loss`] says so,
/// started again) from the joint pose of the next A/B cycle; per-station angle noise from
/// `sigma` (else the default). Returns the filter, its poses after the first second, and
/// `[used, gated, restarts]`.
fn track(
    r: &Real,
    stations: &[Station; 2],
    sorted: &[Observation],
    sigma: Option<[f64; 2]>,
) -> (Ekf, Vec<BToW>, [usize; 3]) {
    let options = EkfOptions {
        model: MotionModel::ConstantAcceleration,
        ..EkfOptions::default()
    };
    let mut f = Ekf::new(&r.object, stations, options);
    if let Some(s) = sigma {
        for (k, x) in s.iter().enumerate() {
            f.set_angle_sigma(k, x.max(options.angle_sigma));
        }
    }
    let criteria = LossCriteria::default();
    let joint = JointOptions {
        sigma: sigma.map_or(options.angle_sigma, |s| s[0].max(s[1])),
        ..JointOptions::default()
    };
    let mut counts = [0usize; 3];
    let mut poses = Vec::new();
    let t_first = sorted[0].time;
    let windows: Vec<&[Observation]> = sorted.chunk_by(|a, b| a.window == b.window).collect();
    let mut k = 0;
    let mut pose = None;
    while k < windows.len() {
        let now = windows[k][0].time;
        if f.loss(now, &criteria).is_some() {
            // The next full cycle's joint pose, started from the last pose or a closed form.
            let w = windows[k][0].window / 4;
            let end = windows[k..]
                .iter()
                .position(|x| x[0].window / 4 != w)
                .map_or(windows.len(), |n| k + n);
            let cycle: Vec<Observation> = windows[k..end].iter().flat_map(|x| x.iter().copied()).collect();
            let start =
                pose.or_else(|| (0..2).find_map(|s| closed_form_pose(&r.object, stations, s, &cycle)));
            // A partial cycle of one station can be centimetres off: start only from a pose
            // its covariance vouches for.
            let good = |j: &JointSolution| j.covariance.fixed_view::<3, 3>(0, 0).trace().sqrt() < 2e-3;
            if let Some(j) = start
                .and_then(|p| joint_pose(&r.object, stations, &cycle, &p, &joint).ok())
                .filter(good)
            {
                if f.is_initialised() {
                    counts[2] += 1;
                }
                f.initialise(cycle.last().unwrap().time, &j.pose, Some(&j.covariance));
            }
            k = end;
            continue;
        }
        let u = f.update_window(windows[k]);
        counts[0] += u.accepted;
        counts[1] += u.gated + u.outliers;
        if now > t_first + 1.0 {
            poses.push(f.pose());
        }
        pose = Some(f.pose());
        k += 1;
    }
    (f, poses, counts)
}

/// The factory calibration's tilt, curve and gibbous signs against the real recording: the
/// static survey's residual per station for each of the eight sign combinations
/// (`--ignored --nocapture`). Measured: the spec's signs give 112 / 48 µrad; flipping tilt or
/// curve makes station F77E21F3's worse (125–144), flipping the gibbous magnitude (with or
/// without curve) makes it 101–109 — not decisive, as the spec says.
#[test]
#[ignore]
fn fcal_sign_diagnostic() {
    let r = real();
    for mask in 0..8u32 {
        let flip = |f: Fcal| {
            let mut g = f;
            if mask & 1 != 0 {
                g.tilt = g.tilt.map(|x| -x);
            }
            if mask & 2 != 0 {
                g.curve = g.curve.map(|x| -x);
            }
            if mask & 4 != 0 {
                g.gibmag = g.gibmag.map(|x| -x);
            }
            g
        };
        let fcal = r.fcal.map(|f| f.map(flip));
        let options = SurveyOptions {
            motion: Motion::Static,
            ..SurveyOptions::default()
        };
        let s = solve_stations(&r.object, fcal, &r.observations, &options).unwrap();
        println!(
            "flip tilt {} curve {} gibmag {}: rms {:.1} / {:.1} µrad, rejected {}",
            mask & 1,
            (mask >> 1) & 1,
            (mask >> 2) & 1,
            s.rms[0] * 1e6,
            s.rms[1] * 1e6,
            s.rejected.len()
        );
    }
}

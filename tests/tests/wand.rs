//! Issue 13's moving scene: `lighthouse simulate --scene wand` writes a free object's files —
//! `frame.toml` (sensors with normals, no legs), `wand.lhs`, `stations.toml` (the true poses),
//! `truth.csv` (the true trajectory) — which parse with the host's readers; the trajectory moves
//! at the hand speed the scene asks for; and the recording decodes to two stations with both
//! ids and to angles that the true poses explain within tens of µrad.

use lighthouse::io::{frame_file, stations_file, track_csv};
use lighthouse_decode::{decode_recording, Mode};
use lighthouse_lh1::Slot;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// `lighthouse simulate --scene wand --out DIR`.
fn simulate_wand(dir: &Path) {
    let args = lighthouse::cli::simulate::Args {
        scene: "wand".into(),
        out: dir.to_path_buf(),
        seed: None,
        turns: None,
        duration: None,
        gateware: false,
        vcd: None,
        hits: false,
        corrupt: 0.0,
        drop_runs: 0.0,
    };
    assert_eq!(lighthouse::cli::simulate::run(args).unwrap(), 0);
}

/// One row of a track CSV.
struct Row {
    time: f64,
    p: Vector3<f64>,
    q: UnitQuaternion<f64>,
}

/// `truth.csv` through the host's track CSV reader.
fn read_track(text: &str) -> Vec<Row> {
    track_csv::parse(text, "truth.csv")
        .unwrap()
        .into_iter()
        .map(|r| {
            assert!(r.stations.is_empty() && r.sensors.is_none() && r.rms.is_none());
            let [w, x, y, z] = r.quaternion;
            assert!(((w * w + x * x + y * y + z * z).sqrt() - 1.0).abs() < 1e-9);
            Row {
                time: r.time,
                p: Vector3::from(r.position),
                q: UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            }
        })
        .collect()
}

/// The pose at `t`, interpolated (position linearly, attitude by slerp) between rows.
fn pose_at(rows: &[Row], t: f64) -> Option<(Vector3<f64>, UnitQuaternion<f64>)> {
    let k = rows.partition_point(|r| r.time <= t);
    if k == 0 || k >= rows.len() {
        return None;
    }
    let (a, b) = (&rows[k - 1], &rows[k]);
    let u = (t - a.time) / (b.time - a.time);
    Some((a.p + (b.p - a.p) * u, a.q.slerp(&b.q, u)))
}

#[test]
fn the_wand_scene_writes_a_moving_object_that_decodes_to_its_truth() {
    let dir = tempfile::tempdir().unwrap();
    simulate_wand(dir.path());
    let read = |name: &str| std::fs::read_to_string(dir.path().join(name)).unwrap();

    // The files, through the host's readers.
    let frame = frame_file::parse_object(&read("frame.toml"), "frame.toml").unwrap();
    assert_eq!(frame.sensors.len(), 8);
    assert!(frame.legs.is_empty() && frame.distances.is_empty());
    assert!(frame.sensors.iter().all(|s| s.normal.is_some()));
    let stations = stations_file::parse(&read("stations.toml"), "stations.toml").unwrap();
    assert_eq!(stations.stations.len(), 2);
    let truth: serde_json::Value = serde_json::from_str(&read("truth.json")).unwrap();
    assert_eq!(truth["runs"][0]["file"], "wand.lhs");
    assert_eq!(truth["runs"][0]["trajectory"], "truth.csv");
    let rows = read_track(&read("truth.csv"));

    // The trajectory: 30 s at 1 kHz, 0.5 m/s and 90 °/s RMS, bounded, in front of the stations.
    let duration = truth["runs"][0]["duration"].as_f64().unwrap();
    assert!(
        (rows.last().unwrap().time - duration).abs() < 2e-3,
        "{}",
        rows.last().unwrap().time
    );
    assert_eq!(rows[0].time, 0.0);
    let (mut v2, mut w2, mut vmax, mut wmax, mut reach) = (0.0, 0.0, 0.0f64, 0.0f64, 0.0f64);
    let center = Vector3::new(0.0, 0.0, 1.0);
    for r in rows.windows(2) {
        let dt = r[1].time - r[0].time;
        let v = (r[1].p - r[0].p).norm() / dt;
        let w = (r[0].q.inverse() * r[1].q).angle() / dt;
        v2 += v * v;
        w2 += w * w;
        vmax = vmax.max(v);
        wmax = wmax.max(w);
        reach = reach.max((r[0].p - center).norm());
    }
    let n = (rows.len() - 1) as f64;
    let (v, w) = ((v2 / n).sqrt(), (w2 / n).sqrt().to_degrees());
    println!(
        "wand path: RMS {v:.3} m/s (max {vmax:.2}), RMS {w:.1} °/s (max {:.0}), within {reach:.2} m of its centre",
        wmax.to_degrees()
    );
    assert!((v / 0.5 - 1.0).abs() < 0.01, "RMS speed {v}");
    assert!((w / 90.0 - 1.0).abs() < 0.01, "RMS angular rate {w}");
    assert!(vmax < 3.0 * v && wmax.to_degrees() < 3.5 * w, "{vmax} {wmax}");
    assert!(reach < 1.0, "{reach}");
    // Quaternion signs are continuous (a track reader may difference them).
    assert!(rows.windows(2).all(|r| r[0].q.coords.dot(&r[1].q.coords) > 0.0));

    // The recording: two stations, both ids as in stations.toml.
    let d = decode_recording(&std::fs::read(dir.path().join("wand.lhs")).unwrap());
    assert_eq!(d.stats.bad_frames(), 0);
    assert_eq!(d.mode, Mode::TwoStations);
    for st in &stations.stations {
        let got = d
            .base_stations
            .iter()
            .find(|b| b.slot == st.slot)
            .and_then(|b| b.info.as_ref());
        assert_eq!(got.map(|i| i.id), st.id, "slot {}", st.slot);
        assert_eq!(got.map(|i| i.fcal), st.fcal, "slot {}", st.slot);
    }

    // Every decoded angle against the true sensor, moved by the true pose at the hit's time and
    // seen through the true station and its factory calibration (and the sensor's known bias).
    let sensors: HashMap<u8, Vector3<f64>> = truth["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let p: Vec<f64> = s["position"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            (
                s["channel"].as_u64().unwrap() as u8,
                Vector3::new(p[0], p[1], p[2]),
            )
        })
        .collect();
    let normals: HashMap<u8, Vector3<f64>> = frame
        .sensors
        .iter()
        .map(|s| (s.channel, Vector3::from(s.normal.unwrap())))
        .collect();
    let mut bias: HashMap<(u8, Slot), [f64; 2]> = HashMap::new();
    for b in truth["bias"].as_array().unwrap() {
        let slot = if b["station"].as_u64().unwrap() == 0 {
            Slot::First
        } else {
            Slot::Second
        };
        let a = b["angle"].as_array().unwrap();
        bias.insert(
            (b["channel"].as_u64().unwrap() as u8, slot),
            [a[0].as_f64().unwrap(), a[1].as_f64().unwrap()],
        );
    }
    assert_eq!(bias.len(), 1);
    let mut residuals = Vec::with_capacity(d.hits.len());
    let mut per_window: HashMap<(u64, Slot), usize> = HashMap::new();
    let mut facing_away = 0;
    for h in &d.hits {
        let Some((origin, q)) = pose_at(&rows, h.time) else {
            continue;
        };
        let st = stations.station(h.slot).unwrap();
        let r_wc = *st.rotation.matrix();
        let p_w = q * sensors[&h.channel] + origin;
        let p_c = r_wc.transpose() * (p_w - st.origin.coords);
        let ideal = [p_c.x.atan2(p_c.z), p_c.y.atan2(p_c.z)];
        let want = st.fcal.unwrap().distort(ideal)[h.axis.index()]
            + bias.get(&(h.channel, h.slot)).map_or(0.0, |b| b[h.axis.index()]);
        residuals.push((h.angle - want).abs());
        *per_window.entry((h.window, h.slot)).or_default() += 1;
        // Sensors facing away from a station do not see it (80° cone).
        let n_w = q * normals[&h.channel];
        let to_station = (Vector3::from(st.origin) - p_w).normalize();
        facing_away += (n_w.dot(&to_station) < 80f64.to_radians().cos() - 1e-3) as usize;
    }
    assert_eq!(facing_away, 0);
    // Turned away at times: not every window sees all eight sensors.
    assert!(per_window.values().any(|&n| n < 6));
    residuals.sort_by(f64::total_cmp);
    let count = residuals.len();
    let within = residuals.partition_point(|&r| r < 150e-6);
    let inliers = &residuals[..within];
    let rms = (inliers.iter().map(|r| r * r).sum::<f64>() / within as f64).sqrt();
    println!(
        "wand angles against the true poses: {count} hits, {within} within 150 µrad, RMS {:.1} µrad, p99 {:.1} µrad, max {:.0} µrad",
        rms * 1e6,
        residuals[count * 99 / 100] * 1e6,
        residuals[count - 1] * 1e6
    );
    assert!(count > 20_000, "{count} hits");
    // The sweep's 30 µrad common-mode jitter per window, the rotors' momentary speed, the tick
    // and 10 ns of edge jitter. The outliers are the decoder's (decode_sim.rs, ignored tests):
    // windows whose sweeping flash was lost, inferred from the station's other rotor's flash
    // (~mrad), and a few flashes whose code it misread (hits on the wrong axis).
    assert!(within as f64 > 0.99 * count as f64, "{within} of {count}");
    assert!(rms < 40e-6, "RMS {rms:e}");
}

#![allow(clippy::useless_conversion)] // the schemas' typed points convert to arrays
//! Real light: the libsurvive recording of a Vive tracker in front of two base stations
//! (`data/real/libsurvive-lh1`, MIT), imported and decoded, against what libsurvive itself
//! decoded from the same pulses (its `A` records) and the configuration it wrote at the end.
//!
//! Nothing here names the device or its channels: every device of the recording with raw
//! light is checked the same way.

use lighthouse::io::libsurvive::{self, Device};
use lighthouse_decode::{decode_recording, Decoded};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

const REC: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../data/real/libsurvive-lh1/T20.rec.gz"
);

/// libsurvive's base-station index → OOTX id, from the configuration it wrote.
fn config_ids() -> HashMap<u8, u32> {
    let text = std::fs::read_to_string(format!("{REC}.json")).unwrap();
    // The file is libsurvive's own loose JSON (`"key":value` lines without commas between
    // top-level entries); the ids are `"id":"<signed decimal>"` inside `"lighthouseN":{…}`.
    let mut out = HashMap::new();
    let mut current = None;
    for line in text.lines() {
        let l = line.trim();
        if let Some(rest) = l.strip_prefix("\"lighthouse") {
            if let Some(n) = rest.split('"').next().and_then(|n| n.parse::<u8>().ok()) {
                current = Some(n);
            }
        }
        if let (Some(n), Some(v)) = (current, l.strip_prefix("\"id\":\"")) {
            let id: i64 = v.trim_end_matches(['"', ',']).parse().unwrap();
            out.insert(n, id as u32);
        }
    }
    out
}

fn devices() -> Vec<(String, Device)> {
    let rec = libsurvive::read(Path::new(REC)).unwrap();
    rec.devices
        .into_iter()
        .filter(|(_, d)| !d.pulses.is_empty())
        .collect()
}

/// Every decoded hit by (channel, rise tick mod 2^32).
fn hits_by_rise(d: &Decoded) -> HashMap<(u8, u32), &lighthouse_decode::Hit> {
    d.hits
        .iter()
        .map(|h| {
            let rise = d.origin as f64 + h.time * d.clock_hz - h.width * d.clock_hz / 2.0;
            ((h.channel, rise.round() as u64 as u32), h)
        })
        .collect()
}

#[test]
fn two_stations_and_five_ootx_frames_each_with_libsurvives_factory_calibration() {
    let ids = config_ids();
    let config: serde_json::Value = {
        // Pull the fcal arrays of each lighthouse out of libsurvive's loose JSON by key.
        let text = std::fs::read_to_string(format!("{REC}.json")).unwrap();
        let mut v = serde_json::Map::new();
        for block in text.split("\"lighthouse").skip(1) {
            let Some(n) = block.split('"').next().and_then(|n| n.parse::<u8>().ok()) else {
                continue;
            };
            let body = &block[block.find('{').unwrap()..=block.find('}').unwrap()];
            let json: serde_json::Value = serde_json::from_str(&body.replace("\n", "")).unwrap();
            v.insert(n.to_string(), json);
        }
        serde_json::Value::Object(v)
    };
    for (name, dev) in devices() {
        let d = decode_recording(&dev.lhs_bytes());
        assert_eq!(d.mode, lighthouse_decode::Mode::TwoStations, "{name}");
        assert_eq!(d.stats.bad_frames(), 0, "{name}");
        // libsurvive's lh 1 flashes first (slot 0), lh 0 second.
        let want = [ids[&1], ids[&0]];
        for (slot, id) in want.iter().enumerate() {
            let st = &d.base_stations[slot];
            assert!(
                st.frames >= 5,
                "{name}: slot {slot} has {} OOTX frames",
                st.frames
            );
            let info = st.info.as_ref().unwrap();
            assert_eq!(info.id, *id, "{name}: slot {slot}");
            let lh = if slot == 0 { "1" } else { "0" };
            let c = &config[lh];
            let f = &info.fcal;
            for (key, ours) in [
                ("fcalphase", f.phase),
                ("fcaltilt", f.tilt),
                ("fcalcurve", f.curve),
                ("fcalgibpha", f.gibphase),
                ("fcalgibmag", f.gibmag),
            ] {
                for axis in 0..2 {
                    let theirs: f64 = c[key][axis].as_str().unwrap().parse().unwrap();
                    // libsurvive prints six decimals of the same half-precision values.
                    assert!(
                        (ours[axis] as f64 - theirs).abs() < 1e-6,
                        "{name}: slot {slot} {key}[{axis}]: {} vs {theirs}",
                        ours[axis]
                    );
                }
            }
        }
    }
}

#[test]
fn libsurvives_angles_are_reproduced() {
    let ids = config_ids();
    for (name, dev) in devices() {
        let d = decode_recording(&dev.lhs_bytes());
        let map = dev.channel_map().expect("a CONFIG with a channelMap");
        let ours = hits_by_rise(&d);
        let slot_id: Vec<Option<u32>> = d
            .base_stations
            .iter()
            .map(|s| s.info.as_ref().map(|i| i.id))
            .collect();
        let window_period: HashMap<u64, f64> = d.windows.iter().map(|w| (w.number, w.period)).collect();
        let (mut same, mut close) = (0usize, 0usize);
        let mut worst = 0.0f64;
        for a in &dev.angles {
            let channel = map[a.sensor as usize];
            let Some(h) = ours.get(&(channel, a.rise as u32)) else {
                continue;
            };
            let station_ok = slot_id[h.slot.index()] == Some(ids[&a.lh]);
            if h.axis.index() != a.axis as usize || !station_ok {
                continue;
            }
            same += 1;
            // libsurvive divides by its nominal 400,000-tick window; ours by the measured one.
            let period_ticks = window_period[&h.window] * d.clock_hz;
            let rescaled = (a.angle + PI / 2.0) * 400_000.0 / period_ticks - PI / 2.0;
            let e = (rescaled - h.angle).abs();
            worst = worst.max(e);
            if e <= 5e-6 {
                close += 1;
            }
        }
        let n = dev.angles.len();
        eprintln!(
            "{name}: {n} libsurvive angles, {same} reproduced (same sensor, axis, station), {close} within 5 µrad, worst {:.1} µrad",
            worst * 1e6
        );
        assert!(
            same as f64 >= 0.995 * n as f64,
            "{name}: {same} of {n} reproduced"
        );
        assert!(
            close as f64 >= 0.999 * same as f64,
            "{name}: {close} of {same} within 5 µrad"
        );
    }
}

fn lighthouse(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .output()
        .unwrap()
}

/// The mean position of frame B in W over a static recording, from one station's poses
/// (factory calibration applied), and the number of poses.
fn static_position_in_w(
    frame: &lighthouse_geometry::rig::FrameSpec,
    stations: &lighthouse_geometry::stations::StationsSpec,
    d: &Decoded,
    slot: lighthouse_lh1::Slot,
    flip: [f64; 3],
) -> (nalgebra::Vector3<f64>, usize) {
    use lighthouse_geometry::image::ImagePoint;
    use nalgebra::{Matrix3, Vector3};
    let s = d.station_samples(
        &lighthouse_decode::SampleOptions {
            slot: Some(slot),
            ..Default::default()
        },
        &[],
    );
    let spec = stations.station(slot).unwrap();
    let rows: [[f64; 3]; 3] = spec.rotation.into();
    // `flip` undoes the import's axis flip and applies another, to show that only one fits.
    let undo = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
    let r_wc = Matrix3::from_row_slice(&rows.concat()) * undo * Matrix3::from_diagonal(&Vector3::from(flip));
    let origin: [f64; 3] = spec.origin.into();
    let mut sum = Vector3::zeros();
    let mut n = 0;
    for smp in &s.samples {
        let (mut ob, mut im) = (vec![], vec![]);
        for x in &smp.sensors {
            if let (Some(sp), Some(m)) = (frame.sensor(x.channel), ImagePoint::from_angles(x.theta, x.phi)) {
                ob.push(sp.position);
                im.push(m);
            }
        }
        if ob.len() < 5 {
            continue;
        }
        if let Ok(sol) = lighthouse_geometry::pose::solve(&ob, &im) {
            sum += r_wc * sol.pose.translation + Vector3::from(origin);
            n += 1;
        }
    }
    (sum / n as f64, n)
}

#[test]
fn import_writes_every_file_and_the_frames_agree_with_libsurvive() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("imported");
    let o = lighthouse(&["import", "libsurvive", REC, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("malformed"), "{stdout}");
    for (name, _) in devices() {
        let frame = lighthouse::io::frame_file::read_object(&out.join(format!("{name}.frame.toml"))).unwrap();
        assert!(frame.legs.is_empty() && frame.sensors.iter().all(|s| s.normal.is_some()));
        let side: lighthouse::io::libsurvive::ImportSidecar =
            serde_json::from_str(&std::fs::read_to_string(out.join(format!("{name}.lhs.json"))).unwrap())
                .unwrap();
        assert_eq!(
            (side.imported_from.as_str(), side.clock_hz),
            ("libsurvive", 48_000_000)
        );
        let stations = lighthouse::io::stations_file::read(&out.join("stations.toml")).unwrap();
        let d = decode_recording(&std::fs::read(out.join(format!("{name}.lhs"))).unwrap());
        for st in &stations.stations {
            assert_eq!(
                st.id,
                d.station_info(st.slot).map(|i| i.id),
                "{name}: slot {}",
                st.slot
            );
        }
        // libsurvive's own poses of B in W, converted through the head frame.
        let csv = std::fs::read_to_string(out.join(format!("{name}.libsurvive.csv"))).unwrap();
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').take(8).map(|x| x.parse().unwrap()).collect())
            .collect();
        assert!(rows.len() > 1000, "{name}: {} poses", rows.len());
        assert!(
            rows.iter().all(|r| r[0] >= 0.0 && r[0] <= d.duration),
            "{name}: pose times on the .lhs time base"
        );
        let theirs = rows.iter().fold(nalgebra::Vector3::zeros(), |a, r| {
            a + nalgebra::Vector3::new(r[1], r[2], r[3])
        }) / rows.len() as f64;
        // With the documented flip each station's own poses of the device land within a few
        // centimetres of libsurvive's, and of each other's; with any other flip of x, y, z the
        // two stations disagree by more than a metre.
        let flips = [
            [-1.0, 1.0, -1.0],
            [1.0, 1.0, 1.0],
            [-1.0, -1.0, 1.0],
            [1.0, -1.0, -1.0],
        ];
        for (k, flip) in flips.iter().enumerate() {
            let (p0, n0) = static_position_in_w(&frame, &stations, &d, lighthouse_lh1::Slot::First, *flip);
            let (p1, n1) = static_position_in_w(&frame, &stations, &d, lighthouse_lh1::Slot::Second, *flip);
            assert!(n0 > 100 && n1 > 100);
            let apart = (p0 - p1).norm();
            if k == 0 {
                eprintln!(
                    "{name}: slot 0 {:.1} mm and slot 1 {:.1} mm from libsurvive's pose, {:.1} mm apart",
                    (p0 - theirs).norm() * 1e3,
                    (p1 - theirs).norm() * 1e3,
                    apart * 1e3
                );
                assert!(apart < 0.04 && (p0 - theirs).norm() < 0.03 && (p1 - theirs).norm() < 0.03);
            } else {
                assert!(
                    apart > 1.0,
                    "{name}: flip {flip:?} puts the stations only {apart:.3} m apart"
                );
            }
        }
    }
}

#[test]
fn a_wrap_of_the_32_bit_timecodes_mid_recording_changes_nothing() {
    // The same recording with every timecode shifted so the counter wraps in the middle.
    use std::io::Read;
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(REC).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    let first = text
        .lines()
        .find_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.len() > 4 && f[2] == "C").then(|| f[4].parse::<u64>().unwrap())
        })
        .unwrap();
    // Wrap 8 s in.
    let shift = (1u64 << 32) - first - 8 * 48_000_000;
    let shifted: String = text
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split_whitespace().map(str::to_string).collect();
            let at = match f.get(2).map(String::as_str) {
                Some("C") => Some(4),
                Some("A") => Some(5),
                _ => None,
            };
            if let Some(i) = at.filter(|&i| i < f.len()) {
                if let Ok(t) = f[i].parse::<u64>() {
                    f[i] = ((t + shift) % (1 << 32)).to_string();
                }
            }
            f.join(" ") + "\n"
        })
        .collect();
    let rec = libsurvive::Recording::parse(&shifted);
    let original = libsurvive::read(Path::new(REC)).unwrap();
    for (name, dev) in &rec.devices {
        if dev.pulses.is_empty() {
            continue;
        }
        assert_eq!(dev.wraps, 1, "{name}");
        let (a, b) = (
            decode_recording(&dev.lhs_bytes()),
            decode_recording(&original.devices[name].lhs_bytes()),
        );
        assert_eq!(a.hits.len(), b.hits.len(), "{name}");
        let same = a.hits.iter().zip(&b.hits).all(|(x, y)| {
            (x.channel, x.axis, x.slot) == (y.channel, y.axis, y.slot) && (x.angle - y.angle).abs() < 1e-9
        });
        assert!(same, "{name}: hits differ after the wrap");
        assert_eq!(a.base_stations[0].frames, b.base_stations[0].frames);
    }
}

#[test]
fn export_then_import_gives_the_same_frame() {
    // The imported tracker's frame, exported as a libsurvive configuration, put into a
    // recording with the tracker's raw light, and imported again: the same sensors.
    let dir = tempfile::tempdir().unwrap();
    let first = dir.path().join("first");
    assert!(
        lighthouse(&["import", "libsurvive", REC, "--out", first.to_str().unwrap()])
            .status
            .success()
    );
    for (name, dev) in devices() {
        let frame_path = first.join(format!("{name}.frame.toml"));
        let config = dir.path().join(format!("{name}.json"));
        let o = lighthouse(&[
            "export",
            "libsurvive",
            "--frame",
            frame_path.to_str().unwrap(),
            "--out",
            config.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&config).unwrap()).unwrap();
        let mut rec = format!("0.5 {name} CONFIG {}\n", serde_json::to_string(&json).unwrap());
        for p in &dev.pulses {
            rec += &format!(
                "{} {name} C {} {} {}\n",
                p.time, p.channel, p.rise as u32, p.length
            );
        }
        let rec_path = dir.path().join("again.rec");
        std::fs::write(&rec_path, rec).unwrap();
        let again = dir.path().join("again");
        let o = lighthouse(&[
            "import",
            "libsurvive",
            rec_path.to_str().unwrap(),
            "--out",
            again.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let a = lighthouse::io::frame_file::read_object(&frame_path).unwrap();
        let b = lighthouse::io::frame_file::read_object(&again.join(format!("{name}.frame.toml"))).unwrap();
        assert_eq!(a.sensors.len(), b.sensors.len());
        for (x, y) in a.sensors.iter().zip(&b.sensors) {
            assert_eq!(
                (x.channel, x.position, x.normal),
                (y.channel, y.position, y.normal),
                "{name}"
            );
        }
    }
}

#[test]
fn the_live_decoder_agrees_with_the_batch_decoder_on_real_light() {
    for (name, dev) in devices() {
        let bytes = dev.lhs_bytes();
        let batch = decode_recording(&bytes);
        let mut live = lighthouse_decode::LiveDecoder::new();
        let mut hits = Vec::new();
        let mut sink = |e: lighthouse_decode::LiveEvent| {
            if let lighthouse_decode::LiveEvent::Window { hits: h, .. } = e {
                hits.extend(h);
            }
        };
        for chunk in bytes.chunks(97) {
            live.push(chunk, &mut sink);
        }
        live.finish(&mut sink);
        assert_eq!(live.mode(), lighthouse_decode::Mode::TwoStations, "{name}");
        // The first windows come before two stations are known: compare after the first 0.1 s.
        let late = |h: &&lighthouse_decode::Hit| h.time > 0.1;
        let (a, b): (Vec<_>, Vec<_>) = (
            hits.iter().filter(late).collect(),
            batch.hits.iter().filter(late).collect(),
        );
        assert_eq!(a.len(), b.len(), "{name}");
        // A window's period is its rotor's momentary speed. The rotors of real stations wander
        // (their speeds vary by ~10 ppm over a second): the batch decoder follows each rotor with
        // a curve centred on the window, the live one with a line through its last ~0.2 s, so
        // the live angles lag the wander by ~10 µrad RMS.
        let (mut worst, mut sum, mut n) = (0.0f64, 0.0, 0);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(
                (x.window, x.channel, x.axis, x.slot),
                (y.window, y.channel, y.axis, y.slot),
                "{name}"
            );
            if x.time > 2.0 {
                let e = (x.angle - y.angle).abs();
                worst = worst.max(e);
                sum += e * e;
                n += 1;
            }
        }
        let rms = (sum / n as f64).sqrt();
        eprintln!(
            "{name}: live and batch hits agree; angles after 2 s differ by {:.2} µrad RMS, {:.2} µrad at most",
            rms * 1e6,
            worst * 1e6
        );
        assert!(
            rms < 12e-6 && worst < 80e-6,
            "{name}: {rms:e} RMS, {worst:e} worst"
        );
        for slot in 0..2 {
            assert_eq!(
                live.stations()[slot].frames,
                batch.base_stations[slot].frames,
                "{name}: slot {slot}"
            );
        }
    }
}

#[test]
fn the_sensor_that_stays_off_is_flagged_without_being_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("imported");
    assert!(
        lighthouse(&["import", "libsurvive", REC, "--out", out.to_str().unwrap()])
            .status
            .success()
    );
    for (name, _) in devices() {
        let frame = lighthouse::io::frame_file::read_object(&out.join(format!("{name}.frame.toml"))).unwrap();
        let object: Vec<_> = frame.sensors.iter().map(|s| (s.channel, s.position)).collect();
        let d = decode_recording(&std::fs::read(out.join(format!("{name}.lhs"))).unwrap());
        let mut flagged = Vec::new();
        for slot in lighthouse_lh1::Slot::BOTH {
            let st = d.station_samples(
                &lighthouse_decode::SampleOptions {
                    slot: Some(slot),
                    ..Default::default()
                },
                &[],
            );
            let a = lighthouse_geometry::consistency::sensor_agreement(
                &object,
                &lighthouse::validate::image_samples(&st.samples),
            );
            for s in a.iter().filter(|s| s.flagged) {
                eprintln!(
                    "{name}: station 0x{:08X}: sensor on channel {} off by ({:.0}, {:.0}) µrad, left out of {} of {} poses",
                    d.station_info(slot).unwrap().id,
                    s.channel,
                    s.median_offset[0] * 1e6,
                    s.median_offset[1] * 1e6,
                    s.left_out,
                    s.samples
                );
                flagged.push((slot, s.channel));
            }
        }
        // The recording's README: one sensor, seen from one station, ~1 mrad off.
        assert_eq!(flagged.len(), 1, "{name}: {flagged:?}");
    }
}

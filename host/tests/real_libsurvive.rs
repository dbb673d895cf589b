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

//! The simulator's rotors against the real recording's (`data/real/libsurvive-lh1`, a Vive
//! tracker in front of two stations in A/B mode): the same statistics of the decoded flash
//! times of both, through the same decoder. Where the numbers for `rotor_wander` in the shipped
//! scenes come from, and the check that the simulation still looks like it.

use lighthouse::io::libsurvive;
use lighthouse_decode::{decode_recording, Decoded};
use lighthouse_sim::{simulate, Scene, SimOptions};
use std::path::Path;

const REC: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../data/real/libsurvive-lh1/T20.rec.gz"
);

/// Per slot, in ticks of 48 MHz: RMS off a straight line through the slot's flash times; RMS
/// second difference of consecutive flashes; RMS difference of flashes 2, 20 and 60 windows
/// apart (the same rotor's).
#[derive(Debug)]
struct RotorStats {
    line: f64,
    second: f64,
    lags: [f64; 3],
}

fn rotor_stats(d: &Decoded) -> Vec<RotorStats> {
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let to_48 = 48e6 / d.clock_hz;
    (0..2)
        .map(|slot| {
            // (window number, rise): numbered from the nominal window, so lost flashes leave gaps.
            let rises: Vec<f64> = d
                .flashes
                .iter()
                .filter(|f| f.slot.index() == slot)
                .map(|f| f.rise)
                .collect();
            let nominal = lighthouse_lh1::WINDOW_S * d.clock_hz;
            let pts: Vec<(f64, f64)> = rises
                .iter()
                .map(|r| (((r - rises[0]) / nominal).round(), r * to_48))
                .collect();
            let n = pts.len() as f64;
            let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
            let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
            let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
            let b = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
            // Residuals by window number (lost flashes: none).
            let last = pts.last().unwrap().0 as usize;
            let mut res: Vec<Option<f64>> = vec![None; last + 1];
            for p in &pts {
                res[p.0 as usize] = Some(p.1 - my - b * (p.0 - mx));
            }
            let pairs = |l: usize| -> Vec<f64> {
                (0..res.len().saturating_sub(l))
                    .filter_map(|k| Some(res[k + l]? - res[k]?))
                    .collect()
            };
            let lag = |l: usize| rms(&pairs(l));
            let d2: Vec<f64> = (0..res.len().saturating_sub(2))
                .filter_map(|k| Some(res[k]? - 2.0 * res[k + 1]? + res[k + 2]?))
                .collect();
            let all: Vec<f64> = res.iter().flatten().copied().collect();
            RotorStats {
                line: rms(&all),
                second: rms(&d2),
                lags: [lag(2), lag(20), lag(60)],
            }
        })
        .collect()
}

/// What both recordings must show: flash trains that leave a line by ~1–2 µs, consecutive
/// flashes of different rotors µs apart, the same rotor smooth from one turn to the next.
fn assert_rotor_like(s: &[RotorStats], what: &str) {
    for (slot, r) in s.iter().enumerate() {
        assert!((40.0..150.0).contains(&r.line), "{what} slot {slot}: {r:?}");
        assert!(r.second > 1.5 * r.line, "{what} slot {slot}: {r:?}");
        assert!(
            r.lags[0] < 20.0 && r.lags[2] > 5.0 * r.lags[0],
            "{what} slot {slot}: {r:?}"
        );
    }
}

#[test]
fn simulated_rotors_wander_like_the_real_ones() {
    let rec = libsurvive::read(Path::new(REC)).unwrap();
    let (_, dev) = rec
        .devices
        .into_iter()
        .find(|(_, d)| !d.pulses.is_empty())
        .unwrap();
    let real = decode_recording(&dev.lhs_bytes());
    // The real recording loses no flash: 1,890 a station in 16 s.
    assert!(real
        .base_stations
        .iter()
        .all(|b| b.lost_flashes == 0 && b.flashes > 1800));
    let real = rotor_stats(&real);
    println!("real: {real:?}");
    assert_rotor_like(&real, "real recording");

    let mut scene = Scene::shipped_named("two-stations").unwrap();
    scene.swivel.legs = Some(vec!["l1".into()]);
    let ex = simulate(
        &scene,
        &SimOptions {
            duration: Some(16.0),
            ..Default::default()
        },
    )
    .unwrap();
    let sim = rotor_stats(&decode_recording(&ex.recordings[0].1));
    println!("simulated: {sim:?}");
    assert_rotor_like(&sim, "two-stations scene");
    for (r, s) in real.iter().zip(&sim) {
        assert!((s.line / r.line - 1.0).abs() < 0.5, "{r:?} vs {s:?}");
        assert!((s.lags[2] / r.lags[2] - 1.0).abs() < 0.5, "{r:?} vs {s:?}");
    }
}

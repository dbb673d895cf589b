//! End to end: simulated world → gateware model bytes → host LH1 decoder → angles (the calibration
//! of whole scenes is `scenes_calibrate.rs`).

use lighthouse_decode::decode_recording;
use lighthouse_sim::{simulate, Scene, SimOptions};
use std::collections::HashMap;

fn opts(duration: Option<f64>) -> SimOptions {
    SimOptions {
        seed: Some(7),
        turns: None,
        duration,
        gateware: false,
        progress: false,
    }
}

#[test]
fn host_decoder_reads_the_simulators_angles_within_the_tick_quantisation() {
    // 8 s: an OOTX frame takes ~3.5 s, and the first may start mid-frame.
    // Noise-free edges, but factory calibration and a 30 ppm gateware clock as in the scene.
    let mut scene = Scene::paper();
    scene.sensors.edge_jitter = 0.0;
    let ex = simulate(&scene, &opts(Some(8.0))).unwrap();
    for ((leg, bytes), run) in ex.recordings.iter().zip(&ex.runs) {
        let d = decode_recording(bytes);
        assert_eq!(d.stats.bad_frames(), 0, "{leg}");
        assert_eq!(d.info().map(|i| i.id), Some(ex.truth.base_station_id), "{leg}");
        let ours: HashMap<(u64, u8, lighthouse_lh1::Axis), f64> = d
            .hits
            .iter()
            .map(|h| ((h.window, h.channel, h.axis), h.angle))
            .collect();
        assert_eq!(ours.len(), run.hits.len(), "{leg}: every true hit decoded once");
        let mut worst = 0.0f64;
        for h in &run.hits {
            let a = ours
                .get(&(h.window as u64, h.channel, h.axis))
                .unwrap_or_else(|| panic!("{leg}: hit {h:?} not decoded"));
            worst = worst.max((a - h.angle).abs());
        }
        // One 20 ns tick is 7.5 µrad of sweep; the centre of a hit is known to half a tick.
        assert!(worst < 10e-6, "{leg}: worst angle error {worst:e}");
    }
}

#[test]
fn a_gateware_clock_100_ppm_off_is_tracked() {
    for ppm in [-100.0, 100.0] {
        let mut scene = Scene::paper();
        scene.sensors.edge_jitter = 0.0;
        scene.gateware.clock_ppm = ppm;
        let ex = simulate(&scene, &opts(Some(2.0))).unwrap();
        let (bytes, run) = (&ex.recordings[0].1, &ex.runs[0]);
        let d = decode_recording(bytes);
        let measured = d.window_period / lighthouse_lh1::WINDOW_S - 1.0;
        assert!(
            (measured * 1e6 - ppm).abs() < 1.0,
            "{ppm} ppm measured as {:.2}",
            measured * 1e6
        );
        let ours: HashMap<(u64, u8, lighthouse_lh1::Axis), f64> = d
            .hits
            .iter()
            .map(|h| ((h.window, h.channel, h.axis), h.angle))
            .collect();
        let worst = run
            .hits
            .iter()
            .map(|h| (ours[&(h.window as u64, h.channel, h.axis)] - h.angle).abs())
            .fold(0.0f64, f64::max);
        assert!(worst < 10e-6, "{ppm} ppm: worst angle error {worst:e}");
    }
}

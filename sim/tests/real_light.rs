//! The simulator's real light against the facts measured on a real recording
//! (`data/real/libsurvive-lh1/README.md`, `shared/spec/lighthouse-v1.md`): rise spread, falls,
//! wrong codes of single pulses, few-sensor and lost flashes, the two stations' flash offset,
//! the window sequence, rotor wander and jitter, biased sensors — and that none of it touches
//! the published scenes.

use lighthouse_lh1::{Axis, SyncCode, SYNC_MAX_S};
use lighthouse_sim::{simulate, Experiment, Run, Scene, SimOptions};

fn run(scene: &Scene, duration: f64, seed: u64) -> Experiment {
    let opts = SimOptions {
        seed: Some(seed),
        duration: Some(duration),
        ..Default::default()
    };
    simulate(scene, &opts).expect("simulation")
}

fn one_leg(name: &str) -> Scene {
    let mut s = Scene::shipped_named(name).unwrap();
    if s.free.is_none() {
        s.swivel.legs = Some(vec!["l1".into()]);
    }
    s
}

/// FNV-1a, 64 bits.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// The recordings of the scenes whose figures are published do not move: the bytes of leg l1,
/// 25 s, as the simulator made them before the real light existed.
#[test]
fn the_published_scenes_give_the_same_bytes() {
    for (name, len, hash) in [
        ("paper", 266_613, 0xd030_f9a1_455e_edadu64),
        ("wide", 266_525, 0xe3e6_7611_9d3c_f75e),
        ("six", 377_427, 0x6ea1_cf81_8041_e507),
    ] {
        let ex = run(&one_leg(name), 25.0, Scene::shipped_named(name).unwrap().seed);
        let bytes = &ex.recordings[0].1;
        assert_eq!((bytes.len(), fnv(bytes)), (len, hash), "{name}");
    }
}

/// One flash: window, station, and the sync pulses of the sensors that caught it as (rise,
/// end) in ticks.
type FlashPulses = (usize, usize, Vec<(u64, u64)>);

/// Every flash of a run.
fn flash_pulses(run: &Run, hz: f64) -> Vec<FlashPulses> {
    let tb = run.time_base;
    let mut out = Vec::new();
    for w in &run.windows {
        for (si, &tf) in w.flash_times.iter().enumerate() {
            let start = tb.tick(tf) - 2.0;
            let stop = start + SYNC_MAX_S * hz;
            let p: Vec<(u64, u64)> = run
                .pulses
                .iter()
                .filter(|p| (p.start as f64) >= start && (p.start as f64) <= stop)
                .map(|p| (p.start, p.end))
                .collect();
            assert_eq!(p.len(), w.caught[si], "window {} station {si}", w.index);
            out.push((w.index, si, p));
        }
    }
    out
}

#[derive(Debug, Default)]
struct LightStats {
    flashes: usize,
    lost: usize,
    few: usize,
    max_rise_spread: u64,
    p99_rise_spread: u64,
    max_fall_spread: u64,
    wrong_code: f64,
    offset_p1: f64,
    offset_p99: f64,
}

fn stats(ex: &Experiment) -> LightStats {
    let hz = ex.truth.gateware.clock_hz as f64;
    let run = &ex.runs[0];
    let mut s = LightStats::default();
    let (mut singles, mut wrong) = (0usize, 0usize);
    let mut spreads = Vec::new();
    for (k, si, p) in flash_pulses(run, hz) {
        s.flashes += 1;
        if p.is_empty() {
            s.lost += 1;
            continue;
        }
        if p.len() <= 3 {
            s.few += 1;
        }
        let code = run.windows[k].codes[si];
        for &(a, b) in &p {
            singles += 1;
            if SyncCode::nearest((b - a) as f64 / hz).0 != code {
                wrong += 1;
            }
        }
        if p.len() >= 2 {
            let rises = p.iter().map(|x| x.0);
            let falls = p.iter().map(|x| x.1);
            spreads.push(rises.clone().max().unwrap() - rises.min().unwrap());
            s.max_fall_spread = s
                .max_fall_spread
                .max(falls.clone().max().unwrap() - falls.min().unwrap());
        }
    }
    spreads.sort();
    s.max_rise_spread = spreads.last().copied().unwrap_or(0);
    s.p99_rise_spread = spreads.get(spreads.len() * 99 / 100).copied().unwrap_or(0);
    s.wrong_code = wrong as f64 / singles as f64;
    let mut off: Vec<f64> = run
        .windows
        .iter()
        .filter(|w| w.flash_times.len() == 2)
        .map(|w| (w.flash_times[1] - w.flash_times[0]) * 48e6)
        .collect();
    off.sort_by(f64::total_cmp);
    if !off.is_empty() {
        s.offset_p1 = off[off.len() / 100];
        s.offset_p99 = off[off.len() * 99 / 100];
    }
    s
}

/// Rise spread, falls, wrong codes, few-sensor and lost flashes as on the real recording.
#[test]
fn real_light_looks_like_the_recording() {
    for name in ["two-stations", "wand"] {
        let ex = run(&one_leg(name), 30.0, 4);
        let s = stats(&ex);
        println!("{name}: {s:?}");
        // Rises of one flash spread by up to ~3,000 ticks at 48 MHz, falls within ~80.
        assert!((1500..=3000).contains(&s.max_rise_spread), "{name}: {s:?}");
        assert!(s.max_fall_spread <= 80, "{name}: {s:?}");
        // 7–23 % of single pulses round to a wrong code.
        assert!((0.05..=0.3).contains(&s.wrong_code), "{name}: {s:?}");
        // Some flashes only a few sensors catch; a few are lost (0.5 % per station, 0.2 % of
        // the windows, and the flashes every sensor missed; the real recording lost none of its
        // 3,780, but other recordings do).
        assert!(s.few as f64 > 0.01 * s.flashes as f64, "{name}: {s:?}");
        let lost = s.lost as f64 / s.flashes as f64;
        assert!((0.003..0.015).contains(&lost), "{name}: lost {lost}");
        // Slot 1 flashes 19,600–20,430 ticks after slot 0 on the real recording (p1–p99).
        assert!(s.offset_p1 > 19_300.0 && s.offset_p99 < 20_700.0, "{name}: {s:?}");
        assert!(s.offset_p99 - s.offset_p1 > 400.0, "{name}: {s:?}");
    }
}

/// The window sequence A-axis0, A-axis1, B-axis0, B-axis1, both flashes with the window's
/// axis, the skip bit on the station that does not sweep, each sweep timed from its own flash.
#[test]
fn two_stations_sweep_in_the_real_order_from_their_own_flashes() {
    let ex = run(&one_leg("two-stations"), 5.0, 8);
    let r = &ex.runs[0];
    for (k, w) in r.windows.iter().enumerate() {
        let next = &r.windows[(k + 1).min(r.windows.len() - 1)];
        if k + 1 < r.windows.len() {
            assert_eq!(next.axis, w.axis.other());
            assert_eq!(next.station == w.station, w.axis == Axis::Theta, "window {k}");
        }
        for (si, c) in w.codes.iter().enumerate() {
            assert_eq!((c.axis, c.skip), (w.axis, si != w.station));
        }
    }
    for h in &r.hits {
        let w = &r.windows[h.window];
        assert_eq!((h.station, h.axis), (w.station, w.axis));
        assert_eq!(h.sync_time, w.flash_times[h.station]);
        assert_eq!(h.jitter, w.sweep_jitter);
    }
}

/// The truth of a hit: the ideal angles, the distorted one (the station's own factory
/// calibration through `Fcal::distort`), the sensor's bias from that station only, the
/// window's jitter, and their sum as what a decoder reads.
#[test]
fn hit_truth_is_ideal_then_fcal_then_bias_and_jitter() {
    let ex = run(&one_leg("two-stations"), 10.0, 3);
    let r = &ex.runs[0];
    let (mut biased, mut jitter2, mut windows) = (0, 0.0, std::collections::BTreeSet::new());
    for h in &r.hits {
        let p = h.position_c;
        assert!((h.ideal[0] - p.x().atan2(p.z())).abs() < 1e-12);
        assert!((h.ideal[1] - p.y().atan2(p.z())).abs() < 1e-12);
        let fcal = ex.truth.stations[h.station].fcal;
        assert_eq!(h.distorted, fcal.distort(h.ideal)[h.axis.index()]);
        assert_eq!(h.angle, h.distorted + h.bias + h.jitter);
        let want = if (h.channel, h.station) == (2, 1) {
            [0.8e-3, 0.6e-3][h.axis.index()]
        } else {
            0.0
        };
        assert_eq!(h.bias, want);
        biased += (h.bias != 0.0) as usize;
        if windows.insert(h.window) {
            jitter2 += h.jitter * h.jitter;
        }
    }
    assert!(biased > 100);
    let rms = (jitter2 / windows.len() as f64).sqrt();
    assert!((rms / 30e-6 - 1.0).abs() < 0.15, "sweep jitter {rms:e}");
    // The two stations' calibrations differ (the real recording's two).
    assert_ne!(ex.truth.stations[0].fcal, ex.truth.stations[1].fcal);
    assert!((ex.truth.stations[1].fcal.phase[0] - 0.058624).abs() < 1e-4);
}

/// Each station's two rotors wander on their own, and each window's flash with the rotor that
/// sweeps next. Measured on the real recording (48 MHz ticks, slot 0 / slot 1, 16 s): flash
/// times off a straight line by 91 / 71 ticks RMS; the second difference of consecutive flashes
/// 272 / 199 ticks (consecutive flashes are of different rotors), while the same rotor's flashes
/// differ by 10 / 8 ticks two windows apart, 76 / 57 twenty apart, 132 / 99 sixty apart.
#[test]
fn each_rotor_wanders_smoothly_and_on_its_own() {
    let ex = run(&one_leg("two-stations"), 16.0, 4);
    let r = &ex.runs[0];
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    for (si, line_want) in [(0usize, 91.0), (1, 71.0)] {
        let ys: Vec<f64> = r.windows.iter().map(|w| w.flash_times[si] * 48e6).collect();
        let n = ys.len() as f64;
        let mx = (n - 1.0) / 2.0;
        let my = ys.iter().sum::<f64>() / n;
        let sxx: f64 = (0..ys.len()).map(|i| (i as f64 - mx).powi(2)).sum();
        let b = ys
            .iter()
            .enumerate()
            .map(|(i, y)| (i as f64 - mx) * (y - my))
            .sum::<f64>()
            / sxx;
        let res: Vec<f64> = ys
            .iter()
            .enumerate()
            .map(|(i, y)| y - my - b * (i as f64 - mx))
            .collect();
        let lag = |l: usize| {
            rms(&(0..res.len() - l)
                .map(|k| res[k + l] - res[k])
                .collect::<Vec<_>>())
        };
        let d2: Vec<f64> = res.windows(3).map(|w| w[0] - 2.0 * w[1] + w[2]).collect();
        let (line, second) = (rms(&res), rms(&d2));
        println!(
            "station {si}: {line:.0} ticks off a line ({:.0} µrad), consecutive 2nd difference {second:.0}, \
             same rotor {:.1} / {:.1} / {:.1} ticks 2 / 20 / 60 windows apart",
            line / 48e6 * lighthouse_lh1::OMEGA * 1e6,
            lag(2),
            lag(20),
            lag(60)
        );
        assert!(
            line > 0.6 * line_want && line < 1.5 * line_want,
            "station {si}: {line}"
        );
        assert!(second > 1.5 * line, "station {si}: the two rotors wander apart");
        assert!(lag(2) < 20.0 && lag(2) > 2.0, "station {si}: {}", lag(2));
        assert!(lag(60) > 5.0 * lag(2), "station {si}: smooth, not white");
    }
}

/// Every real-light key at its default is the ideal light: the published scenes have none.
#[test]
fn the_published_scenes_have_ideal_light() {
    for name in ["paper", "wide", "six"] {
        let s = Scene::shipped_named(name).unwrap();
        assert_eq!(s.ideal_light(), s, "{name}");
    }
    let t = Scene::shipped_named("two-stations").unwrap();
    assert_ne!(t.ideal_light(), t);
}

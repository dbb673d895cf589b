//! The LH1 decoder (`lighthouse-decode`) on simulated real light: each effect the real recording
//! shows (`data/real/libsurvive-lh1/README.md`), alone, decodes right — every sweep hit the
//! simulator made is decoded once, from the station that swept, within 10 µrad of the angle a
//! perfect decoder reads (the simulator's truth: the factory-distorted angle, plus a biased
//! sensor's bias and the window's sweep jitter, which are in the light) — and so does the
//! shipped `two-stations` scene with all of them at once, both OOTX ids included.
//!
//! Edge jitter is off in these cases (`sensors.edge_jitter = 0`) so that 10 µrad is the tick
//! quantisation (7.85 µrad at 48 MHz, 7.5 at 50 MHz), not noise; the figure with the scene's
//! own 10 ns of jitter is printed by the acceptance test.

use std::collections::HashMap;

use lighthouse_decode::{decode_recording, Decoded, Mode};
use lighthouse_lh1::{Axis, Slot, SyncCode, SYNC_MAX_S};
use lighthouse_sim::scene::BiasSpec;
use lighthouse_sim::{simulate, Experiment, Run, Scene, SimOptions};

/// 10 µrad: a tick (7.85 µrad at 48 MHz) and the half-tick of a hit's centre.
const TOLERANCE: f64 = 10e-6;

fn simulated(scene: &Scene, duration: f64, seed: u64) -> Experiment {
    let opts = SimOptions {
        seed: Some(seed),
        duration: Some(duration),
        ..Default::default()
    };
    simulate(scene, &opts).expect("simulation")
}

/// One leg of a shipped scene, in ideal light and without edge jitter: the base each case adds
/// one effect to.
fn base(name: &str) -> Scene {
    let mut s = Scene::shipped_named(name).unwrap().ideal_light();
    s.swivel.legs = Some(vec!["l1".into()]);
    s.sensors.edge_jitter = 0.0;
    s
}

/// How the decoded hits compare with the simulator's.
#[derive(Debug, Default)]
struct Comparison {
    truth: usize,
    decoded: usize,
    matched: usize,
    /// True hits in windows before the decoder's first window (their flash was lost, and no
    /// earlier one can stand in for it).
    before_first: usize,
    /// True hits not decoded although they came after the first decoded window.
    missing: usize,
    /// Decoded hits no true hit explains.
    extra: usize,
    wrong_station: usize,
    worst: f64,
    /// Worst in the windows whose sweeping flash was lost (timed by inference), and in the others.
    worst_inferred: f64,
    worst_seen: f64,
    rms: f64,
    /// Worst |decoded − truth| per (slot, channel).
    worst_by_sensor: HashMap<(u8, u8), f64>,
}

impl Comparison {
    fn assert_right(&self, what: &str) {
        assert_eq!(self.missing, 0, "{what}: {self:?}");
        assert_eq!(self.extra, 0, "{what}: {self:?}");
        assert_eq!(self.wrong_station, 0, "{what}: {self:?}");
        // No decoded hit stands for two true ones.
        assert_eq!(self.decoded, self.matched + self.extra, "{what}: {self:?}");
        assert!(self.before_first * 50 <= self.truth, "{what}: {self:?}");
        assert!(
            self.worst <= TOLERANCE,
            "{what}: worst {:.2} µrad; {self:?}",
            self.worst * 1e6
        );
        assert!(self.matched > 1000, "{what}: {self:?}");
    }
}

/// Matches every true hit of `run` to the decoded hit of the same sensor and axis closest in
/// time (within 1 ms; the same sensor's next hit on that axis is ≥ 8 ms away) and compares.
fn compare(run: &Run, d: &Decoded) -> Comparison {
    let tb = run.time_base;
    assert_eq!(tb.origin, d.origin, "the truth's time base is the decoder's");
    let mut by_sensor: HashMap<(u8, Axis), Vec<(f64, usize)>> = HashMap::new();
    for (i, h) in d.hits.iter().enumerate() {
        by_sensor
            .entry((h.channel, h.axis))
            .or_default()
            .push((h.time, i));
    }
    let first = d.windows.first().map_or(f64::INFINITY, |w| w.t0);
    let mut used = vec![false; d.hits.len()];
    let mut c = Comparison {
        truth: run.hits.len(),
        decoded: d.hits.len(),
        ..Default::default()
    };
    let mut sq = 0.0;
    for h in &run.hits {
        let t = tb.seconds(h.time);
        let found = by_sensor.get(&(h.channel, h.axis)).and_then(|v| {
            let k = v.partition_point(|x| x.0 < t);
            [k.checked_sub(1), Some(k)]
                .into_iter()
                .flatten()
                .filter_map(|j| v.get(j))
                .filter(|x| (x.0 - t).abs() < 1e-3)
                .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                .map(|x| x.1)
        });
        let Some(i) = found else {
            if tb.seconds(h.sync_time) < first - 1e-4 {
                c.before_first += 1;
            } else {
                c.missing += 1;
            }
            continue;
        };
        used[i] = true;
        c.matched += 1;
        let got = &d.hits[i];
        if got.slot != h.slot() {
            c.wrong_station += 1;
            continue;
        }
        let e = (got.angle - h.angle).abs();
        sq += e * e;
        c.worst = c.worst.max(e);
        if run.windows[h.window].caught[h.station] == 0 {
            c.worst_inferred = c.worst_inferred.max(e);
        } else {
            c.worst_seen = c.worst_seen.max(e);
        }
        let w = c.worst_by_sensor.entry((h.station as u8, h.channel)).or_default();
        *w = w.max(e);
    }
    c.extra = used.iter().filter(|u| !**u).count();
    c.rms = (sq / c.matched.max(1) as f64).sqrt();
    c
}

/// The OOTX ids decoded per slot are the simulator's stations' ids.
fn assert_ids(ex: &Experiment, d: &Decoded, what: &str) {
    for (i, st) in ex.truth.stations.iter().enumerate() {
        let slot = if i == 0 { Slot::First } else { Slot::Second };
        let got = d
            .base_stations
            .iter()
            .find(|b| b.slot == slot)
            .and_then(|b| b.info.as_ref())
            .map(|info| info.id);
        assert_eq!(got, Some(st.id), "{what}: station in slot {slot}");
    }
}

/// Decodes the one recording of `ex` and compares it with the truth.
fn decode_and_compare(ex: &Experiment, what: &str) -> (Decoded, Comparison) {
    let d = decode_recording(&ex.recordings[0].1);
    assert_eq!(d.stats.bad_frames(), 0, "{what}");
    let c = compare(&ex.runs[0], &d);
    println!(
        "{what}: {} true hits, {} matched, {} before the first window, worst {:.2} µrad ({:.2} where the \
         sweeping flash was seen, {:.2} where it was lost), RMS {:.2} µrad",
        c.truth,
        c.matched,
        c.before_first,
        c.worst * 1e6,
        c.worst_seen * 1e6,
        c.worst_inferred * 1e6,
        c.rms * 1e6
    );
    (d, c)
}

/// What the light of one run looks like: per flash, the sync pulses that caught it.
#[derive(Debug, Default)]
struct Light {
    flashes: usize,
    lost: usize,
    /// Flashes caught by 1 or 2 sensors.
    few: usize,
    max_rise_spread: u64,
    /// Share of single sync pulses whose length rounds to another code than the flash's.
    wrong_code: f64,
}

fn light(ex: &Experiment) -> Light {
    let run = &ex.runs[0];
    let hz = run.time_base.clock_hz;
    let mut l = Light::default();
    let (mut singles, mut wrong) = (0usize, 0usize);
    for w in &run.windows {
        for (si, &tf) in w.flash_times.iter().enumerate() {
            let start = run.time_base.tick(tf) - 2.0;
            let p: Vec<_> = run
                .pulses
                .iter()
                .filter(|p| (p.start as f64) >= start && (p.start as f64) <= start + SYNC_MAX_S * hz)
                .collect();
            l.flashes += 1;
            match p.len() {
                0 => l.lost += 1,
                1 | 2 => l.few += 1,
                _ => {}
            }
            for q in &p {
                singles += 1;
                wrong += (SyncCode::nearest((q.end - q.start) as f64 / hz).0 != w.codes[si]) as usize;
            }
            if let (Some(a), Some(b)) = (p.iter().map(|q| q.start).min(), p.iter().map(|q| q.start).max()) {
                l.max_rise_spread = l.max_rise_spread.max(b - a);
            }
        }
    }
    l.wrong_code = wrong as f64 / singles.max(1) as f64;
    l
}

/// The paper scene with weakly lit sensors: a flash threshold at `threshold` (the frame is lit
/// at L ≈ 0.5: 1 m away, 60° incidence), a 10 µs flash rise, and `flicker` decades of light
/// noise per sensor and flash.
fn weak_light(threshold: f64, flicker: f64) -> Scene {
    let mut s = base("paper");
    s.sensors.light_noise = flicker;
    s.sensors.sync_threshold = threshold;
    s.sensors.sync_rise_time = 10e-6;
    s
}

#[test]
fn rise_spread_late_weak_sensors() {
    // Rises up to ~2,200 ticks at 50 MHz after the flash start, 16 % of single pulses of a
    // wrong code; the same sensor is the best lit in every flash (no flicker).
    let ex = simulated(&weak_light(0.3, 0.0), 10.0, 1);
    let l = light(&ex);
    println!("rise spread: {l:?}");
    assert!(l.max_rise_spread > 2000, "{l:?}");
    assert!(l.wrong_code > 0.1, "{l:?}");
    let (d, c) = decode_and_compare(&ex, "rise spread");
    c.assert_right("rise spread");
    assert_ids(&ex, &d, "rise spread");
}

/// The same light flickering from flash to flash (0.15 decade), so the best-lit sensor changes:
/// a sensor that is usually late must not teach the decoder a stretch that misreads its own
/// full-length pulse when it is the longest (it did, for 3 % of the flashes, until the decoder
/// learnt stretches from deciding pulses only).
#[test]
fn rise_spread_with_flicker() {
    let ex = simulated(&weak_light(0.3, 0.15), 10.0, 1);
    let l = light(&ex);
    println!("rise spread with flicker: {l:?}");
    assert!(
        l.max_rise_spread > 2500 && (0.07..=0.23).contains(&l.wrong_code),
        "{l:?}"
    );
    let (d, c) = decode_and_compare(&ex, "rise spread with flicker");
    c.assert_right("rise spread with flicker");
    assert_ids(&ex, &d, "rise spread with flicker");
}

#[test]
fn few_sensor_flashes() {
    // A threshold just below the light: two thirds of the flashes reach only one or two of the
    // four sensors.
    let ex = simulated(&weak_light(0.4, 0.0), 10.0, 2);
    let l = light(&ex);
    println!("few sensors: {l:?}");
    assert!(l.few * 3 > 2 * l.flashes - 100, "{l:?}");
    let (d, c) = decode_and_compare(&ex, "few-sensor flashes");
    c.assert_right("few-sensor flashes");
    assert_ids(&ex, &d, "few-sensor flashes");
}

/// Few-sensor flashes in flickering light (59 % of the flashes misread before the same fix).
#[test]
fn few_sensor_flashes_with_flicker() {
    let ex = simulated(&weak_light(0.45, 0.1), 10.0, 2);
    let l = light(&ex);
    println!("few sensors with flicker: {l:?}");
    let (d, c) = decode_and_compare(&ex, "few-sensor flashes with flicker");
    c.assert_right("few-sensor flashes with flicker");
    assert_ids(&ex, &d, "few-sensor flashes with flicker");
}

#[test]
fn lost_flashes_whole_windows() {
    // One station. 5 % of the windows without any flash: their time comes from the station's
    // previous flash plus its period, their axis from the A0 A1 cycle.
    let mut s = base("paper");
    s.sensors.window_loss = 0.05;
    let ex = simulated(&s, 10.0, 3);
    let l = light(&ex);
    assert!(l.lost * 30 > l.flashes, "{l:?}");
    let (_, c) = decode_and_compare(&ex, "5 % lost windows");
    c.assert_right("5 % lost windows");
    // The OOTX frame across lost bits, at 0.5 % (12 lost in 10 s).
    s.sensors.window_loss = 0.005;
    let ex = simulated(&s, 10.0, 3);
    let (d, c) = decode_and_compare(&ex, "0.5 % lost windows");
    c.assert_right("0.5 % lost windows");
    assert_ids(&ex, &d, "0.5 % lost windows");
}

#[test]
fn lost_flashes_of_one_station() {
    // Two stations, each losing 10 % of its flashes on its own (and 1 % of the windows both):
    // a window whose sweeper's flash is lost is timed from the sweeping rotor's own flashes around it,
    // never from the other's (whose flash train wanders on its own: 3 µs RMS here).
    let mut s = base("two-stations");
    for st in &mut s.stations {
        st.flash_loss = 0.1;
    }
    s.stations[1].phase_wander = 3e-6;
    s.sensors.window_loss = 0.01;
    let ex = simulated(&s, 12.0, 4);
    let (d, c) = decode_and_compare(&ex, "10 % lost flashes per station");
    assert_eq!(d.mode, Mode::TwoStations);
    c.assert_right("10 % lost flashes per station");
    // The OOTX frames across lost bits, at 1 % per station.
    for st in &mut s.stations {
        st.flash_loss = 0.01;
    }
    s.sensors.window_loss = 0.0;
    let ex = simulated(&s, 12.0, 4);
    let (d, c) = decode_and_compare(&ex, "1 % lost flashes per station");
    c.assert_right("1 % lost flashes per station");
    assert_ids(&ex, &d, "1 % lost flashes per station");
}

/// OOTX across many lost bits: 3 % of each station's flashes (~10 lost bits a frame), and 1 %
/// of the windows with one station (following every value of the lost bits gave up beyond ~6;
/// the decoder now stacks the frame's copies).
#[test]
fn ootx_across_three_percent_lost_flashes_and_one_percent_lost_windows() {
    let mut s = base("two-stations");
    for st in &mut s.stations {
        st.flash_loss = 0.03;
    }
    let ex = simulated(&s, 20.0, 4);
    let (d, c) = decode_and_compare(&ex, "3 % lost flashes per station");
    c.assert_right("3 % lost flashes per station");
    for b in &d.base_stations {
        println!(
            "slot {}: {} frames, {} lost flashes",
            b.slot, b.frames, b.lost_flashes
        );
    }
    assert_ids(&ex, &d, "3 % lost flashes per station");
    let mut s = base("paper");
    s.sensors.window_loss = 0.01;
    let ex = simulated(&s, 10.0, 3);
    let (d, _) = decode_and_compare(&ex, "1 % lost windows");
    assert_ids(&ex, &d, "1 % lost windows");
}

#[test]
fn biased_sensor() {
    // Sensor 1 is 1 mrad off from the station: the decoder reads the light as it is (the bias
    // is in the truth's angle); what the decoded angle misses of the fcal-distorted one is the
    // bias.
    let mut s = base("paper");
    s.sensors.bias = vec![BiasSpec {
        channel: 1,
        station: 0,
        angle: [1e-3, -0.6e-3],
    }];
    let ex = simulated(&s, 10.0, 5);
    let (d, c) = decode_and_compare(&ex, "biased sensor");
    c.assert_right("biased sensor");
    let by_key: HashMap<(u64, u8, Axis), f64> = d
        .hits
        .iter()
        .map(|h| ((h.window, h.channel, h.axis), h.angle))
        .collect();
    for ch in [0u8, 1] {
        for (axis, bias) in [(Axis::Theta, 1e-3), (Axis::Phi, -0.6e-3)] {
            let want = if ch == 1 { bias } else { 0.0 };
            let off: Vec<f64> = ex.runs[0]
                .hits
                .iter()
                .filter(|h| h.channel == ch && h.axis == axis)
                .map(|h| by_key[&(h.window as u64, ch, axis)] - h.distorted)
                .collect();
            let mean = off.iter().sum::<f64>() / off.len() as f64;
            assert!((mean - want).abs() < 2e-6, "channel {ch} {axis:?}: {mean:e}");
        }
    }
    assert_ids(&ex, &d, "biased sensor");
}

#[test]
fn two_stations_in_the_real_order() {
    let ex = simulated(&base("two-stations"), 10.0, 6);
    let (d, c) = decode_and_compare(&ex, "two stations");
    assert_eq!(d.mode, Mode::TwoStations);
    // 20,000 ticks at 48 MHz.
    assert!(
        (d.slot_offset - 20_000.0 / 48e6).abs() < 1e-7,
        "{}",
        d.slot_offset
    );
    c.assert_right("two stations");
    assert_ids(&ex, &d, "two stations");
    // Windows A-axis0, A-axis1, B-axis0, B-axis1, as the simulator swept them.
    let run = &ex.runs[0];
    for w in &d.windows {
        let truth = &run.windows[w.number as usize];
        assert_eq!(
            (w.slot.index(), w.axis),
            (truth.station, truth.axis),
            "window {}",
            w.number
        );
    }
    assert_eq!(d.windows.len(), run.windows.len());
}

#[test]
fn station_wander_and_sweep_jitter() {
    // Each station's flash train wanders slowly on its own (both rotors together, ~10 s) and
    // each window's sweep jitters against its flash (30 µrad RMS): the decoder must time each
    // window from its own flash.
    let mut s = base("two-stations");
    s.stations[0].phase_wander = 1.3e-6;
    s.stations[1].phase_wander = 3e-6;
    for st in &mut s.stations {
        st.sweep_jitter = 30e-6;
    }
    let ex = simulated(&s, 10.0, 7);
    let (_, c) = decode_and_compare(&ex, "station wander and sweep jitter");
    c.assert_right("station wander and sweep jitter");
}

/// The rotors as the real recording shows them: each of a station's two rotors wanders on its
/// own by ~2 µs over ~1.5 s (`rotor_wander`, the shipped scenes' values), its flashes and its
/// speed with it (~10 ppm).
fn with_rotor_wander(mut s: Scene) -> Scene {
    let shipped = Scene::shipped_named("two-stations").unwrap();
    for (st, real) in s.stations.iter_mut().zip(&shipped.stations) {
        st.rotor_wander = real.rotor_wander;
        st.rotor_wander_period = real.rotor_wander_period;
    }
    s
}

#[test]
fn rotor_wander_each_rotor_on_its_own() {
    let ex = simulated(&with_rotor_wander(base("two-stations")), 10.0, 7);
    let (_, c) = decode_and_compare(&ex, "each rotor wandering on its own");
    c.assert_right("each rotor wandering on its own");
}

#[test]
fn lost_flashes_with_rotor_wander() {
    let mut s = with_rotor_wander(base("two-stations"));
    for st in &mut s.stations {
        st.flash_loss = 0.1;
    }
    let ex = simulated(&s, 12.0, 4);
    let (_, c) = decode_and_compare(&ex, "lost flashes, rotors wandering");
    c.assert_right("lost flashes, rotors wandering");
}

#[test]
fn clock_offsets_and_a_48_mhz_capture_clock() {
    for (name, hz, ppm) in [
        ("paper", 48_000_000, 25.0),
        ("paper", 48_000_000, -25.0),
        ("paper", 50_000_000, 25.0),
        ("two-stations", 48_000_000, -25.0),
    ] {
        let mut s = base(name);
        s.gateware.clock_hz = hz;
        s.gateware.clock_ppm = ppm;
        let ex = simulated(&s, 6.0, 8);
        let what = format!("{name} at {hz} Hz, {ppm:+} ppm");
        let (d, c) = decode_and_compare(&ex, &what);
        assert_eq!(d.clock_hz, hz as f64, "{what}");
        let measured = (d.window_period / lighthouse_lh1::WINDOW_S - 1.0) * 1e6;
        assert!((measured - ppm).abs() < 1.0, "{what}: measured {measured:.2} ppm");
        c.assert_right(&what);
    }
}

/// Issue 12's acceptance: the shipped `two-stations` scene, all its real light at once (edge
/// jitter aside), decodes to every hit within 10 µrad of the simulator's truth on the right
/// station, and both OOTX ids.
#[test]
fn the_two_stations_scene_decodes_to_the_truth() {
    let mut s = Scene::shipped_named("two-stations").unwrap();
    s.swivel.legs = Some(vec!["l1".into()]);
    s.sensors.edge_jitter = 0.0;
    let ex = simulated(&s, 20.0, s.seed);
    let (d, c) = decode_and_compare(&ex, "two-stations scene");
    assert_ids(&ex, &d, "two-stations scene");
    c.assert_right("two-stations scene");
}

/// A scene with its rotors keeping step: each station's `rotor_wander` moved to `phase_wander`
/// (both rotors together) over ~10 s.
fn steady_rotors(mut s: Scene) -> Scene {
    for st in &mut s.stations {
        st.phase_wander = st.rotor_wander;
        st.phase_wander_period = 10.0;
        st.rotor_wander = 0.0;
    }
    s
}

/// The acceptance with the one effect the decoder does not handle yet taken out: the shipped
/// `two-stations` scene with its rotors keeping step (each station's flash train still wanders,
/// slowly and both rotors together: `phase_wander` 1.9 / 1.5 µs RMS over ~10 s, in place of
/// `rotor_wander`), every other effect of its real light at once: every hit within 10 µrad of
/// the truth on the right station, both OOTX ids.
#[test]
fn the_two_stations_scene_with_steady_rotors_decodes_to_the_truth() {
    let steady = |s: Scene| {
        let mut s = steady_rotors(s);
        s.swivel.legs = Some(vec!["l1".into()]);
        s
    };
    let mut s = steady(Scene::shipped_named("two-stations").unwrap());
    s.sensors.edge_jitter = 0.0;
    let ex = simulated(&s, 20.0, s.seed);
    let l = light(&ex);
    println!("two-stations light: {l:?}");
    assert!(
        l.max_rise_spread > 2000 && l.lost > 0 && l.wrong_code > 0.05,
        "{l:?}"
    );
    let (d, c) = decode_and_compare(&ex, "two-stations scene, steady rotors");
    assert_eq!(d.mode, Mode::TwoStations);
    c.assert_right("two-stations scene, steady rotors");
    assert_ids(&ex, &d, "two-stations scene, steady rotors");
    // With the scene's own 10 ns of edge jitter: the figure, not a pass/fail at 10 µrad.
    let s = steady(Scene::shipped_named("two-stations").unwrap());
    let ex = simulated(&s, 20.0, s.seed);
    let (_, c) = decode_and_compare(&ex, "two-stations scene, steady rotors, 10 ns edge jitter");
    assert_eq!((c.missing, c.extra, c.wrong_station), (0, 0, 0), "{c:?}");
    assert!(c.rms < 10e-6, "{c:?}");
}

/// The shipped scenes with steady rotors on other seeds, and the wand. (Before the decoder
/// learnt a channel's stretch from deciding pulses only, a few flashes' codes were misread
/// here: 4 hits of 14,392 on the wrong axis with two-stations seed 6, 30 and 12 of ~22,000 on
/// the wand.)
#[test]
fn the_shipped_real_light_scenes_with_steady_rotors_decode_to_the_truth_on_every_seed() {
    for (name, seed) in [("two-stations", 6u64), ("wand", 12), ("wand", 13)] {
        let mut s = steady_rotors(Scene::shipped_named(name).unwrap());
        if s.free.is_none() {
            s.swivel.legs = Some(vec!["l1".into()]);
        }
        s.sensors.edge_jitter = 0.0;
        let ex = simulated(&s, 30.0, seed);
        let what = format!("{name}, seed {seed}, steady rotors");
        let (d, c) = decode_and_compare(&ex, &what);
        c.assert_right(&what);
        assert_ids(&ex, &d, &what);
    }
}

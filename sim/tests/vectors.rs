//! Sanity checks against the independent generator's vectors (`shared/vectors/swivel-paper`):
//! the tests' reference decoder reads them to their truth, and the simulator's paper scene
//! produces pulses of the same kind (sync lengths, sweep widths, geometry).

mod common;

use lighthouse_sim::{simulate, Scene, SimOptions};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/vectors/swivel-paper");

fn read(name: &str) -> Option<Vec<u8>> {
    std::fs::read(format!("{DIR}/{name}")).ok()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// (sync stretch over nominal, sweep width) medians in seconds.
fn pulse_shape(d: &common::Decoded) -> (f64, f64) {
    let stretch = d
        .flashes
        .iter()
        .flat_map(|f| {
            f.seen
                .iter()
                .map(move |s| s.2 as f64 / d.clock_hz - f.code.nominal_length_s())
        })
        .collect();
    let widths = d.sweeps.iter().map(|s| s.2 as f64 / d.clock_hz).collect();
    (median(stretch), median(widths))
}

#[test]
fn the_reference_decoder_reads_the_independent_vectors_to_their_truth() {
    let bytes = read("swivel-l1.lhs").expect("the vectors in data/vectors");
    let csv = String::from_utf8(read("l1-hits.csv").unwrap()).unwrap();
    let d = common::decode(&bytes);
    assert!(d.stats.bad_frames() <= 1, "at most the partial first frame");
    let mut hits = d.hits(d.window_ticks(1));
    hits.sort_by_key(|h| (h.flash, h.channel));
    let mut truth: Vec<(usize, u8, u8, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[2].parse().unwrap(),
                f[1].parse().unwrap(),
                f[3].parse().unwrap(),
            )
        })
        .collect();
    truth.sort_by_key(|t| (t.0, t.1));
    assert_eq!(hits.len(), truth.len());
    let mut worst: f64 = 0.0;
    for (h, t) in hits.iter().zip(&truth) {
        assert_eq!((h.flash, h.channel, u8::from(h.axis)), (t.0, t.1, t.2));
        worst = worst.max((h.angle - t.3).abs());
    }
    // Their angles are printed to 1e-9 rad; the quantisation is 7.5 µrad.
    assert!(worst < 10e-6, "worst {worst:e}");
    let truth_json: serde_json::Value = serde_json::from_slice(&read("truth.json").unwrap()).unwrap();
    let id = lighthouse_lh1::BaseStationInfo::from_payload(&d.ootx(0, 1)[0])
        .unwrap()
        .id;
    assert_eq!(id as u64, truth_json["base_station_id"].as_u64().unwrap());
}

#[test]
fn the_paper_scene_makes_pulses_like_the_independent_generator() {
    let bytes = read("swivel-l1.lhs").expect("the vectors in data/vectors");
    let theirs = pulse_shape(&common::decode(&bytes));
    let mut scene = Scene::paper();
    scene.sensors.edge_jitter = 0.0;
    let ex = simulate(
        &scene,
        &SimOptions {
            duration: Some(2.0),
            ..Default::default()
        },
    )
    .unwrap();
    let ours = pulse_shape(&common::decode(&ex.recordings[0].1));
    eprintln!("sync stretch, sweep width: theirs {theirs:?}, ours {ours:?}");
    assert!(ours.0 > 0.0 && ours.0 < 5e-6 && theirs.0 > 0.0 && theirs.0 < 5e-6);
    assert!(
        ours.1 / theirs.1 > 0.5 && ours.1 / theirs.1 < 2.0,
        "sweep widths differ by more than 2×"
    );
    // Geometry: the station stands at a similar distance from the anchor.
    let tj: serde_json::Value = serde_json::from_slice(&read("truth.json").unwrap()).unwrap();
    let their_anchor: Vec<f64> = tj["runs"]["l1"]["anchor_c"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let their_dist = their_anchor.iter().map(|x| x * x).sum::<f64>().sqrt();
    let our_dist = ex.truth.runs[0].anchor.unwrap().coords.norm();
    assert!(
        (our_dist - their_dist).abs() < 0.1,
        "anchor distance {our_dist} vs {their_dist}"
    );
}

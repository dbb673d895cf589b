//! `lighthouse track`'s inputs through the real binary: a recording, and the same angles as a
//! hits CSV (`decode --csv`, then `track --hits`) give the same poses — the window numbers a
//! hits CSV lacks are recovered from the angles — and the outputs (CSV per spec, JSON with
//! covariances and summary, SVG) are written.

use lighthouse::io::track_csv;
use std::path::Path;
use std::process::Command;

fn lighthouse(dir: &Path, args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "lighthouse {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn recording_and_its_hits_csv_give_the_same_poses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    lighthouse(
        d,
        &["simulate", "--scene", "wand", "--duration", "3", "--out", "w"],
    );
    lighthouse(d, &["decode", "w/wand.lhs", "--csv", "hits.csv"]);
    for filter in ["ekf", "none"] {
        let base = [
            "track",
            "--frame",
            "w/frame.toml",
            "--stations",
            "w/stations.toml",
            "--filter",
            filter,
        ];
        let a = format!("rec-{filter}.csv");
        let b = format!("hits-{filter}.csv");
        let j = format!("rec-{filter}.json");
        let p = format!("rec-{filter}.svg");
        let mut args = base.to_vec();
        args.extend(["w/wand.lhs", "--out", &a, "--json", &j, "--plot", &p]);
        let table = lighthouse(d, &args);
        assert!(table.contains("gated") && table.contains("gaps over"), "{table}");
        let mut args = base.to_vec();
        args.extend(["--hits", "hits.csv", "--out", &b]);
        lighthouse(d, &args);
        let ra = std::fs::read_to_string(d.join(&a)).unwrap();
        let rb = std::fs::read_to_string(d.join(&b)).unwrap();
        assert!(ra.starts_with("time,x,y,z,qw,qx,qy,qz,stations,sensors,rms\n"));
        let (pa, pb) = (
            track_csv::parse(&ra, &a).unwrap(),
            track_csv::parse(&rb, &b).unwrap(),
        );
        println!(
            "{filter}: {} poses from the recording, {} from its hits CSV",
            pa.len(),
            pb.len()
        );
        assert!(pa.len() > 50);
        assert_eq!(
            pa, pb,
            "{filter}: the hits CSV's poses differ from the recording's"
        );
        for r in &pa {
            let n: f64 = r.quaternion.iter().map(|x| x * x).sum();
            assert!((n - 1.0).abs() < 1e-9);
            assert!(!r.stations.is_empty() && r.sensors.unwrap() >= 1 && r.rms.unwrap() >= 0.0);
        }
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(&j)).unwrap()).unwrap();
        let poses = json["poses"].as_array().unwrap();
        assert_eq!(poses.len(), pa.len());
        let c = poses[poses.len() / 2]["covariance"].as_array().unwrap();
        assert_eq!(c.len(), 6);
        assert!(c[0][0].as_f64().unwrap() > 0.0 && c[5][5].as_f64().unwrap() > 0.0);
        assert_eq!(json["summary"]["poses"].as_u64().unwrap() as usize, pa.len());
        assert_eq!(json["summary"]["stations"].as_array().unwrap().len(), 2);
        let svg = std::fs::read_to_string(d.join(&p)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("top view"));
    }
}

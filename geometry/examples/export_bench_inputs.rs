//! Writes the inputs of the pose and conic benches, with their truth, to a directory, so that
//! another implementation (OpenCV in `bench/compare_opencv.py`) solves exactly the same numbers.
//!
//! `cargo run --release -p lighthouse-geometry --example export_bench_inputs -- DIR`
//!
//! Files (CSV with a header row; numbers printed in Rust's shortest round-trip form, so they
//! read back bit for bit):
//! * `pose-<layout>-object.csv`: `x,y,z` of each sensor in frame B;
//! * `pose-<layout>-scene.csv`: the single noise-free scene of the criterion bench;
//! * `pose-<layout>-samples.csv`: the noisy samples with known truth;
//!   both as rows of the true pose, the warm start (rotation vector, translation) and the
//!   image points `u0,v0,u1,v1,…` (pinhole with identity intrinsics, tangent units);
//! * `conic-points.csv`: `x,y` of the conic bench's points;
//! * `manifest.json`: layouts, noise, seeds and the conic's true ellipse.

use lighthouse_geometry::bench_inputs::{self as bi, PoseCase};
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::pose::BToC;
use lighthouse_geometry::so3;
use std::fmt::Write as _;
use std::path::Path;

/// File-name form of a layout name of `bench_inputs::pose_objects`.
fn slug(name: &str) -> &'static str {
    match name {
        "4 coplanar" => "coplanar4",
        "8 non-coplanar" => "noncoplanar8",
        other => panic!("unknown layout {other}"),
    }
}

fn pose_cols(p: &BToC) -> [f64; 6] {
    let w = so3::log(p.matrix());
    let t = p.translation;
    [w.x, w.y, w.z, t.x, t.y, t.z]
}

fn cases_csv(cases: &[PoseCase], n_sensors: usize) -> String {
    let mut s = String::new();
    let mut head: Vec<String> = ["truth", "prev"]
        .iter()
        .flat_map(|p| ["rx", "ry", "rz", "tx", "ty", "tz"].map(|c| format!("{p}_{c}")))
        .collect();
    for k in 0..n_sensors {
        head.push(format!("u{k}"));
        head.push(format!("v{k}"));
    }
    s.push_str(&head.join(","));
    s.push('\n');
    for c in cases {
        let mut row: Vec<f64> = pose_cols(&c.truth).to_vec();
        row.extend(pose_cols(&c.previous));
        for m in &c.image {
            row.extend([m.x, m.y]);
        }
        s.push_str(&row.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","));
        s.push('\n');
    }
    s
}

fn object_csv(object: &[Point<B>]) -> String {
    let mut s = String::from("x,y,z\n");
    for p in object {
        writeln!(s, "{},{},{}", p.x(), p.y(), p.z()).unwrap();
    }
    s
}

fn write(dir: &Path, name: &str, text: &str) -> std::io::Result<()> {
    std::fs::write(dir.join(name), text)
}

fn main() -> std::io::Result<()> {
    let Some(dir) = std::env::args().nth(1) else {
        eprintln!("usage: export_bench_inputs DIR");
        std::process::exit(2);
    };
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir)?;
    let mut layouts = Vec::new();
    for ((name, object), seed) in bi::pose_objects().into_iter().zip(bi::POSE_SEEDS) {
        let s = slug(name);
        write(dir, &format!("pose-{s}-object.csv"), &object_csv(&object))?;
        write(
            dir,
            &format!("pose-{s}-scene.csv"),
            &cases_csv(&[bi::pose_scene(&object)], object.len()),
        )?;
        let samples = bi::pose_samples(&object, bi::POSE_SAMPLES, bi::POSE_NOISE, seed);
        write(
            dir,
            &format!("pose-{s}-samples.csv"),
            &cases_csv(&samples, object.len()),
        )?;
        let coplanar = object.iter().all(|p| (p.z() - object[0].z()).abs() < 1e-12);
        layouts.push(format!(
            r#"{{"name": "{name}", "slug": "{s}", "sensors": {}, "coplanar": {coplanar}, "seed": {seed}, "samples": {}}}"#,
            object.len(),
            samples.len()
        ));
    }
    let pts = bi::conic_points(bi::CONIC_POINTS);
    let mut csv = String::from("x,y\n");
    for p in &pts {
        writeln!(csv, "{},{}", p.x, p.y).unwrap();
    }
    write(dir, "conic-points.csv", &csv)?;
    let e = bi::conic_truth();
    let manifest = format!(
        r#"{{
  "pose": {{
    "layouts": [{}],
    "image_noise_sigma": {},
    "image_noise": "independent Gaussian on each tangent-plane coordinate",
    "camera": "pinhole, identity intrinsics, no distortion: image = (x/z, y/z)",
    "rotation": "rotation vector (axis times angle, rad) of R in s_C = R s_B + t"
  }},
  "conic": {{
    "points": {},
    "noise": "uniform, full width {} on each coordinate",
    "truth": {{"centre": [{}, {}], "semi_axes": [{}, {}], "angle": {}}}
  }}
}}
"#,
        layouts.join(", "),
        bi::POSE_NOISE,
        pts.len(),
        bi::CONIC_NOISE_WIDTH,
        e.centre.x,
        e.centre.y,
        e.semi_axes[0],
        e.semi_axes[1],
        e.angle
    );
    write(dir, "manifest.json", &manifest)?;
    println!("wrote the bench inputs to {}", dir.display());
    Ok(())
}

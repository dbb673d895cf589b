//! Times and scores our pose solver and conic fit on the inputs `export_bench_inputs` wrote, the
//! Rust half of `bench/compare_opencv.py` (which runs OpenCV on the same files).
//!
//! `cargo run --release -p lighthouse-geometry --example time_bench_inputs -- DIR [REPEATS]`
//!
//! Prints one JSON object: per method, the per-call time of every repeat (each repeat solves
//! every sample once, or fits the conic `CONIC_CALLS` times) and the accuracy against the truth.
//! Per-call time is the repeat's wall time over its calls, so timer overhead does not count.

use lighthouse_geometry::conic::{fit_robust, fit_scatter, RobustOptions};
use lighthouse_geometry::frames::{Point, B};
use lighthouse_geometry::image::ImagePoint;
use lighthouse_geometry::pose::{self, BToC};
use lighthouse_geometry::so3;
use nalgebra::Vector3;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Conic fits per repeat (≈ 30 µs each).
const CONIC_CALLS: usize = 200;

type Rows = Vec<Vec<f64>>;
/// A pose solver under test: the pose of one case, if it found one.
type Solver<'a> = Box<dyn Fn(&Case) -> Option<BToC> + 'a>;

fn read_csv(path: &Path) -> Result<Rows, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .map_err(|e| format!("{}: {v}: {e}", path.display()))
                })
                .collect()
        })
        .collect()
}

fn pose_of(c: &[f64]) -> BToC {
    BToC::from_matrix_unchecked(
        so3::exp(&Vector3::new(c[0], c[1], c[2])),
        Vector3::new(c[3], c[4], c[5]),
    )
}

struct Case {
    truth: BToC,
    previous: BToC,
    image: Vec<ImagePoint>,
}

fn cases(rows: &Rows) -> Vec<Case> {
    rows.iter()
        .map(|r| Case {
            truth: pose_of(&r[0..6]),
            previous: pose_of(&r[6..12]),
            image: r[12..].chunks(2).map(|m| ImagePoint::new(m[0], m[1])).collect(),
        })
        .collect()
}

fn json_list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(", ")
    )
}

/// Per-call seconds of each repeat, and the solutions of the last repeat.
fn time_pose(
    cases: &[Case],
    repeats: usize,
    solve: impl Fn(&Case) -> Option<BToC>,
) -> (Vec<f64>, Vec<Option<BToC>>) {
    let mut times = Vec::with_capacity(repeats);
    let mut last = Vec::new();
    for _ in 0..repeats {
        let mut out = Vec::with_capacity(cases.len());
        let t = Instant::now();
        for c in cases {
            out.push(black_box(solve(black_box(c))));
        }
        times.push(t.elapsed().as_secs_f64() / cases.len() as f64);
        last = out;
    }
    (times, last)
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Accuracy of solutions against the truth: median and 95th percentile of the rotation and
/// translation errors, and how many samples failed (no pose, or more than 0.1 rad off).
fn pose_accuracy(cases: &[Case], sol: &[Option<BToC>]) -> String {
    let (mut rot, mut tra, mut failed) = (Vec::new(), Vec::new(), 0);
    for (c, s) in cases.iter().zip(sol) {
        match s {
            Some(p) => {
                let r = so3::angle_between(p.matrix(), c.truth.matrix());
                // NaN (no rotation) counts as failed too.
                if r.is_nan() || r >= 0.1 {
                    failed += 1;
                    continue;
                }
                rot.push(r);
                tra.push((p.translation - c.truth.translation).norm());
            }
            None => failed += 1,
        }
    }
    if rot.is_empty() {
        return format!(r#"{{"failed": {failed}}}"#);
    }
    format!(
        r#"{{"rot_median": {:e}, "rot_p95": {:e}, "trans_median": {:e}, "trans_p95": {:e}, "failed": {failed}}}"#,
        percentile(&mut rot, 0.5),
        percentile(&mut rot, 0.95),
        percentile(&mut tra, 0.5),
        percentile(&mut tra, 0.95)
    )
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or("usage: time_bench_inputs DIR [REPEATS]")?;
    let repeats: usize = match args.next() {
        Some(r) => r.parse().map_err(|e| format!("REPEATS {r}: {e}"))?,
        None => 7,
    };
    let dir = Path::new(&dir);
    let mut entries = Vec::new();
    for slug in ["coplanar4", "noncoplanar8"] {
        let object: Vec<Point<B>> = read_csv(&dir.join(format!("pose-{slug}-object.csv")))?
            .iter()
            .map(|r| Point::new(r[0], r[1], r[2]))
            .collect();
        for set in ["scene", "samples"] {
            let cs = cases(&read_csv(&dir.join(format!("pose-{slug}-{set}.csv")))?);
            // The single scene is one call: repeat it so each timing covers ~1,000 solves.
            let reps = if cs.len() == 1 { 1000 } else { 1 };
            let timed: Vec<Case> = (0..reps)
                .flat_map(|_| {
                    cs.iter().map(|c| Case {
                        truth: c.truth,
                        previous: c.previous,
                        image: c.image.clone(),
                    })
                })
                .collect();
            let methods: [(&str, Solver); 2] = [
                (
                    "ours cold (closed form + LM)",
                    Box::new(|c: &Case| pose::solve(&object, &c.image).ok().map(|s| s.pose)),
                ),
                (
                    "ours warm (LM from previous)",
                    Box::new(|c: &Case| {
                        pose::solve_from(&object, &c.image, &c.previous)
                            .ok()
                            .map(|s| s.pose)
                    }),
                ),
            ];
            for (name, f) in methods {
                let (times, sol) = time_pose(&timed, repeats, f);
                entries.push(format!(
                    r#"{{"kind": "pose", "layout": "{slug}", "set": "{set}", "method": "{name}", "calls": {}, "per_call_s": {}, "accuracy": {}}}"#,
                    timed.len(),
                    json_list(&times),
                    pose_accuracy(&timed, &sol)
                ));
            }
        }
    }
    let pts: Vec<ImagePoint> = read_csv(&dir.join("conic-points.csv"))?
        .iter()
        .map(|r| ImagePoint::new(r[0], r[1]))
        .collect();
    let opts = RobustOptions::default();
    type Fit<'a> = Box<dyn Fn() -> Option<lighthouse_geometry::conic::Ellipse> + 'a>;
    let fits: [(&str, Fit); 2] = [
        (
            "ours fit_scatter",
            Box::new(|| fit_scatter(black_box(&pts)).ok()?.original().ellipse().ok()),
        ),
        (
            "ours fit_robust",
            Box::new(|| fit_robust(black_box(&pts), &opts).ok()?.conic.ellipse().ok()),
        ),
    ];
    for (name, f) in fits {
        let mut times = Vec::with_capacity(repeats);
        let mut last = None;
        for _ in 0..repeats {
            let t = Instant::now();
            for _ in 0..CONIC_CALLS {
                last = black_box(f());
            }
            times.push(t.elapsed().as_secs_f64() / CONIC_CALLS as f64);
        }
        let e = last.ok_or_else(|| format!("{name}: no ellipse"))?;
        entries.push(format!(
            r#"{{"kind": "conic", "method": "{name}", "calls": {CONIC_CALLS}, "per_call_s": {}, "ellipse": {{"centre": {}, "semi_axes": {}, "angle": {:e}}}}}"#,
            json_list(&times),
            json_list(&[e.centre.x, e.centre.y]),
            json_list(&e.semi_axes),
            e.angle
        ));
    }
    println!("[\n{}\n]", entries.join(",\n"));
    Ok(())
}

//! Every command of the real binary against bad input: missing, empty, truncated and random
//! files, TOML with wrong types and unknown keys, duplicate channels and names, too few legs or
//! sensors, unknown `--swivel` legs, recordings without usable samples, sensors never seen and
//! impossible gateware parameters.
//!
//! Each case runs `lighthouse` in a fresh directory holding the fixtures and asserts the
//! contract of `shared/spec/cli-and-files.md`: exit code 2, exactly one stderr line starting
//! with `error: `, the key words of the message (key path and line for TOML), no panic, and no
//! new file or directory. Paths are relative to that directory, so every message is the same on
//! every machine; `docs/errors.md` must document each of them (checked at the end).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

/// One bad input: the arguments, files it needs beyond the common fixtures, the words the
/// one-line message must contain, and what it may leave behind (nothing, but for a failure
/// after a result was written: that result must stay).
struct Case {
    name: &'static str,
    args: Vec<String>,
    files: Vec<(String, Vec<u8>)>,
    expect: Vec<String>,
    leaves: Vec<PathBuf>,
}

fn case(name: &'static str, args: &str, expect: &[&str]) -> Case {
    Case {
        name,
        args: args.split_whitespace().map(str::to_string).collect(),
        files: vec![],
        expect: expect.iter().map(|s| s.to_string()).collect(),
        leaves: vec![],
    }
}

impl Case {
    fn with(mut self, file: &str, contents: impl Into<Vec<u8>>) -> Case {
        self.files.push((file.to_string(), contents.into()));
        self
    }

    /// The files (and directories) this failure must leave: what was done before it failed.
    fn leaving(mut self, paths: &[&str]) -> Case {
        self.leaves = paths.iter().map(PathBuf::from).collect();
        self
    }
}

fn paper_scene() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../sim/scenes/paper.toml")).unwrap()
}

fn kappa_config() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/kappa/fig4.toml")).unwrap()
}

fn vector_frame() -> String {
    std::fs::read_to_string(common::vectors("swivel-paper").join("frame.toml")).unwrap()
}

/// `text` with the `nth` (0-based) line that starts with `start` replaced by `new`, and the
/// 1-based number of that line: tests follow the fixture files when they change.
fn edit_line(text: &str, start: &str, nth: usize, new: &str) -> (String, usize) {
    let mut seen = 0;
    let mut at = None;
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if l.starts_with(start) && at.is_none() {
                if seen == nth {
                    at = Some(i + 1);
                    return new.to_string();
                }
                seen += 1;
            }
            l.to_string()
        })
        .collect();
    let at = at.unwrap_or_else(|| panic!("no line {nth} starting with {start:?}"));
    (lines.join("\n") + "\n", at)
}

/// `text` up to and including the first line that starts with `start`, that line cut in half.
fn cut_at(text: &str, start: &str) -> (String, usize) {
    let (i, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.starts_with(start))
        .unwrap_or_else(|| panic!("no line starting with {start:?}"));
    let before: Vec<&str> = text.lines().take(i).collect();
    (
        format!("{}\n{}", before.join("\n"), &line[..line.len() / 2]),
        i + 1,
    )
}

/// Deterministic bytes without structure (a seeded generator, so messages that count them are
/// the same on every run).
fn random_bytes(n: usize) -> Vec<u8> {
    let mut rng = fastrand::Rng::with_seed(7);
    (0..n).map(|_| rng.u8(..)).collect()
}

/// Frame-file cases, run through every command that reads a frame.
fn frame_cases(cmd: &'static str, tail: &'static str) -> Vec<Case> {
    let good = vector_frame();
    let (wtype, wline) = edit_line(&good, "position", 2, "position = \"a\"");
    let (unknown, uline) = edit_line(&good, "name = \"s2\"", 0, "nmae = \"s2\"");
    let (dup_channel, _) = edit_line(&good, "channel = 2", 0, "channel = 1");
    let (dup_name, _) = edit_line(&good, "name = \"s3\"", 0, "name = \"s1\"");
    let (truncated, tline) = cut_at(&good, "position = [0.272500, 0.272500");
    let two_legs = good
        .split("[[leg]]")
        .take(3)
        .collect::<Vec<_>>()
        .join("[[leg]]")
        .replace("[[distance]]", "");
    let two_legs = format!("{}\n", two_legs.trim_end());
    let two_sensors = {
        let start = good.find("[[sensor]]\nchannel = 2").unwrap();
        let end = good.find("[[leg]]").unwrap();
        format!("{}{}", &good[..start], &good[end..])
    };
    let (bad_distance, _) = edit_line(
        &good,
        "between = [\"l1\", \"l2\"]",
        0,
        "between = [\"l1\", \"l9\"]",
    );
    let (self_distance, _) = edit_line(
        &good,
        "between = [\"l1\", \"l2\"]",
        0,
        "between = [\"l1\", \"l1\"]",
    );
    let (bad_length, _) = edit_line(&good, "length = ", 0, "length = -0.3");
    let (nan, _) = edit_line(&good, "position", 0, "position = [nan, 0.04, 0.035]");
    let (no_channel, _) = edit_line(&good, "channel = 2", 0, "");
    let a = |rest: &str| format!("{cmd} --frame {rest} {tail}");
    let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
    vec![
        case(
            "frame missing",
            leak(a("nope.toml")),
            &["cannot read frame file nope.toml", "No such file"],
        ),
        case(
            "frame empty",
            leak(a("empty")),
            &["empty: the frame file is empty"],
        ),
        case(
            "frame is a directory",
            leak(a("dir")),
            &["cannot read frame file dir"],
        ),
        case(
            "frame random bytes",
            leak(a("random.bin")),
            &["cannot read frame file random.bin", "UTF-8"],
        ),
        case(
            "frame truncated",
            leak(a("f.toml")),
            &[leak(format!("f.toml:{tline}:")), "not valid TOML"],
        )
        .with("f.toml", truncated),
        case(
            "frame wrong type",
            leak(a("f.toml")),
            &[
                leak(format!("f.toml:{wline}: key `sensor[2].position`")),
                "invalid type: string \"a\"",
            ],
        )
        .with("f.toml", wtype),
        case(
            "frame unknown key",
            leak(a("f.toml")),
            &[
                leak(format!("f.toml:{uline}: key `sensor[1].nmae`")),
                "unknown field `nmae`, expected one of `channel`, `name`, `position`",
            ],
        )
        .with("f.toml", unknown),
        case(
            "frame duplicate channel",
            leak(a("f.toml")),
            &["f.toml: sensor channel 1 appears more than once"],
        )
        .with("f.toml", dup_channel),
        case(
            "frame duplicate name",
            leak(a("f.toml")),
            &["f.toml: name \"s1\" appears more than once"],
        )
        .with("f.toml", dup_name),
        case(
            "frame two legs",
            leak(a("f.toml")),
            &["the frame has 2 legs; at least 3 are needed"],
        )
        .with("f.toml", two_legs),
        case(
            "frame two sensors",
            leak(a("f.toml")),
            &["the frame has 2 sensors; at least 3 are needed"],
        )
        .with("f.toml", two_sensors),
        case(
            "frame distance to unknown leg",
            leak(a("f.toml")),
            &["distance names leg \"l9\""],
        )
        .with("f.toml", bad_distance),
        case(
            "frame distance of a leg to itself",
            leak(a("f.toml")),
            &["f.toml: distance between \"l1\" and itself"],
        )
        .with("f.toml", self_distance),
        case(
            "frame negative distance",
            leak(a("f.toml")),
            &["f.toml: distance between \"l1\" and \"l2\" is -0.3 m; it must be positive"],
        )
        .with("f.toml", bad_length),
        case(
            "frame NaN position",
            leak(a("f.toml")),
            &["f.toml: sensor 0 position is not a finite number"],
        )
        .with("f.toml", nan),
        case(
            "frame missing key",
            leak(a("f.toml")),
            &["key `sensor[2]`", "missing field `channel`"],
        )
        .with("f.toml", no_channel),
    ]
}

fn cases() -> Vec<Case> {
    let swivel4 = "--swivel l1=l1.lhs --swivel l2=l2.lhs --swivel l3=l3.lhs --swivel l4=l4.lhs";
    let mut all = Vec::new();
    for c in frame_cases("legs", "--json legs.json") {
        all.push(Case {
            name: leak(format!("legs: {}", c.name)),
            ..c
        });
    }
    for c in frame_cases(
        "calibrate",
        "--swivel l1=l1.lhs --swivel l2=l2.lhs --swivel l3=l3.lhs --out cal",
    ) {
        all.push(Case {
            name: leak(format!("calibrate: {}", c.name)),
            ..c
        });
    }
    for c in frame_cases("validate", "--swivel l1=l1.lhs --json v.json") {
        all.push(Case {
            name: leak(format!("validate: {}", c.name)),
            ..c
        });
    }
    all.extend([case(
        "legs: json into a missing directory",
        "legs --frame good.toml --json nodir/l.json",
        &["cannot write nodir/l.json", "No such file"],
    )]);

    // calibrate and validate: the --swivel arguments and the recordings.
    let ghost = edit_line(&vector_frame(), "channel = 3", 0, "channel = 7").0;
    for (cmd, tail) in [
        ("calibrate", "--out cal"),
        ("validate", "--json v.json --no-triplets"),
    ] {
        let c =
            |name: &str, args: String, expect: &[&str]| case(leak(format!("{cmd}: {name}")), &args, expect);
        all.extend([
            c("no --swivel", format!("{cmd} --frame good.toml {tail}"), &["no --swivel LEG=FILE arguments given"]),
            c("malformed --swivel", format!("{cmd} --frame good.toml --swivel l1 {tail}"),
                &["--swivel `l1`: expected LEG=FILE"]),
            c("--swivel leg the frame does not have",
                format!("{cmd} --frame good.toml --swivel l9=l1.lhs {tail}"),
                &["--swivel `l9=l1.lhs`: the frame has no leg \"l9\" (its legs are: l1, l2, l3, l4)"]),
            c("leg given twice", format!("{cmd} --frame good.toml --swivel l1=l1.lhs --swivel l1=l2.lhs {tail}"),
                &["leg \"l1\" is given more than once"]),
            c("one recording for two legs",
                format!("{cmd} --frame good.toml --swivel l1=l1.lhs --swivel l2=l1.lhs {tail}"),
                &["legs \"l1\" and \"l2\" are given the same recording l1.lhs"]),
            c("recording missing", format!("{cmd} --frame good.toml --swivel l1=nope.lhs {tail}"),
                &["--swivel l1=nope.lhs: no such file"]),
            c("recording empty",
                format!("{cmd} --frame good.toml --swivel l1=empty --swivel l2=l2.lhs --swivel l3=l3.lhs {tail}"),
                &["--swivel l1=empty: no usable samples: the file is empty"]),
            c("recording of random bytes",
                format!("{cmd} --frame good.toml --swivel l1=l1.lhs --swivel l2=random.bin --swivel l3=l3.lhs {tail}"),
                &["--swivel l2=random.bin: no usable samples: no intact frame in 3000 bytes"]),
            c("recording truncated inside its first frame",
                format!("{cmd} --frame good.toml --swivel l1=l1.lhs --swivel l2=l2.lhs --swivel l3=cut.lhs {tail}"),
                &["--swivel l3=cut.lhs: no usable samples: no intact frame in 6 bytes"]),
            c(
                "recording without light",
                format!("{cmd} --frame good.toml --swivel l1=l1.lhs --swivel l2=l2.lhs --swivel l3=dark.lhs {tail}"),
                &["--swivel l3=dark.lhs: no usable samples: no sweep hit in 10 intact frames (0 pulses): no base station swept the sensors"],
            ),
            c("recording of text", format!("{cmd} --frame good.toml --swivel l1=good.toml --swivel l2=l2.lhs --swivel l3=l3.lhs {tail}"),
                &["--swivel l1=good.toml: no usable samples: no intact frame"]),
            c("sensor never seen", format!("{cmd} --frame ghost.toml {swivel4} {tail}"),
                &["sensor s4 (channel 7) of the frame is seen in none of the recordings (channels seen: 0, 1, 2, 3)"]),
        ]);
        let last = all.len() - 1;
        all[last]
            .files
            .push(("ghost.toml".into(), ghost.clone().into_bytes()));
    }
    all.extend([
        case("calibrate: two legs only", "calibrate --frame good.toml --swivel l1=l1.lhs --swivel l2=l2.lhs --out cal",
            &["calibration needs the swivel runs of at least 3 legs; --swivel gives 2 (l1, l2); no recording for leg(s) l3, l4"]),
        {
            // Three runs cut to their first 3 kB: a handful of samples per leg.
            let v = common::vectors("swivel-paper");
            let mut c = case(
                "calibrate: runs too short to fit an ellipse",
                "calibrate --frame good.toml --swivel l1=s1.lhs --swivel l2=s2.lhs --swivel l3=s3.lhs --out cal",
                &["cannot place 4 of 4 sensors: sensor s1 (channel 0): ", "samples; at least 20 are needed"],
            );
            for (i, leg) in ["l1", "l2", "l3"].iter().enumerate() {
                let bytes = std::fs::read(v.join(format!("swivel-{leg}.lhs"))).unwrap();
                c = c.with(&format!("s{}.lhs", i + 1), bytes[..3000].to_vec());
            }
            c
        },
        case(
            "calibrate: no recording usable at all",
            "calibrate --frame good.toml --swivel l1=empty --swivel l2=random.bin --swivel l3=cut.lhs --out cal",
            &["no recording has a usable sample (l1: 0 intact frames, 0 bad, 0 pulses dropped, 0 sweep hits; l2: 0 intact frames, 17 bad"],
        ),
        case(
            "simulate: --corrupt outside [0, 1]",
            "simulate --scene paper --out sim --duration 0.05 --corrupt 2",
            &["--corrupt / --drop-runs: bad options: corruption rate 2 must be in [0, 1]"],
        ),
        case(
            "simulate: negative --drop-runs",
            "simulate --scene paper --out sim --duration 0.05 --drop-runs=-1",
            &["--corrupt / --drop-runs: bad options: dropped fraction -1 must be in [0, 1)"],
        ),
        case("calibrate: --sigmas 0", leak(format!("calibrate --frame good.toml {swivel4} --sigmas 0 --out cal")),
            &["--sigmas must be a positive number, not 0"]),
        case("calibrate: --max-rms 0", leak(format!("calibrate --frame good.toml {swivel4} --validate --max-rms 0 --out cal")),
            &["--max-rms must be a positive number, not 0"]),
        case("calibrate: --no-triplets without --validate", leak(format!("calibrate --frame good.toml {swivel4} --no-triplets --out cal")),
            &["--validate", "(see --help)"]),
        case("calibrate --validate: a validation that fails keeps the calibration",
            leak(format!("calibrate --frame good.toml {swivel4} --no-plots --no-bundle --validate --max-rms 1e-12 --out cal")),
            &["the calibration is written, but its validation failed: leg l1: none of"])
            .leaving(&["cal", "cal/frame.toml", "cal/report.json"]),
        case("calibrate: --out is a file", leak(format!("calibrate --frame good.toml {swivel4} --no-plots --no-bundle --out afile")),
            &["cannot create directory afile: a file of that name exists"]),
        case("calibrate: unknown flag", "calibrate --frame good.toml --swivel l1=l1.lhs --out cal --colour",
            &["unexpected argument '--colour'", "(see --help)"]),
        case("calibrate: --station the recordings do not have", leak(format!("calibrate --frame good.toml {swivel4} --station 1 --out cal")),
            &["--station 1: leg l1 has no sweep of base-station slot 1 (slots seen: 0)"]),
        case("validate: --station the recording does not have", "validate --frame good.toml --swivel l1=l1.lhs --station 9",
            &["--station 9: leg l1 has no sweep of base-station slot 9 (slots seen: 0)"]),
        case("kappa: plot into a missing directory (no JSON left behind)", "kappa --config fig4.toml --json k.json --plot nodir/k.svg",
            &["cannot write nodir/k.svg"]).with("fig4.toml", kappa_config()),
        case("validate: --max-rms 0", "validate --frame good.toml --swivel l1=l1.lhs --max-rms 0",
            &["--max-rms must be positive"]),
        case("validate: json into a missing directory",
            "validate --frame good.toml --swivel l1=l1.lhs --no-triplets --json nodir/v.json",
            &["cannot write nodir/v.json"]),
        case("validate: plot directory is a file (no JSON left behind)",
            "validate --frame good.toml --swivel l1=l1.lhs --no-triplets --json v.json --plots afile",
            &["cannot create directory afile: a file of that name exists"]),
    ]);

    // import libsurvive.
    let real = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/real/libsurvive-lh1/T20.rec.gz"
    ))
    .unwrap();
    all.extend([
        case(
            "import: missing recording",
            "import libsurvive nope.rec.gz --out imp",
            &["cannot read nope.rec.gz", "No such file"],
        ),
        case(
            "import: a gzip file cut short",
            "import libsurvive cut.rec.gz --out imp",
            &["cut.rec.gz: the gzip stream is damaged or cut short", "nothing was imported"],
        )
        .with("cut.rec.gz", real[..real.len() / 2].to_vec()),
        case(
            "import: named .gz but not gzip",
            "import libsurvive plain.rec.gz --out imp",
            &["plain.rec.gz: not a gzip file"],
        )
        .with("plain.rec.gz", "0.1 T20 C 1 2 3\n"),
        case(
            "import: no raw light (an LH2 session)",
            "import libsurvive lh2.rec --out imp",
            &["lh2.rec: no device has raw light (no `C` records in 2 lines)"],
        )
        .with("lh2.rec", "0.1 INFO LOG start\n0.2 T20 POSE 0 0 0 1 0 0 0\n"),
        case(
            "import: not a libsurvive recording",
            "import libsurvive notes.txt --out imp",
            &["notes.txt: no libsurvive record in 2 lines"],
        )
        .with("notes.txt", "hello\nworld\n"),
        case(
            "import: not text",
            "import libsurvive random.bin --out imp",
            &["random.bin: not text"],
        ),
        case(
            "import: --device the recording lacks",
            "import libsurvive real.rec.gz --out imp --device NOPE",
            &["--device NOPE: the recording has no device NOPE with raw light (devices with raw light: T20)"],
        )
        .with("real.rec.gz", real.clone()),
    ]);

    // decode.
    all.extend([
        case(
            "decode: missing",
            "decode nope.lhs --json d.json",
            &["cannot read nope.lhs", "No such file"],
        ),
        case(
            "decode: directory",
            "decode dir --json d.json",
            &["cannot read dir"],
        ),
        case(
            "decode: empty",
            "decode empty --json d.json --csv d.csv",
            &["empty: the file is empty"],
        ),
        case(
            "decode: random bytes",
            "decode random.bin --json d.json",
            &[
                "random.bin: no intact frame in 3000 bytes",
                "not a recording of the capture board",
            ],
        ),
        case(
            "decode: truncated inside the first frame",
            "decode cut.lhs --json d.json",
            &["cut.lhs: no intact frame in 6 bytes (1 bad frames)"],
        ),
        case(
            "decode: second output not writable (first not left behind)",
            "decode l1.lhs --json d.json --csv nodir/d.csv",
            &["cannot write nodir/d.csv"],
        ),
    ]);

    // kappa.
    let k = kappa_config();
    let (k_wtype, k_wline) = edit_line(&k, "z = ", 0, "z = \"far\"");
    let (k_unknown, k_uline) = edit_line(&k, "y = ", 0, "yy = -1.0");
    let (k_cut, k_cline) = cut_at(&k, "sensors = ");
    let (k_sensor, k_sline) = edit_line(
        &k,
        "sensors = ",
        0,
        "sensors = [[0.1, 0.0, 0.0], [0.0, 0.1, \"a\"], [0.0, 0.0, 0.0]]",
    );
    let (k_two, _) = edit_line(
        &k,
        "sensors = ",
        0,
        "sensors = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]",
    );
    let (k_rot, _) = edit_line(
        &k,
        "rotation = ",
        0,
        "rotation = [[1, 0, 0], [0, 1, 0], [0, 1, 0]]",
    );
    let (k_steps, _) = edit_line(&k, "z = ", 0, "z = { from = 0.5, to = 2.5, steps = 0 }");
    let (k_behind, _) = edit_line(&k, "z = ", 0, "z = { from = -2.5, to = -0.5, steps = 3 }");
    let (k_huge, _) = edit_line(&k, "z = ", 0, "z = { from = 0.5, to = 2.5, steps = 50000000 }");
    let (k_nan, _) = edit_line(&k, "y = ", 0, "y = nan");
    let (k_steps_type, k_tline) = edit_line(&k, "z = ", 0, "z = { from = 0.5, to = 2.5, steps = \"x\" }");
    let kc = |name: &'static str, expect: &[&str]| {
        case(name, "kappa --config k.toml --json k.json --plot k.svg", expect)
    };
    all.extend([
        case(
            "kappa: missing",
            "kappa --config nope.toml --json k.json",
            &["cannot read kappa config nope.toml"],
        ),
        case(
            "kappa: empty",
            "kappa --config empty --json k.json",
            &["empty: not a valid kappa config: line 1: missing field `sensors`"],
        ),
        case(
            "kappa: random bytes",
            "kappa --config random.bin --json k.json",
            &["cannot read kappa config random.bin", "UTF-8"],
        ),
        kc(
            "kappa: truncated",
            &[
                leak(format!("k.toml: not a valid kappa config: line {k_cline}, column ")),
                ": not valid TOML: ",
            ],
        )
        .with("k.toml", k_cut),
        kc(
            "kappa: wrong type",
            &[leak(format!(
                "line {k_wline}: key `z`: invalid type: string \"far\", expected a number or a table {{ from, to, steps }}"
            ))],
        )
        .with("k.toml", k_wtype),
        kc(
            "kappa: wrong type in a sensor",
            &[leak(format!(
                "line {k_sline}: key `sensors[1][2]`: invalid type: string \"a\""
            ))],
        )
        .with("k.toml", k_sensor),
        kc(
            "kappa: unknown key",
            &[leak(format!("line {k_uline}: key `yy`: unknown field `yy`"))],
        )
        .with("k.toml", k_unknown),
        kc(
            "kappa: two sensors",
            &["invalid kappa config: `sensors` has 2 entries; at least 3 are needed"],
        )
        .with("k.toml", k_two),
        kc("kappa: not a rotation", &["`rotation` is not a rotation matrix"]).with("k.toml", k_rot),
        kc("kappa: zero steps", &["`z.steps` must be at least 1"]).with("k.toml", k_steps),
        kc(
            "kappa: wrong type inside a range",
            &[leak(format!("line {k_tline}: key `z.steps`: invalid type: string \"x\""))],
        )
        .with("k.toml", k_steps_type),
        kc(
            "kappa: grid too large",
            &["invalid kappa config: the grid has 1050000000 points; at most 1000000 are allowed"],
        )
        .with("k.toml", k_huge),
        kc("kappa: not finite", &["invalid kappa config: `y` is not finite"]).with("k.toml", k_nan),
        kc(
            "kappa: undefined everywhere (no JSON left behind)",
            &["nothing to plot: κ is undefined at every grid point"],
        )
        .with("k.toml", k_behind),
    ]);

    // simulate.
    let p = paper_scene();
    let (s_wtype, s_wline) = edit_line(&p, "position", 2, "position = \"a\"");
    let (s_unknown, s_uline) = edit_line(&p, "channel = 2", 0, "chanel = 2");
    let (s_section, s_sline) = edit_line(&p, "turns = ", 0, "turn = 10");
    let (s_cut, s_cline) = cut_at(&p, "position = [0.2725, 0.2725");
    let (s_dup, _) = edit_line(&p, "channel = 2", 0, "channel = 1");
    let (s_dupname, _) = edit_line(&p, "name = \"s3\"", 0, "name = \"l1\"");
    let (s_leg, _) = edit_line(&p, "[swivel]", 0, "[swivel]\nlegs = [\"l1\", \"l9\"]");
    let (s_gw, _) = edit_line(&p, "[gateware]", 0, "[gateware]\nsensors = 40");
    let (s_baud, _) = edit_line(&p, "baud = ", 0, "baud = 3000000");
    let (s_turns, _) = edit_line(&p, "turns = ", 0, "turns = 0");
    let (s_missing, _) = edit_line(&p, "height = ", 0, "");
    let two_legs = {
        let start = p.find("[[frame.leg]]\nname = \"l3\"").unwrap();
        let end = p.find("[manufacturing]").unwrap();
        format!("{}{}", &p[..start], &p[end..])
    };
    let sc = |name: &'static str, expect: &[&str]| {
        case(name, "simulate --scene s.toml --out sim --duration 0.05", expect)
    };
    all.extend([
        case(
            "simulate: missing",
            "simulate --scene nope.toml --out sim",
            &["reading scene nope.toml", "No such file"],
        ),
        case(
            "simulate: empty",
            "simulate --scene empty --out sim",
            &["scene empty: bad scene: line 1: missing field `frame`"],
        ),
        case(
            "simulate: random bytes",
            "simulate --scene random.bin --out sim",
            &["reading scene random.bin", "UTF-8"],
        ),
        sc(
            "simulate: truncated",
            &[
                leak(format!("scene s.toml: bad scene: line {s_cline}, column ")),
                ": not valid TOML: ",
            ],
        )
        .with("s.toml", s_cut),
        sc(
            "simulate: wrong type",
            &[leak(format!(
                "line {s_wline}: key `frame.sensor[2].position`: invalid type: string \"a\""
            ))],
        )
        .with("s.toml", s_wtype),
        sc(
            "simulate: unknown key",
            &[leak(format!(
                "line {s_uline}: key `frame.sensor[2].chanel`: unknown field `chanel`"
            ))],
        )
        .with("s.toml", s_unknown),
        sc(
            "simulate: unknown key in a section",
            &[leak(format!(
                "line {s_sline}: key `swivel.turn`: unknown field `turn`"
            ))],
        )
        .with("s.toml", s_section),
        sc(
            "simulate: missing key",
            &["key `station[0]`: missing field `height`"],
        )
        .with("s.toml", s_missing),
        sc(
            "simulate: duplicate channel",
            &["bad scene: sensor channel 1 appears more than once"],
        )
        .with("s.toml", s_dup),
        sc(
            "simulate: duplicate name",
            &["bad scene: name \"l1\" appears more than once"],
        )
        .with("s.toml", s_dupname),
        sc(
            "simulate: two legs",
            &["bad scene: the frame has 2 legs; at least 3 are needed"],
        )
        .with("s.toml", two_legs),
        sc(
            "simulate: swivel leg the frame does not have",
            &["bad scene: swivel leg \"l9\" is not a leg of the frame"],
        )
        .with("s.toml", s_leg),
        sc(
            "simulate: 40 gateware sensors",
            &["bad scene: gateware parameters: sensor count 40 is outside 1..=32"],
        )
        .with("s.toml", s_gw),
        sc(
            "simulate: baud with a 2 % divisor error",
            &["baud 3000000: divisor 17", "more than 1 %"],
        )
        .with("s.toml", s_baud),
        sc(
            "simulate: zero turns in the scene",
            &["bad scene: swivel.turns must be at least 1"],
        )
        .with("s.toml", s_turns),
        case(
            "simulate: --turns 0",
            "simulate --scene paper --out sim --turns 0",
            &["--turns must be at least 1"],
        ),
        case(
            "simulate: negative --duration",
            "simulate --scene paper --out sim --duration=-1",
            &["bad options: duration -1 s must be in (0, 3600]"],
        ),
        case(
            "simulate: --out inside a file",
            "simulate --scene paper --out afile/sim --duration 0.05",
            &["cannot write the experiment: afile/sim: Not a directory"],
        ),
    ]);

    // stations.
    // The paper frame without its fourth sensor.
    let frame = vector_frame();
    let fourth = frame.match_indices("[[sensor]]").nth(3).unwrap().0;
    let legs = frame.find("[[leg]]").unwrap();
    let three = format!("{}{}", &frame[..fourth], &frame[legs..]);
    all.extend([
        case(
            "stations: no such recording",
            "stations --frame good.toml nosuch.lhs --out s.toml",
            &["cannot read nosuch.lhs: No such file or directory"],
        ),
        case(
            "stations: a recording of one station",
            "stations --frame good.toml l1.lhs --out s.toml --json s.json",
            &["l1.lhs: only base station slot 0 sweeps the object in this recording; `stations` needs both stations seen"],
        ),
        case(
            "stations: frame of three sensors",
            "stations --frame three.toml l1.lhs --out s.toml",
            &["three.toml: the frame has 3 sensors; `stations` needs at least 4"],
        )
        .with("three.toml", three),
        case(
            "stations: never seen by both stations at once",
            "stations --frame good.toml apart.csv --out s.toml --motion moving",
            &["the object is never seen by both stations at once: no A/B cycle has angles of at least 4 sensors on both axes from each station"],
        )
        .with("apart.csv", apart_hits()),
        case(
            "stations: an empty recording",
            "stations --frame good.toml empty --out s.toml",
            &["empty: the file is empty"],
        ),
    ]);

    // gateware.
    all.extend([
        case(
            "gateware: 0 sensors",
            "gateware --sensors 0 --out gw",
            &["--sensors: sensor count 0 is outside 1..=32"],
        ),
        case(
            "gateware: 33 sensors",
            "gateware --sensors 33 --out gw",
            &["--sensors: sensor count 33 is outside 1..=32"],
        ),
        case(
            "gateware: baud 1.01 % off",
            "gateware --sensors 4 --baud 1500000 --out gw",
            &["--baud: baud 1500000: divisor 33 gives 1515151.5 baud, an error of 1.01 % (more than 1 %)"],
        ),
        case(
            "gateware: baud 0",
            "gateware --sensors 4 --baud 0 --out gw",
            &["--baud: baud rate must be positive"],
        ),
        case(
            "gateware: baud too high",
            "gateware --sensors 4 --baud 5000000 --out gw",
            &["--baud: baud 5000000 needs UART divisor 10"],
        ),
        case(
            "gateware: fifo too small",
            "gateware --sensors 4 --fifo-depth-log2 3 --out gw",
            &["--fifo-depth-log2: fifo_depth_log2 3 is outside 4..=10"],
        ),
        case(
            "gateware: glitch 0",
            "gateware --sensors 4 --glitch-ticks 0 --out gw",
            &["--glitch-ticks: glitch_ticks 0 is outside 1..=16"],
        ),
        case(
            "gateware: no --sensors",
            "gateware --out gw",
            &["required arguments were not provided: --sensors"],
        ),
        case(
            "gateware: negative sensors",
            "gateware --sensors=-1 --out gw",
            &["invalid value '-1' for '--sensors <SENSORS>'"],
        ),
        case(
            "gateware: --out inside a file",
            "gateware --sensors 4 --out afile/gw",
            &["cannot write the Quartus project: afile/gw: Not a directory"],
        ),
    ]);

    // track: the inputs that cannot give a pose, each refused before any output is written.
    let station0 = "[[station]]\nslot = 0\norigin = [0.0, 0.0, 0.0]\nrotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n";
    let hits = |station: u8, angle: &str| {
        format!(
            "time,channel,axis,angle,width,station\n0.001,0,0,0.1,0,{station}\n0.002,1,0,{angle},0,{station}\n"
        )
    };
    let three_sensors = {
        let good = vector_frame();
        let start = good.find("[[sensor]]\nchannel = 3").unwrap();
        let end = good.find("[[leg]]").unwrap();
        format!("{}{}", &good[..start], &good[end..])
    };
    all.extend([
        case(
            "track: hits CSV station not in the stations file",
            "track --frame good.toml --stations st.toml --hits h.csv --out p.csv",
            &["hits CSV h.csv has angles of the station in slot 1, which st.toml lacks"],
        )
        .with("st.toml", station0)
        .with("h.csv", hits(1, "0.2")),
        case(
            "track: NaN angle",
            "track --frame good.toml --hits h.csv --out p.csv",
            &["h.csv:3: angle `NaN` is not a finite number"],
        )
        .with("h.csv", hits(0, "NaN")),
        case(
            "track: angle out of range",
            "track --frame good.toml --hits h.csv --out p.csv",
            &["h.csv:3: angle 2 rad is outside ±π/2"],
        )
        .with("h.csv", hits(0, "2")),
        case(
            "track: hits CSV without hits",
            "track --frame good.toml --hits h.csv --out p.csv",
            &["h.csv: no hits (only the header)"],
        )
        .with("h.csv", "time,channel,axis,angle,width,station\n"),
        case(
            "track: non-orthonormal rotation",
            "track --frame good.toml --stations st.toml l1.lhs --out p.csv",
            &["st.toml: station in slot 0: the rotation is not a rotation"],
        )
        .with("st.toml", station0.replace("[0.0, 1.0, 0.0]", "[0.0, 1.1, 0.0]")),
        case(
            "track: three sensors",
            "track --frame f3.toml l1.lhs --out p.csv",
            &["f3.toml: the frame has 3 sensors; a pose from one station needs at least 4"],
        )
        .with("f3.toml", three_sensors),
        case(
            "track: stations-file id not the recording's",
            "track --frame good.toml --stations st.toml l1.lhs --out p.csv",
            &["st.toml: the station in slot 0 has id 0x12345678, but recording l1.lhs says 0xFF4EF685"],
        )
        .with(
            "st.toml",
            station0.replace("slot = 0", "slot = 0\nid = 0x12345678"),
        ),
        case(
            "track: no input",
            "track --frame good.toml --out p.csv",
            &["the following required arguments were not provided"],
        ),
        case(
            "track: --station 2",
            "track --frame good.toml l1.lhs --station 2 --out p.csv",
            &["--station 2: a slot is 0 or 1"],
        ),
        case(
            "track: station without angles",
            "track --frame good.toml l1.lhs --station 1 --out p.csv",
            &["recording l1.lhs: no angle of the station in slot 1 hits a sensor of the frame"],
        ),
        case(
            "track: empty recording",
            "track --frame good.toml empty --out p.csv",
            &["empty: the file is empty"],
        ),
    ]);

    // check: bad arguments, and a port or file that cannot be read (a report with faults is
    // exit 1, not an error: see host/tests/check_pty.rs).
    all.extend([
        case(
            "check: neither --port nor --file",
            "check",
            &["the following required arguments were not provided"],
        ),
        case(
            "check: --seconds 0",
            "check --file l1.lhs --seconds 0",
            &["--seconds must be in (0, 3600], not 0"],
        ),
        case(
            "check: --baud 0",
            "check --port /dev/lighthouse-no-such-port --baud 0",
            &["--baud must be positive"],
        ),
        case(
            "check: --baud with --file",
            "check --file l1.lhs --baud 115200",
            &["--baud applies to --port only (a recording has no baud rate)"],
        ),
        case(
            "check: no such port",
            "check --port /dev/lighthouse-no-such-port",
            &["cannot open serial port /dev/lighthouse-no-such-port"],
        ),
        case(
            "check: no such file",
            "check --file nope.lhs",
            &["cannot read nope.lhs"],
        ),
    ]);

    // record (no port needed to be refused) and demo.
    all.extend([
        case(
            "record: no such port",
            "record --port /dev/lighthouse-no-such-port --out r.lhs --seconds 1",
            &["cannot open serial port /dev/lighthouse-no-such-port"],
        ),
        case(
            "record: no --out",
            "record --port /dev/lighthouse-no-such-port",
            &["--out FILE.lhs is required"],
        ),
        case(
            "record: negative --seconds",
            "record --port /dev/null --out r.lhs --seconds=-1",
            &["--seconds must be a positive number of seconds, not -1"],
        ),
        case(
            "record: --baud 0",
            "record --port /dev/null --out r.lhs --baud 0",
            &["--baud must be positive"],
        ),
        case(
            "demo: --turns 0",
            "demo --turns 0 --out demo",
            &["--turns must be at least 1"],
        ),
        case(
            "demo: --out is a file",
            "demo --out afile",
            &["cannot create directory afile: a file of that name exists"],
        ),
        case(
            "no such command",
            "calibrat --frame good.toml",
            &["unrecognized subcommand 'calibrat'"],
        ),
    ]);
    all
}

/// A hits CSV of a moving object (`shared/spec/cli-and-files.md`) that station 0 sees for its
/// first 0.2 s and station 1 only after 0.5 s: never both in one A/B cycle.
fn apart_hits() -> String {
    let mut out = String::from("time,channel,axis,angle,width,station\n");
    for w in 0..120u32 {
        let slot = if w < 24 {
            0
        } else if w >= 60 {
            1
        } else {
            continue;
        };
        let t0 = f64::from(w) / 120.0;
        for ch in 0..4u32 {
            for axis in 0..2u32 {
                let angle = 0.01 * f64::from(ch) + 0.02 * f64::from(axis) + 1e-4 * f64::from(w);
                out.push_str(&format!(
                    "{:.6},{ch},{axis},{angle:.6},0.00001,{slot}\n",
                    t0 + 1e-3 * f64::from(ch)
                ));
            }
        }
    }
    out
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

/// The fixtures every case finds in its directory.
fn fixtures(dir: &Path) {
    let v = common::vectors("swivel-paper");
    std::fs::write(dir.join("good.toml"), vector_frame()).unwrap();
    for leg in ["l1", "l2", "l3", "l4"] {
        std::os::unix::fs::symlink(
            v.join(format!("swivel-{leg}.lhs")),
            dir.join(format!("{leg}.lhs")),
        )
        .unwrap();
    }
    std::fs::write(dir.join("empty"), b"").unwrap();
    std::fs::write(dir.join("afile"), b"a file, not a directory\n").unwrap();
    std::fs::write(dir.join("random.bin"), random_bytes(3000)).unwrap();
    let l1 = std::fs::read(v.join("swivel-l1.lhs")).unwrap();
    std::fs::write(dir.join("cut.lhs"), &l1[..6]).unwrap();
    std::fs::create_dir(dir.join("dir")).unwrap();
    std::fs::write(dir.join("dark.lhs"), dark_recording()).unwrap();
}

/// A recording of a board that saw no light: STATUS frames only, 2^23 ticks apart.
fn dark_recording() -> Vec<u8> {
    use lighthouse_wire::{Frame, StatusFrame};
    (0..10u32)
        .flat_map(|i| {
            Frame::Status(StatusFrame {
                now: i << 23,
                dropped: 0,
                clock_hz: 50_000_000,
                sensors: 4,
                version: lighthouse_wire::VERSION,
            })
            .to_bytes()
        })
        .collect()
}

/// Every file and directory below `dir`, relative.
fn listing(dir: &Path) -> BTreeSet<PathBuf> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeSet<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            out.insert(p.strip_prefix(root).unwrap().to_path_buf());
            if e.file_type().unwrap().is_dir() {
                walk(root, &p, out);
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out
}

fn run_in(dir: &Path, args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .unwrap()
}

/// Runs one case; returns its stderr line, or what went wrong.
fn check(c: &Case) -> Result<String, String> {
    let dir = tempfile::tempdir().unwrap();
    fixtures(dir.path());
    for (name, contents) in &c.files {
        std::fs::write(dir.path().join(name), contents).unwrap();
    }
    let before = listing(dir.path());
    let o = run_in(dir.path(), &c.args);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let mut problems = Vec::new();
    if o.status.code() != Some(2) {
        problems.push(format!("exit code {:?}, not 2", o.status.code()));
    }
    let lines: Vec<&str> = stderr.lines().collect();
    if lines.len() != 1 {
        problems.push(format!("{} stderr lines, not 1", lines.len()));
    }
    if !stderr.starts_with("error: ") {
        problems.push("stderr does not start with `error: `".into());
    }
    if stderr.contains("panicked") || stdout.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        problems.push("a panic".into());
    }
    // A cause said once: `{:#}` of an error that names its source in its own text would say
    // it twice (`…: Not a directory (os error 20): Not a directory (os error 20)`).
    if stderr.matches("(os error").count() > 1 {
        problems.push("the cause is said twice".into());
    }
    for e in &c.expect {
        if !stderr.contains(e.as_str()) {
            problems.push(format!("message lacks {e:?}"));
        }
    }
    let after = listing(dir.path());
    let new: BTreeSet<PathBuf> = after.difference(&before).cloned().collect();
    let kept: BTreeSet<PathBuf> = c.leaves.iter().cloned().collect();
    if new != kept {
        problems.push(format!("left behind {new:?}, not {kept:?}"));
    }
    if problems.is_empty() {
        Ok(stderr.trim_end().to_string())
    } else {
        Err(format!(
            "{} (`lighthouse {}`): {}\n    stderr: {stderr}",
            c.name,
            c.args.join(" "),
            problems.join("; ")
        ))
    }
}

/// The messages of `docs/errors.md`'s tables, as patterns (`<…>` stands for any text): those
/// written `` `` … `` `` (printed by this test's cases) and those written `` ` … ` `` (errors of the
/// data, checked against the source text).
fn documented() -> (Vec<String>, Vec<String>) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/errors.md")).unwrap();
    let (mut printed, mut data) = (Vec::new(), Vec::new());
    for line in text.lines().filter(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.split(" | ").collect();
        let Some(cell) = cells.get(1).map(|c| c.trim()) else {
            continue;
        };
        if let Some(inner) = cell.strip_prefix("`` ").and_then(|c| c.strip_suffix(" ``")) {
            printed.push(inner.to_string());
        } else if let Some(inner) = cell.strip_prefix('`').and_then(|c| c.strip_suffix('`')) {
            data.push(inner.to_string());
        }
    }
    (printed, data)
}

/// The literal pieces of a pattern around its `<name>` placeholders and `…` ellipses, empty
/// pieces included (a pattern with n placeholders has n + 1 pieces). A `<` that opens no
/// placeholder (`a < b`, `<two words>`) is literal text.
fn split_pattern(pattern: &str) -> Vec<String> {
    let mut parts = Vec::new();
    let mut cur = String::new();
    let mut chars = pattern.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '<' {
            let rest: String = chars.clone().collect();
            if let Some(close) = rest.find('>') {
                if close > 0 && !rest[..close].contains(' ') {
                    parts.push(std::mem::take(&mut cur));
                    for _ in 0..rest[..=close].chars().count() {
                        chars.next();
                    }
                    continue;
                }
            }
        }
        if c == '…' {
            parts.push(std::mem::take(&mut cur));
            continue;
        }
        cur.push(c);
    }
    parts.push(cur);
    parts
}

/// The non-empty literal pieces of a pattern.
fn literal_parts(pattern: &str) -> Vec<String> {
    split_pattern(pattern)
        .into_iter()
        .filter(|p| !p.trim().is_empty())
        .collect()
}

/// The text of every Rust source file of the workspace's libraries.
fn source_text() -> String {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let mut text = String::new();
    let mut stack: Vec<PathBuf> = [
        "host/src",
        "decode/src",
        "toml/src",
        "geometry/src",
        "sim/src",
        "gateware/src",
        "lh1/src",
        "wire/src",
    ]
    .iter()
    .map(|d| root.join(d))
    .collect();
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                text.push_str(&std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    text
}

/// Whether `text` matches `pattern`, where each `<name>` in the pattern stands for any text.
fn matches(pattern: &str, text: &str) -> bool {
    let parts = split_pattern(pattern);
    let (first, last) = (&parts[0], &parts[parts.len() - 1]);
    if parts.len() == 1 {
        return text == first;
    }
    if !text.starts_with(first.as_str()) {
        return false;
    }
    let mut at = first.len();
    for part in &parts[1..parts.len() - 1] {
        match text[at..].find(part.as_str()) {
            Some(p) => at += p + part.len(),
            None => return false,
        }
    }
    text.len() >= at + last.len() && text[at..].ends_with(last.as_str())
}

#[test]
fn every_bad_input_is_one_error_line_exit_2_and_no_output() {
    let cases = cases();
    let mut failures = Vec::new();
    let mut printed = Vec::new();
    for c in &cases {
        match check(c) {
            Ok(line) => printed.push((c.name, line)),
            Err(e) => failures.push(e),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    eprintln!("{} bad inputs, each one `error:` line and exit 2", cases.len());
    if std::env::var_os("LIGHTHOUSE_PRINT_ERRORS").is_some() {
        // For keeping docs/errors.md up to date: every case and the line it printed.
        for (name, line) in &printed {
            eprintln!("{name}\t{line}");
        }
    }

    // Every message a user can get here is in docs/errors.md, and every documented message is
    // still printed by some case (so the table is neither incomplete nor stale).
    let (docs, data) = documented();
    assert!(
        docs.len() >= 20,
        "docs/errors.md has only {} messages",
        docs.len()
    );
    let undocumented: Vec<String> = printed
        .iter()
        .filter(|(_, line)| !docs.iter().any(|d| matches(d, line)))
        .map(|(name, line)| format!("{name}: {line}"))
        .collect();
    assert!(
        undocumented.is_empty(),
        "not in docs/errors.md:\n{}",
        undocumented.join("\n")
    );
    let stale: Vec<&String> = docs
        .iter()
        .filter(|d| !printed.iter().any(|(_, line)| matches(d, line)))
        .collect();
    assert!(
        stale.is_empty(),
        "documented but printed by no case in this test:\n{stale:#?}"
    );

    // The errors of the data: the longest fixed piece of each message is still in the code.
    assert!(
        data.len() >= 5,
        "docs/errors.md lists only {} errors of the data",
        data.len()
    );
    let source = source_text();
    let missing: Vec<&String> = data
        .iter()
        .filter(|d| {
            let parts = literal_parts(d.strip_prefix("error: ").unwrap_or(d));
            // Without the `: ` that joins a context to its cause (it is not in the format string).
            let trim = |p: &str| {
                p.trim_matches(|c: char| c.is_whitespace() || c == ':')
                    .to_string()
            };
            let longest = parts
                .iter()
                .map(|p| trim(p))
                .max_by_key(|p| p.len())
                .unwrap_or_default();
            longest.len() < 8 || !source.contains(&longest)
        })
        .collect();
    assert!(
        missing.is_empty(),
        "documented errors whose text is no longer in the code:\n{missing:#?}"
    );
}

#[test]
fn the_checks_see_what_a_command_writes() {
    // The same harness on a good input: exit 0 and the output file is seen as new, so an empty
    // "left behind" list above means nothing was written, not that the walk missed it.
    let dir = tempfile::tempdir().unwrap();
    fixtures(dir.path());
    let before = listing(dir.path());
    let args: Vec<String> = "legs --frame good.toml --json legs.json"
        .split(' ')
        .map(String::from)
        .collect();
    let o = run_in(dir.path(), &args);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let after = listing(dir.path());
    let new: Vec<_> = after.difference(&before).cloned().collect();
    assert_eq!(new, vec![PathBuf::from("legs.json")]);
    // A recording cut mid-file is not bad input: decode keeps what it holds.
    let l1 = std::fs::read(common::vectors("swivel-paper").join("swivel-l1.lhs")).unwrap();
    std::fs::write(dir.path().join("half.lhs"), &l1[..l1.len() / 2 + 3]).unwrap();
    let args: Vec<String> = "decode half.lhs --json half.json"
        .split(' ')
        .map(String::from)
        .collect();
    let o = run_in(dir.path(), &args);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("half.json")).unwrap()).unwrap();
    assert!(j["frames"].as_u64().unwrap() > 1000, "{j}");
    assert!(j["bad_frames"].as_u64().unwrap() <= 1, "{j}");
}

#[test]
fn pattern_matching_of_the_docs() {
    assert!(matches(
        "error: <file>: the file is empty",
        "error: x.lhs: the file is empty"
    ));
    assert!(matches(
        "error: <file>:<line>: key `<path>`: <why>",
        "error: f.toml:12: key `a[1].b`: bad"
    ));
    assert!(!matches(
        "error: <file>: the file is empty",
        "error: x.lhs: the file is empty!"
    ));
    assert!(!matches("error: --sensors: <why>", "error: --baud: x"));
    assert!(matches("error: a < b", "error: a < b"));
    assert!(matches("error: x (<a>; …)", "error: x (1; 2; 3)"));
    assert!(matches("error: <a> and <b>", "error: 1 and 2"));
    assert!(!matches("exact", "exact plus"));
    assert_eq!(
        literal_parts("leg <leg>: none of <n> samples (x …)"),
        vec!["leg ", ": none of ", " samples (x ", ")"]
    );
}

#!/usr/bin/env python3
"""`lighthouse calibrate` (and, with --validate, `lighthouse calibrate` followed by
`lighthouse validate`) against the plain numpy/scipy baseline (`swivel_baseline.py`, with
--validate its own `--validate` run), on the same paper-size recordings, in one run; plus the
peak resident memory of both.

    python3 bench/baseline/time_baseline.py [--repeats N] [--validate] [--json OUT]

1. Builds the release `lighthouse` binary and simulates the shipped paper scene once
   (`lighthouse simulate --scene paper`: 4 legs × 10 turns, ~7 MB of recordings) into
   bench/out/paper/.
2. Runs, each N times under `/usr/bin/time -v` (wall, user + system CPU, peak RSS):
   * `lighthouse calibrate` as a user runs it (plots, bundle adjustment);
   * `lighthouse calibrate --no-plots`;
   * `lighthouse calibrate --sequential --no-bundle --no-plots`: the same method as the
     baseline (legs from distances, then each sensor from its ratios);
   * the baseline, `swivel_baseline.py`, on the same files.
   With --validate each `lighthouse calibrate` is followed by `lighthouse validate` of the
   same recordings with the frame it wrote (the times are their sums; the default
   configuration with its plots, the others without), one more pair validates without the
   triplet estimate (`--no-triplets`, what the baseline's validation computes: one pose per
   sample, measured positions only, where ours also does the design positions), and the
   baseline runs with `--validate` (OpenCV's SQPnP per sample); and `lighthouse calibrate
   --validate`, both jobs in one process from one decode of each recording (as the baseline's
   `--validate` run does them), by default and with the baseline's method.
3. Prints medians and min–max, the ratio baseline / ours for each configuration (CPU time, the
   figure that survives a shared machine, and wall time), how far the baseline's sensor
   positions are from ours and both from the simulator's truth; with --validate also the
   calibrate / validate split of ours, the baseline's stages, and both σ per leg.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchenv import ROOT, ensure_venv, lighthouse_exe  # noqa: E402

OUT = ROOT / "bench" / "out"
BASELINE = Path(__file__).resolve().parent / "swivel_baseline.py"


def run_timed(cmd, cwd=ROOT):
    """Runs cmd under /usr/bin/time -v; returns wall s, CPU s (user + sys), peak RSS (bytes)."""
    time_bin = shutil.which("time") or "/usr/bin/time"
    if not Path(time_bin).exists():
        sys.exit("error: /usr/bin/time is missing (apt-get install time)")
    r = subprocess.run([time_bin, "-v", *map(str, cmd)], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"error: {' '.join(map(str, cmd))} exited {r.returncode}:\n{r.stderr[-2000:]}")
    err = r.stderr

    def field(name):
        m = re.search(rf"^\s*{re.escape(name)}: (.+)$", err, re.M)
        if not m:
            sys.exit(f"error: no '{name}' in /usr/bin/time output")
        return m.group(1).strip()

    wall = field("Elapsed (wall clock) time (h:mm:ss or m:ss)")
    parts = [float(p) for p in wall.split(":")]
    wall_s = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
    cpu = float(field("User time (seconds)")) + float(field("System time (seconds)"))
    rss = int(field("Maximum resident set size (kbytes)")) * 1024
    return {"wall_s": wall_s, "cpu_s": cpu, "rss_bytes": rss, "stdout": r.stdout}


def run_chain(cmds):
    """run_timed for each command in turn: the times summed, the peak RSS the largest, and each
    command's own CPU and wall time (`parts`)."""
    runs = [run_timed(c) for c in cmds]
    return {"wall_s": sum(r["wall_s"] for r in runs), "cpu_s": sum(r["cpu_s"] for r in runs),
            "rss_bytes": max(r["rss_bytes"] for r in runs),
            "parts": [{"cpu_s": r["cpu_s"], "wall_s": r["wall_s"]} for r in runs]}


def summary(runs, key):
    v = sorted(r[key] for r in runs)
    return {"median": v[len(v) // 2], "min": v[0], "max": v[-1]}


def main():
    ensure_venv()
    import numpy as np

    ap = argparse.ArgumentParser(description="lighthouse calibrate vs the numpy/scipy baseline")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--validate", action="store_true",
                    help="time calibrate followed by validate against the baseline's --validate")
    ap.add_argument("--json")
    a = ap.parse_args()
    a.json = a.json or str(OUT / ("baseline-validate.json" if a.validate else "baseline.json"))

    subprocess.run(["cargo", "build", "-q", "--profile", "bench", "-p", "lighthouse"], cwd=ROOT, check=True)
    exe = lighthouse_exe()
    paper = OUT / "paper"
    if not (paper / "truth.json").exists():
        subprocess.run([exe, "simulate", "--scene", "paper", "--out", paper], cwd=ROOT, check=True,
                       capture_output=True)
    frame = tomllib.loads((paper / "frame.toml").read_text())
    legs = [l["name"] for l in frame["leg"]]
    files = [paper / f"swivel-{l}.lhs" for l in legs]
    total_bytes = sum(f.stat().st_size for f in files)
    swivel = [x for l, f in zip(legs, files) for x in ("--swivel", f"{l}={f}")]
    cal = lambda out, *flags: [exe, "calibrate", "--frame", paper / "frame.toml", *swivel, "--out", out, *flags]

    val = lambda out, *flags: [exe, "validate", "--frame", out / "frame.toml", *swivel,
                               "--json", out / "validation.json", *flags]
    configs = [
        ("lighthouse calibrate (plots, bundle adjustment)", [cal(OUT / "cal-default")]),
        ("lighthouse calibrate --no-plots", [cal(OUT / "cal-noplots", "--no-plots")]),
        ("lighthouse calibrate --sequential --no-bundle --no-plots (the baseline's method)",
         [cal(OUT / "cal-same", "--sequential", "--no-bundle", "--no-plots")]),
    ]
    if a.validate:
        configs = [
            ("calibrate + validate (plots, bundle adjustment)",
             configs[0][1] + [val(OUT / "cal-default", "--plot", OUT / "cal-default" / "validation.svg")]),
            ("calibrate --no-plots + validate", configs[1][1] + [val(OUT / "cal-noplots")]),
            ("calibrate --no-plots + validate --no-triplets",
             configs[1][1] + [val(OUT / "cal-noplots", "--no-triplets")]),
            ("calibrate --sequential --no-bundle --no-plots + validate (the baseline's method)",
             configs[2][1] + [val(OUT / "cal-same")]),
            # One process, each recording decoded once, as the baseline's own --validate run.
            ("calibrate --validate (one process; plots, bundle adjustment)",
             [cal(OUT / "cal-together", "--validate")]),
            ("calibrate --validate --sequential --no-bundle --no-plots (one process, the baseline's method)",
             [cal(OUT / "cal-together-same", "--validate", "--sequential", "--no-bundle", "--no-plots")]),
        ]
    base_json = OUT / "baseline-result.json"
    base_cmd = [sys.executable, BASELINE, "--frame", paper / "frame.toml", *swivel, "--json", base_json,
                *(["--validate"] if a.validate else [])]
    results = {}
    # Interleaved, so a burst of load on the shared machine hits every configuration alike.
    for _ in range(a.repeats):
        for name, cmds in configs:
            results.setdefault(name, []).append(run_chain(cmds))
        results.setdefault("baseline", []).append(run_timed(base_cmd))

    base = results["baseline"]
    rows = []
    print(f"paper-size experiment: {len(files)} recordings, {total_bytes / 1e6:.2f} MB; repeats {a.repeats}")
    print(f"{'':84} {'CPU s':>18} {'wall s':>18} {'peak RSS':>9}  baseline ÷ ours (CPU, wall)")
    for name, runs in list(results.items()):
        cpu, wall, rss = summary(runs, "cpu_s"), summary(runs, "wall_s"), summary(runs, "rss_bytes")
        row = {"name": name, "cpu_s": cpu, "wall_s": wall, "rss_bytes": rss}
        ratio = ""
        if name != "baseline":
            row["ratio_cpu"] = summary(base, "cpu_s")["median"] / cpu["median"]
            row["ratio_wall"] = summary(base, "wall_s")["median"] / wall["median"]
            ratio = f"  {row['ratio_cpu']:5.1f}×, {row['ratio_wall']:5.1f}×"
        rows.append(row)
        label = "baseline: swivel_baseline.py (numpy/scipy)" if name == "baseline" else name
        print(f"{label:84} {cpu['median']:6.3f} [{cpu['min']:.2f}–{cpu['max']:.2f}] "
              f"{wall['median']:6.3f} [{wall['min']:.2f}–{wall['max']:.2f}] {rss['max'] / 2**20:6.1f} MiB{ratio}")

    # Does the baseline really compute the answer? Its sensor positions against ours and truth.
    bres = json.loads(base_json.read_text())
    truth = json.loads((paper / "truth.json").read_text())
    chans = [s["channel"] for s in frame["sensor"]]
    b = np.array([bres["sensors"][str(c)] for c in chans])
    agree = {}
    for name, out in [("default", OUT / "cal-default"), ("same method", OUT / "cal-same")]:
        of = tomllib.loads((out / "frame.toml").read_text())
        o = np.array([next(s["position"] for s in of["sensor"] if s["channel"] == c) for c in chans])
        agree[name] = float(np.max(np.linalg.norm((b - o)[:, :2], axis=1)))
    t = np.array([next(s["position"] for s in truth["sensors"] if s["channel"] == c) for c in chans])
    # Truth is in the simulator's frame B; the calibrations sit on the design by a rigid fit of
    # the legs, so compare shapes: sensor-to-sensor distances.
    def pair_d(p):
        return np.array([np.linalg.norm(p[i, :2] - p[j, :2]) for i in range(len(p)) for j in range(i)])
    shape = {"baseline": float(np.max(np.abs(pair_d(b) - pair_d(t))))}
    for name, out in [("default", OUT / "cal-default"), ("same method", OUT / "cal-same")]:
        of = tomllib.loads((out / "frame.toml").read_text())
        o = np.array([next(s["position"] for s in of["sensor"] if s["channel"] == c) for c in chans])
        shape[name] = float(np.max(np.abs(pair_d(o) - pair_d(t))))
    print()
    print("largest x-y distance of a baseline sensor position from ours: "
          + ", ".join(f"{k} {v * 1e6:.2f} µm" for k, v in agree.items()))
    print("largest error of a sensor-to-sensor distance against the truth: "
          + ", ".join(f"{k} {v * 1e3:.3f} mm" for k, v in shape.items()))
    print(f"baseline stages (wall s, last run): "
          + ", ".join(f"{k} {v:.2f}" for k, v in bres["timings_s"].items()))
    split = {}
    if a.validate:
        # Where our time goes: calibrate and validate apart (median CPU s over the repeats).
        for name, runs in results.items():
            if name == "baseline" or len(runs[0]["parts"]) < 2:
                continue
            parts = [sorted(r["parts"][k]["cpu_s"] for r in runs)[len(runs) // 2] for k in range(2)]
            split[name] = {"calibrate_cpu_s": parts[0], "validate_cpu_s": parts[1]}
            print(f"{name}: calibrate {parts[0]:.3f} s, validate {parts[1]:.3f} s CPU (medians)")
        # (cal-noplots/validation.json is the --no-triplets run's, written last.)
        ours = json.loads((OUT / "cal-default" / "validation.json").read_text())
        print("σ per leg (all-sensor poses, measured positions), µm: "
              + ", ".join(f"{l['name']} ours {l['sigma'] * 1e6:.2f} (triplets {l['sigma_triplets'] * 1e6:.2f})"
                          f" baseline {bres['validation_sigma'][l['name']][0] * 1e6:.2f}"
                          for l in ours["legs"]))
    out = {"bytes": total_bytes, "repeats": a.repeats, "rows": rows, "agreement_m": agree,
           "shape_error_m": shape, "baseline_stages_s": bres["timings_s"], "split": split,
           "commands": {name: " && ".join(" ".join(map(str, c)) for c in cmds)
                        for name, cmds in configs + [("baseline", [base_cmd])]}}
    Path(a.json).write_text(json.dumps(out, indent=1))
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()

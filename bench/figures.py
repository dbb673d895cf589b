#!/usr/bin/env python3
"""Runs every benchmark of the project and regenerates bench/figures.md from what they measured.

    python3 bench/figures.py            # or bench/figures.sh

One row per figure: what, median, spread, the baseline measured in the same run with the ratio,
and the command that made it. Nothing in the table is typed in: every number is read from the
output of a command this script ran (criterion's sample files, the JSON of the comparison
scripts, /usr/bin/time -v).

* criterion benches, with short measurement times (`--warm-up-time 1 --measurement-time 3`;
  benches that set their own times keep them): stream decoding, conic fit, pose, the gateware
  simulation, the paper scene simulation, the full calibration and the validation pass;
* `bench/compare_opencv.py`: our pose and conic fit against OpenCV on the same inputs;
* `bench/baseline/time_baseline.py`: `lighthouse calibrate` against a numpy/scipy baseline of
  the same method, with peak RSS;
* `cargo bench -p lighthouse --bench calibrate_stages`: where the calibration spends its time.
"""

import datetime
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchenv import ROOT, ensure_venv, target_dir  # noqa: E402

OUT = ROOT / "bench" / "out"
SHORT = ["--warm-up-time", "1", "--measurement-time", "3", "--noplot"]


def sh(cmd, **kw):
    print(f"$ {' '.join(cmd)}", file=sys.stderr, flush=True)
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.exit(f"error: {' '.join(cmd)} exited {r.returncode}:\n{r.stderr[-3000:]}")
    return r.stdout


def criterion_samples():
    """full_id -> (per-iteration times in s, throughput bytes or None), from target/criterion."""
    out = {}
    for bj in (target_dir() / "criterion").glob("**/new/benchmark.json"):
        b = json.loads(bj.read_text())
        s = json.loads((bj.parent / "sample.json").read_text())
        per = sorted(t / i * 1e-9 for t, i in zip(s["times"], s["iters"]))
        tp = (b.get("throughput") or {}).get("Bytes")
        out[b["full_id"]] = (per, tp)
    return out


def quartiles(v):
    v = sorted(v)
    q = lambda p: v[min(len(v) - 1, max(0, round((len(v) - 1) * p)))]
    return q(0.5), q(0.25), q(0.75)


def si_time(s):
    for unit, f in (("s", 1), ("ms", 1e3), ("µs", 1e6), ("ns", 1e9)):
        if s * f >= 1:
            return f"{s * f:.3g} {unit}"
    return f"{s * 1e9:.3g} ns"


def machine():
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next((l.split(":", 1)[1].strip() for l in lscpu.splitlines() if l.startswith("Model name")), "?")
    nproc = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    return f"{model}, nproc {nproc}"


def main():
    ensure_venv()
    started = datetime.datetime.now(datetime.timezone.utc)
    load0 = os.getloadavg()
    OUT.mkdir(parents=True, exist_ok=True)
    rows = []  # (what, median, spread, baseline and ratio, command)

    benches = [
        ("lighthouse-wire", "decode"),
        ("lighthouse-geometry", "conic"),
        ("lighthouse-geometry", "pose"),
        ("lighthouse-gateware", "sim_speed"),
        ("lighthouse-sim", "paper"),
        ("lighthouse", "calibrate"),
    ]
    stdout = {}
    for pkg, bench in benches:
        cmd = ["cargo", "bench", "-q", "-p", pkg, "--bench", bench, "--", *SHORT]
        stdout[bench] = (" ".join(cmd), sh(cmd))
    cs = criterion_samples()

    def crit(full_id, what, bench, base_id=None, base_name=None, unit=None):
        if full_id not in cs:
            sys.exit(f"error: criterion has no samples for {full_id!r}")
        per, tp = cs[full_id]
        med, q1, q3 = quartiles(per)
        fig = si_time(med)
        spread = f"IQR {si_time(q1)}–{si_time(q3)} ({len(per)} samples)"
        if unit == "MiB/s" and tp:
            fig = f"{tp / med / 2**20:.0f} MiB/s ({si_time(med)} for {tp / 1e3:.0f} kB)"
            spread = f"IQR {tp / q3 / 2**20:.0f}–{tp / q1 / 2**20:.0f} MiB/s ({len(per)} samples)"
        if unit and unit.startswith("cycles/s:"):
            cycles = float(unit.split(":")[1])
            fig = f"{cycles / med / 1e3:.0f} k cycles/s ({si_time(med)} per {cycles / 1e3:.0f} k cycles)"
        base = "—"
        if base_id:
            bmed = quartiles(cs[base_id][0])[0]
            base = f"{base_name}: {si_time(bmed)}; ratio {med / bmed:.2f}"
        rows.append((what, fig, spread, base, stdout[bench][0]))

    crit("wire/decode_events_swivel_paper", "stream decoding, bytes → events (the four swivel-paper vectors)",
         "decode", "wire/baseline_split_on_delimiters", "splitting on delimiters only", unit="MiB/s")
    crit("fit_scatter 10k/fast", "conic fit, 10,000 points (fit_scatter)", "conic",
         "fit_scatter 10k/baseline", "the previous fit_scatter (kept in the bench)")
    crit("slow/fit_svd 10k", "conic fit by SVD of the N×6 design matrix, 10,000 points (fit_svd)", "conic",
         "fit_scatter 10k/fast", "fit_scatter")
    crit("fit_robust (scatter) 10k", "conic fit with outlier rounds, 10,000 points (fit_robust)", "conic",
         "fit_scatter 10k/fast", "one fit_scatter")
    for layout in ("4 coplanar", "8 non-coplanar"):
        for kind in ("exact", "noisy"):
            crit(f"pose warm, {layout}, {kind}/fast",
                 f"pose per sample, {layout} sensors, {kind} images, warm start (solve_from)", "pose",
                 f"pose warm, {layout}, {kind}/baseline", "the previous LM (kept in the bench)")
            crit(f"pose cold, {layout}, {kind}",
                 f"pose per sample, {layout} sensors, {kind} images, cold start (solve)", "pose",
                 f"pose warm, {layout}, {kind}/fast", "warm start")
    crit("simulate_top_n4/200k_busy_ticks", "rust-hdl simulation of the full top, N = 4", "sim_speed",
         unit="cycles/s:200000")
    ver = [l for l in stdout["sim_speed"][1].splitlines() if l.startswith(("Verilator", "rust-hdl stepping"))]
    if ver:
        rows[-1] = rows[-1][:3] + ("; ".join(ver),) + rows[-1][4:]
    crit("paper/4 legs x 10 turns, software model", "paper scene through the gateware software model (4 legs × 10 turns)",
         "paper", "paper/4 legs x 10 turns, world only (pin pulses)", "world model alone")
    crit("paper experiment/decode + calibrate", "full calibration of the paper scene from raw recordings (library, no files)",
         "calibrate", "paper experiment/decode 4 recordings (baseline)", "decoding alone")
    crit("paper experiment/decode + calibrate, no bundle adjustment", "the same without the bundle adjustment",
         "calibrate", "paper experiment/decode 4 recordings (baseline)", "decoding alone")
    crit("paper experiment/validate (decoded runs, calibrated frame)", "validation pass of the paper scene (decoded runs)",
         "calibrate", "paper experiment/decode + calibrate", "full calibration")

    # Ours against OpenCV on the same inputs.
    cmp_cmd = ["python3", "bench/compare_opencv.py", "--repeats", "7"]
    sh([sys.executable, "bench/compare_opencv.py", "--repeats", "7"])
    cmp = json.loads((OUT / "compare_opencv.json").read_text())
    res = cmp["results"]
    ours = {(r["kind"], r.get("layout"), r.get("set"), r["method"]): r for r in res if r["method"].startswith("ours")}
    acc_rows = []
    for r in res:
        t = r["time"]
        spread = f"min–max {si_time(t['min'])}–{si_time(t['max'])} ({cmp['repeats']} repeats)"
        a = r["accuracy"]
        if r["kind"] == "pose":
            what = f"pose, {r['layout']}, {r['set']} ({r['calls']} calls): {r['method']}"
            acc = (f"rotation {a.get('rot_median', float('nan')):.2e} rad, translation "
                   f"{a.get('trans_median', float('nan')) * 1e3:.3f} mm (medians); {a['failed']} failed")
        else:
            what = f"conic, 10,000 points: {r['method']}"
            acc = (f"centre {a['centre_err']:.1e}, semi-axes {a['semi_axes_err']:.1e}, "
                   f"angle {a['angle_err']:.1e} rad")
        base = "—"
        if "ratio" in r:
            base = f"{r['ratio_to']} is {r['ratio']:.1f}× faster"
        if r["method"].startswith("ours") or r.get("set") == "samples" or r["kind"] == "conic":
            rows.append((what, si_time(t["median"]), spread, base, " ".join(cmp_cmd)))
        acc_rows.append((what, si_time(t["median"]), acc))
    b = cmp["binding_per_call"]
    rows.append(("Python → cv2 call cost (cv2.Rodrigues of a 3-vector), included in every OpenCV time above",
                 si_time(b["median"]), f"min–max {si_time(b['min'])}–{si_time(b['max'])}", "—", " ".join(cmp_cmd)))

    # Ours against the numpy/scipy baseline, and peak RSS.
    base_cmd = ["python3", "bench/baseline/time_baseline.py", "--repeats", "5"]
    sh([sys.executable, "bench/baseline/time_baseline.py", "--repeats", "5"])
    bl = json.loads((OUT / "baseline.json").read_text())
    brow = next(r for r in bl["rows"] if r["name"] == "baseline")
    for r in bl["rows"]:
        c, w = r["cpu_s"], r["wall_s"]
        what = (f"{r['name']}, paper scene ({bl['bytes'] / 1e6:.1f} MB of recordings), CPU time"
                if r["name"] != "baseline" else
                f"numpy/scipy baseline of the same method (bench/baseline/swivel_baseline.py), CPU time")
        base = "—"
        if "ratio_cpu" in r:
            base = (f"numpy/scipy baseline {brow['cpu_s']['median']:.2f} s CPU: ours {r['ratio_cpu']:.1f}× faster "
                    f"(wall: {r['ratio_wall']:.1f}×)")
        rows.append((what, f"{c['median']:.3f} s (wall {w['median']:.3f} s)",
                     f"min–max {c['min']:.3f}–{c['max']:.3f} s ({bl['repeats']} repeats)", base, " ".join(base_cmd)))
    for r in bl["rows"]:
        m = r["rss_bytes"]
        rows.append((f"peak RSS: {r['name']}", f"{m['median'] / 2**20:.1f} MiB",
                     f"min–max {m['min'] / 2**20:.1f}–{m['max'] / 2**20:.1f} MiB",
                     f"recordings {bl['bytes'] / 2**20:.1f} MiB", "/usr/bin/time -v, in " + " ".join(base_cmd)))

    # Where the calibration spends its time.
    st_cmd = ["cargo", "bench", "-q", "-p", "lighthouse", "--bench", "calibrate_stages", "--", "5"]
    st_out = sh(st_cmd)
    st = json.loads(next(l[5:] for l in st_out.splitlines() if l.startswith("JSON ")))
    whole = st["stages"][-1]["cpu_s"]

    # The goals of issue 7, each against the figure above that measures it.
    def med(full_id):
        return quartiles(cs[full_id][0])[0]

    default = next(r for r in bl["rows"] if r["name"].startswith("lighthouse calibrate (plots"))
    same = next(r for r in bl["rows"] if "--sequential" in r["name"])
    rss = max(r["rss_bytes"]["max"] for r in bl["rows"] if r["name"] != "baseline")
    goals = [
        ("pose per sample, 4 coplanar sensors, noisy images (criterion, warm / cold)", "≤ 1 µs",
         f"{si_time(med('pose warm, 4 coplanar, noisy/fast'))} / {si_time(med('pose cold, 4 coplanar, noisy'))}",
         med("pose warm, 4 coplanar, noisy/fast") <= 1e-6),
        ("conic fit, 10,000 points (criterion, fit_scatter)", "≤ 30 µs", si_time(med("fit_scatter 10k/fast")),
         med("fit_scatter 10k/fast") <= 30e-6),
        ("`lighthouse calibrate` vs the numpy/scipy baseline (CPU time)", "≥ 30×",
         f"{default['ratio_cpu']:.1f}× as a user runs it; {same['ratio_cpu']:.1f}× with the baseline's own method",
         default["ratio_cpu"] >= 30),
        ("peak RSS of `lighthouse calibrate`", "≤ 100 MB", f"{rss / 1e6:.1f} MB", rss <= 100e6),
    ]

    finished = datetime.datetime.now(datetime.timezone.utc)
    load1 = os.getloadavg()
    md = [
        "# Figures",
        "",
        f"Regenerated by `python3 bench/figures.py` (or `bench/figures.sh`) on "
        f"{started:%Y-%m-%d %H:%M}–{finished:%H:%M} UTC.",
        "",
        f"* machine: {machine()}; load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end "
        f"(the machine is shared: wall times are pessimistic, CPU times less so);",
        f"* criterion: median and interquartile range of the per-iteration time over its samples, "
        f"`{' '.join(SHORT)}` unless the bench sets its own;",
        f"* the Python scripts: median and min–max over repeats; OpenCV {cmp['opencv']} through its Python binding "
        f"(its per-call cost is a row of its own);",
        "* a criterion ratio is this row's median time ÷ the baseline's median time (below 1: faster than the "
        "baseline); the comparison rows say how many times faster ours is.",
        "",
        "| what | median | spread | baseline in the same run, ratio | command |",
        "|---|---|---|---|---|",
    ]
    for what, fig, spread, base, cmd in rows:
        md.append(f"| {what} | {fig} | {spread} | {base} | `{cmd}` |")
    md += [
        "",
        "## Goals (issue 7), from the rows above",
        "",
        "| goal | target | measured | met |",
        "|---|---|---|---|",
    ]
    for what, target, got, ok in goals:
        md.append(f"| {what} | {target} | {got} | {'yes' if ok else '**no**'} |")
    md += [
        "",
        "## Accuracy against the known truth (same runs)",
        "",
        f"Pose inputs: {cmp['manifest']['pose']['image_noise']}, σ = {cmp['manifest']['pose']['image_noise_sigma']:g}; "
        f"the single scene is noise-free. Conic: {cmp['manifest']['conic']['noise']}. "
        "A pose counts as failed when it is more than 0.1 rad off (e.g. the mirror solution).",
        "",
        "| solver | per call | accuracy |",
        "|---|---|---|",
    ]
    for what, t, acc in acc_rows:
        md.append(f"| {what} | {t} | {acc} |")
    md += [
        "",
        f"Sensor positions, paper scene: the baseline's are at most {bl['agreement_m']['same method'] * 1e6:.2f} µm "
        f"(x–y) from ours with the same method and {bl['agreement_m']['default'] * 1e6:.1f} µm from ours by default; "
        "largest error of a sensor-to-sensor distance against the simulator's truth: "
        + ", ".join(f"{k} {v * 1e3:.3f} mm" for k, v in bl["shape_error_m"].items()) + ".",
        "",
        "## Where `lighthouse calibrate` spends its time (paper scene)",
        "",
        f"`{' '.join(st_cmd)}`: median of {st['repeats']} repeats per stage, {st['bytes'] / 1e6:.1f} MB of recordings.",
        "",
        "Each stage is timed alone; the calibration rows include everything after decoding (the one with the "
        "bundle adjustment includes the one without), the validation is `lighthouse validate`, not a part of "
        "`calibrate`.",
        "",
        "| stage | CPU | wall | share of the whole (CPU) |",
        "|---|---|---|---|",
    ]
    for s in st["stages"]:
        share = "not part of calibrate" if s["stage"].startswith("validation") else f"{100 * s['cpu_s'] / whole:.1f} %"
        md.append(f"| {s['stage']} | {si_time(s['cpu_s'])} | {si_time(s['wall_s'])} | {share} |")
    md.append("")
    (ROOT / "bench" / "figures.md").write_text("\n".join(md))
    print("wrote bench/figures.md")


if __name__ == "__main__":
    main()

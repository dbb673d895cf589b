#!/usr/bin/env python3
"""Our pose solver and conic fit against OpenCV's, on the same inputs, in one run.

    python3 bench/compare_opencv.py [--repeats N] [--json OUT]

1. Makes `bench/.venv` and installs opencv-python-headless, numpy and scipy into it if missing,
   then runs itself again inside it.
2. Builds and runs `geometry/examples/export_bench_inputs.rs`, which writes the exact inputs of
   the pose and conic benches (`lighthouse_geometry::bench_inputs`) with their truth to
   `bench/out/inputs/`.
3. Runs `geometry/examples/time_bench_inputs.rs` on them (our side), then OpenCV on the same
   files: cv2.solvePnP with SOLVEPNP_SQPNP, SOLVEPNP_IPPE (coplanar sensors, on the plane's own
   coordinates), SOLVEPNP_ITERATIVE from scratch and from the previous sample's pose (the
   analogue of our warm start), and cv2.fitEllipseDirect.
4. Prints per-call time (median and min–max over the repeats) and accuracy against the truth
   for both sides, and the speed ratio OpenCV / ours.

Per-call time is a repeat's wall time over its calls. OpenCV is called through its Python
binding, whose cost per call (argument conversion) is measured in the same run and printed so
that it can be taken off; the ratio itself is as measured, binding included.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchenv import ROOT, ensure_venv  # noqa: E402

OUT = ROOT / "bench" / "out"


def cargo_example(name, *args):
    """Runs a lighthouse-geometry example (bench profile: the criterion benches' build); returns its stdout."""
    cmd = ["cargo", "run", "-q", "--profile", "bench", "-p", "lighthouse-geometry", "--example", name, "--", *args]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"error: {' '.join(cmd)} failed:\n{r.stderr}")
    return r.stdout


def stats(per_call):
    s = sorted(per_call)
    return {"median": s[len(s) // 2], "min": s[0], "max": s[-1]}


def fmt_us(x):
    return f"{x * 1e6:8.2f} µs"


def main():
    ensure_venv()
    import argparse

    import cv2
    import numpy as np

    ap = argparse.ArgumentParser(description="ours vs OpenCV: pose and conic fit")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", default=str(OUT / "compare_opencv.json"))
    a = ap.parse_args()
    cv2.setNumThreads(1)

    inputs = OUT / "inputs"
    cargo_example("export_bench_inputs", str(inputs))
    manifest = json.loads((inputs / "manifest.json").read_text())

    K = np.eye(3)

    def load(name):
        return np.loadtxt(inputs / name, delimiter=",", skiprows=1, ndmin=2)

    def pose_acc(truth, est):
        rot, tra, failed = [], [], 0
        for (rt, tt), e in zip(truth, est):
            if e is None:
                failed += 1
                continue
            re, te = e
            Rt, _ = cv2.Rodrigues(rt)
            Re, _ = cv2.Rodrigues(re)
            c = np.clip((np.trace(Re @ Rt.T) - 1) / 2, -1, 1)
            r = float(np.arccos(c))
            if not r < 0.1:
                failed += 1
                continue
            rot.append(r)
            tra.append(float(np.linalg.norm(te.ravel() - tt)))
        if not rot:
            return {"failed": failed}
        q = lambda v, p: float(np.sort(v)[int(round((len(v) - 1) * p))])
        return {"rot_median": q(rot, 0.5), "rot_p95": q(rot, 0.95), "trans_median": q(tra, 0.5),
                "trans_p95": q(tra, 0.95), "failed": failed}

    results = []
    # The binding's own cost per call: cv2.Rodrigues of a 3-vector does almost no work.
    v = np.array([0.1, 0.2, 0.3])
    over = []
    for _ in range(a.repeats):
        t = time.perf_counter()
        for _ in range(10000):
            cv2.Rodrigues(v)
        over.append((time.perf_counter() - t) / 10000)
    binding = stats(over)

    # OpenCV's cases, each a function of one repeat returning (per-call s, result).
    cases = []
    for layout in manifest["pose"]["layouts"]:
        slug = layout["slug"]
        obj = load(f"pose-{slug}-object.csv")
        for set_ in ("scene", "samples"):
            rows = load(f"pose-{slug}-{set_}.csv")
            reps = 1000 if len(rows) == 1 else 1  # the single scene: ~1,000 calls per repeat
            rows = np.repeat(rows, reps, axis=0)
            truth = [(r[0:3].copy(), r[3:6].copy()) for r in rows]
            prev = [(r[6:9].reshape(3, 1).copy(), r[9:12].reshape(3, 1).copy()) for r in rows]
            imgs = [np.ascontiguousarray(r[12:].reshape(-1, 2)) for r in rows]
            none = np.zeros(3)
            methods = [("OpenCV SQPNP", cv2.SOLVEPNP_SQPNP, none, False),
                       ("OpenCV ITERATIVE cold", cv2.SOLVEPNP_ITERATIVE, none, False),
                       ("OpenCV ITERATIVE warm (previous pose)", cv2.SOLVEPNP_ITERATIVE, none, True)]
            if layout["coplanar"]:
                # IPPE on the plane's own coordinates (z = 0); the pose is shifted back after.
                methods.insert(1, ("OpenCV IPPE (plane coordinates)", cv2.SOLVEPNP_IPPE,
                                   np.array([0.0, 0.0, obj[0, 2]]), False))
            for name, flag, shift, warm in methods:
                def run(o=obj - shift, flag=flag, shift=shift, warm=warm, imgs=imgs, prev=prev):
                    est = []
                    t = time.perf_counter()
                    if warm:
                        for m, (r0, t0) in zip(imgs, prev):
                            ok, r, tv = cv2.solvePnP(o, m, K, None, r0.copy(), t0.copy(), True, flags=flag)
                            est.append((r, tv) if ok else None)
                    else:
                        for m in imgs:
                            ok, r, tv = cv2.solvePnP(o, m, K, None, flags=flag)
                            est.append((r, tv) if ok else None)
                    dt = (time.perf_counter() - t) / len(imgs)
                    est = [None if e is None else (e[0], e[1].ravel() - cv2.Rodrigues(e[0])[0] @ shift)
                           for e in est]
                    return dt, est
                cases.append(({"kind": "pose", "layout": slug, "set": set_, "method": name, "calls": len(imgs)},
                              run, truth))

    pts32 = load("conic-points.csv").astype(np.float32)
    truth_e = manifest["conic"]["truth"]
    calls = 200

    def fit_cv():
        t = time.perf_counter()
        for _ in range(calls):
            box = cv2.fitEllipseDirect(pts32)
        return (time.perf_counter() - t) / calls, box

    cases.append(({"kind": "conic", "method": "OpenCV fitEllipseDirect (float32 points)", "calls": calls},
                  fit_cv, None))

    # Repeats interleave the two sides (ours: one run of the Rust timer, then every OpenCV case
    # once), so a burst of load on the shared machine hits both alike.
    per = {}
    ours = {}
    last = {}
    for _ in range(a.repeats):
        for o in json.loads(cargo_example("time_bench_inputs", str(inputs), "1")):
            key = (o["kind"], o.get("layout"), o.get("set"), o["method"])
            if key in ours:
                ours[key]["per_call_s"] += o["per_call_s"]
            else:
                ours[key] = o
        for i, (meta, run, _) in enumerate(cases):
            dt, res = run()
            per.setdefault(i, []).append(dt)
            last[i] = res
    for i, (meta, run, truth) in enumerate(cases):
        r = dict(meta, per_call_s=per[i])
        if meta["kind"] == "pose":
            r["accuracy"] = pose_acc(truth, last[i])
        else:
            (cx, cy), (w, h), ang = last[i]
            # OpenCV gives full axis lengths and the angle (degrees) of the first one.
            major, minor, ang = (w, h, np.radians(ang)) if w >= h else (h, w, np.radians(ang) + np.pi / 2)
            ang = (ang + np.pi / 2) % np.pi - np.pi / 2
            r["ellipse"] = {"centre": [cx, cy], "semi_axes": [major / 2, minor / 2], "angle": ang}
        results.append(r)
    results.extend(ours.values())
    truth = truth_e
    for r in results:
        r["time"] = stats(r["per_call_s"])
        if r["kind"] == "conic":
            e = r["ellipse"]
            r["accuracy"] = {
                "centre_err": float(np.hypot(e["centre"][0] - truth["centre"][0], e["centre"][1] - truth["centre"][1])),
                "semi_axes_err": float(max(abs(e["semi_axes"][k] - truth["semi_axes"][k]) for k in (0, 1))),
                "angle_err": float(abs((e["angle"] - truth["angle"] + np.pi / 2) % np.pi - np.pi / 2)),
            }

    # Ratios: each OpenCV method over our comparable method on the same inputs.
    def ours_of(r, warm):
        for o in results:
            if o["method"].startswith("ours") and o["kind"] == r["kind"] and o.get("layout") == r.get("layout") \
                    and o.get("set") == r.get("set"):
                if r["kind"] == "conic" and o["method"] == "ours fit_scatter":
                    return o
                if r["kind"] == "pose" and ("warm" in o["method"]) == warm:
                    return o
        return None

    print(f"machine: {os.uname().machine}, {os.cpu_count()} logical CPUs; OpenCV {cv2.__version__}, "
          f"numpy {np.__version__}; repeats {a.repeats}")
    print(f"Python → cv2 binding cost per call (cv2.Rodrigues of a 3-vector): {fmt_us(binding['median'])}")
    print()
    for r in results:
        t = r["time"]
        acc = r["accuracy"]
        if r["kind"] == "pose":
            what = f"pose {r['layout']:>12} {r['set']:>7}"
            accs = (f"rot {acc.get('rot_median', float('nan')):.2e} rad  trans {acc.get('trans_median', float('nan')):.2e} m"
                    f"  failed {acc['failed']}/{r['calls']}")
        else:
            what = "conic 10k points     "
            accs = (f"centre {acc['centre_err']:.2e}  semi-axes {acc['semi_axes_err']:.2e}  "
                    f"angle {acc['angle_err']:.2e} rad")
        ratio = ""
        if not r["method"].startswith("ours"):
            o = ours_of(r, "warm" in r["method"])
            if o:
                r["ratio_to"] = o["method"]
                r["ratio"] = t["median"] / o["time"]["median"]
                ratio = f"  {r['ratio']:6.1f}× ours ({o['method']})"
        print(f"{what}  {r['method']:<38} {fmt_us(t['median'])} [{t['min'] * 1e6:.2f}–{t['max'] * 1e6:.2f}]  {accs}{ratio}")
    out = {"binding_per_call": binding, "repeats": a.repeats, "opencv": cv2.__version__, "results": results,
           "manifest": manifest}
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(out, indent=1))
    print(f"\nwrote {a.json}")


if __name__ == "__main__":
    main()

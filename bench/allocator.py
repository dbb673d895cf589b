#!/usr/bin/env python3
"""The binary's allocator (mimalloc, host/src/main.rs) against the system's (glibc `malloc`),
on `lighthouse calibrate --validate` of the paper scene, in one run.

    python3 bench/allocator.py [--rounds N] [--json OUT]

1. Builds the bench-profile `lighthouse` twice: with the system's allocator
   (`--features system-allocator`, the baseline) and as shipped (mimalloc), and copies each to
   bench/out/allocator/; simulates the paper scene into bench/out/paper/ if it is not there.
2. Runs, N rounds (default 20), each round in turn: the system allocator; mimalloc with
   transparent huge pages off (`MIMALLOC_ALLOW_THP=0`); mimalloc as shipped. Every run is under
   `/usr/bin/time` (wall, user + system CPU, system CPU, minor page faults, peak RSS).
3. Prints medians and, per configuration, the median over rounds of its time divided by the
   baseline's in the same round (rounds alternate so that a shared machine's slow spells fall
   on every configuration alike).

The outputs of the three binaries are compared file by file: an allocator must not change a
result.
"""

import argparse
import filecmp
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchenv import ROOT, lighthouse_exe  # noqa: E402

OUT = ROOT / "bench" / "out"


def build(features):
    cmd = ["cargo", "build", "-q", "--profile", "bench", "-p", "lighthouse", "--bin", "lighthouse"]
    if features:
        cmd += ["--features", features]
    subprocess.run(cmd, cwd=ROOT, check=True)
    return lighthouse_exe()


def run(exe, args, env_extra):
    time_bin = shutil.which("time") or "/usr/bin/time"
    if not Path(time_bin).exists():
        sys.exit("error: /usr/bin/time is missing (apt-get install time)")
    env = dict(os.environ, **env_extra)
    t0 = time.perf_counter()
    r = subprocess.run([time_bin, "-f", "@@ %U %S %R %M", str(exe), *map(str, args)], cwd=ROOT,
                       capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"error: {exe} exited {r.returncode}:\n{r.stderr[-2000:]}")
    m = re.search(r"^@@ (\S+) (\S+) (\d+) (\d+)$", r.stderr, re.M)
    if not m:
        sys.exit("error: no /usr/bin/time line in the output")
    user, system, faults, rss_kb = float(m[1]), float(m[2]), int(m[3]), int(m[4])
    return {"wall_s": wall, "cpu_s": user + system, "sys_s": system, "faults": faults,
            "rss_bytes": rss_kb * 1024}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()

    dest = OUT / "allocator"
    dest.mkdir(parents=True, exist_ok=True)
    system = dest / "lighthouse-system"
    shipped = dest / "lighthouse-mimalloc"
    shutil.copy2(build("system-allocator"), system)
    # Built last, so that target/ holds the shipped binary the other scripts use.
    shutil.copy2(build(None), shipped)

    paper = OUT / "paper"
    if not (paper / "truth.json").exists():
        subprocess.run([shipped, "simulate", "--scene", "paper", "--out", paper], cwd=ROOT,
                       check=True, capture_output=True)
    legs = sorted(p.stem.removeprefix("swivel-") for p in paper.glob("swivel-*.lhs"))
    swivel = [x for leg in legs for x in ("--swivel", f"{leg}={paper / f'swivel-{leg}.lhs'}")]

    configs = [
        ("system allocator (glibc malloc), the baseline", system, {}),
        ("mimalloc, transparent huge pages off (MIMALLOC_ALLOW_THP=0)", shipped,
         {"MIMALLOC_ALLOW_THP": "0"}),
        ("mimalloc as shipped", shipped, {}),
    ]
    args = lambda k: ["calibrate", "--frame", paper / "frame.toml", *swivel, "--validate",
                      "--out", dest / f"out-{k}"]
    results = [[] for _ in configs]
    for _ in range(a.rounds):
        for k, (_, exe, env) in enumerate(configs):
            results[k].append(run(exe, args(k), env))

    names = sorted(p.name for p in (dest / "out-0").iterdir())
    for k in range(1, len(configs)):
        match, mismatch, errors = filecmp.cmpfiles(dest / "out-0", dest / f"out-{k}", names,
                                                   shallow=False)
        if mismatch or errors:
            sys.exit(f"error: {configs[k][0]} wrote other files: {mismatch + errors}")

    med = lambda rs, key: statistics.median(r[key] for r in rs)
    ratio = lambda rs, key: statistics.median(r[key] / b[key] for r, b in zip(rs, results[0]))
    print(f"lighthouse calibrate --validate, paper scene ({len(legs)} legs), {a.rounds} rounds; "
          f"{os.cpu_count()} cores; outputs identical ({len(names)} files)")
    print(f"{'configuration':62s} {'wall s':>7s} {'CPU s':>7s} {'sys s':>7s} {'faults':>7s} "
          f"{'RSS MB':>7s} {'wall ÷ base':>11s} {'CPU ÷ base':>11s}")
    summary = []
    for (name, _, _), rs in zip(configs, results):
        row = {"configuration": name, **{k: med(rs, k) for k in rs[0]},
               "wall_ratio": ratio(rs, "wall_s"), "cpu_ratio": ratio(rs, "cpu_s")}
        summary.append(row)
        print(f"{name:62s} {row['wall_s']:7.3f} {row['cpu_s']:7.3f} {row['sys_s']:7.3f} "
              f"{row['faults']:7.0f} {row['rss_bytes'] / 2**20:7.0f} {row['wall_ratio']:11.3f} "
              f"{row['cpu_ratio']:11.3f}")
    if a.json:
        a.json.write_text(json.dumps({"rounds": a.rounds, "configurations": summary}, indent=2))


if __name__ == "__main__":
    main()

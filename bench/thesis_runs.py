#!/usr/bin/python3
"""Whole-run harness for the thesis scenarios (docs/performance.md): each scenarios/thesis/*.toml is
run R times through the CLI; the table gives the median of summary.json's wall_time_s (the
simulation alone, without loading and writing), the real-time factor (simulated s / wall s), steps
and RHS evaluations, and the accuracy: the largest payload position difference, over the rows,
against the same scenario rerun with its tolerances tightened 1000x, or for fixed-step rk4 its step
divided by 8 (same integrator; for sampled runs, whose inputs are held, the hold is unchanged).

    /usr/bin/python3 bench/thesis_runs.py build/cranelab [--repeats 5] [--only STEM ...]
"""
import argparse
import csv
import json
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(cli, toml_path, out):
    subprocess.run([cli, "simulate", str(toml_path), "-o", str(out), "--quiet"],
                   check=False, stderr=subprocess.DEVNULL)
    return json.loads((out / "summary.json").read_text())


def payload(out):
    with open(out / "timeseries.csv") as fh:
        r = csv.reader(fh)
        head = [h.split(" [")[0] for h in next(r)]
        ix, iy = head.index("payload_x"), head.index("payload_y")
        return [(float(row[ix]), float(row[iy])) for row in r]


def tightened(text):
    def scale(m):
        return f"{m.group(1)} = {float(m.group(2)) * 1e-3:g}"
    text = re.sub(r"^(rtol|atol)\s*=\s*([0-9.eE+-]+)", scale, text, flags=re.M)
    # A fixed-step rk4 run: the reference takes 8x smaller steps (4th order: ~4000x less error).
    text = re.sub(r"^fixed_step\s*=\s*([0-9.eE+-]+)", lambda m: f"fixed_step = {float(m.group(1)) / 8:g}",
                  text, flags=re.M)
    return re.sub(r"^(\[simulation\])", r"\1\nmax_steps = 100000000", text, count=1, flags=re.M) \
        if "max_steps" not in text else text


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cli")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", nargs="*")
    a = ap.parse_args()
    files = sorted((ROOT / "scenarios" / "thesis").glob("*.toml"))
    if a.only:
        files = [f for f in files if f.stem in a.only]
    tmp = Path(tempfile.mkdtemp(prefix="thesis_runs_"))
    print("| scenario | integrator | mode | duration [s] | wall [ms] (median of %d) | x real time | steps | RHS evaluations | max payload error vs 1000x tighter (rk4: h/8) [m] | status |" % a.repeats)
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---|")
    for f in files:
        walls = []
        for k in range(a.repeats):
            s = run(a.cli, f, tmp / f"{f.stem}_{k}")
            walls.append(s["wall_time_s"])
        tight = tmp / f"{f.stem}_tight.toml"
        tight.write_text(tightened(f.read_text()))
        ref = run(a.cli, tight, tmp / f"{f.stem}_tight")
        p, q = payload(tmp / f"{f.stem}_0"), payload(tmp / f"{f.stem}_tight")
        n = min(len(p), len(q))
        err = max(max(abs(p[i][0] - q[i][0]), abs(p[i][1] - q[i][1])) for i in range(n))
        wall = statistics.median(walls)
        mode = s.get("controller", {}).get("mode", "-")
        print(f"| {f.stem} | {s['integrator']} | {mode} | {s['final_time']:g} | {wall * 1e3:.1f} | "
              f"{s['final_time'] / wall:.0f} | {s['steps']} | {s['rhs_evaluations']} | {err:.1e} | "
              f"{s['status']}{'' if ref['status'] == s['status'] else ' (reference: ' + ref['status'] + ')'} |",
              flush=True)


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Whole-run harness for the thesis scenarios (docs/performance.md): each scenarios/thesis/*.toml is
run R times through the CLI; the table gives the median of summary.json's wall_time_s (the
simulation alone, without loading and writing), the real-time factor (simulated s / wall s), steps
and RHS evaluations, and the accuracy against the same scenario rerun with its tolerances tightened
1000x (300x, then 100x, if that run does not end as the scenario's does; the status column says
so), or for fixed-step rk4 its step divided by 8 (same integrator; for sampled runs, whose
inputs are held, the hold is unchanged): the largest payload position difference over the rows,
and the "figure error", the largest difference of any quantity the thesis figures plot (payload
position and velocity, their tracking errors, f, tau, theta) relative to that quantity's range over
the run. The scenarios' tolerances are chosen so that it stays below 2e-3, a pixel of a 500-pixel
panel.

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


# What the thesis figures plot: a column, or a column minus its desired value.
FIGURE_QUANTITIES = {
    "payload_x": ("payload_x", None), "payload_y": ("payload_y", None),
    "payload_vx": ("payload_vx", None), "payload_vy": ("payload_vy", None),
    "f": ("f", None), "tau": ("tau", None), "theta": ("theta", None),
    "error_x": ("payload_x", "rho_d_x"), "error_y": ("payload_y", "rho_d_y"),
    "error_vx": ("payload_vx", "rhodot_d_x"), "error_vy": ("payload_vy", "rhodot_d_y"),
}


def columns(out):
    with open(out / "timeseries.csv") as fh:
        r = csv.reader(fh)
        head = [h.split(" [")[0] for h in next(r)]
        rows = [[float(v) for v in row] for row in r]
    return {name: [row[i] for row in rows] for i, name in enumerate(head)}


def quantity(cols, value, desired):
    if desired is None:
        return cols[value]
    return [a - b for a, b in zip(cols[value], cols[desired])]


def figure_error(run_out, ref_out):
    """max over the plotted quantities of max |run - reference| / (range of the reference)."""
    a, b = columns(run_out), columns(ref_out)
    worst, which = 0.0, "-"
    for name, (value, desired) in FIGURE_QUANTITIES.items():
        if value not in b or (desired is not None and desired not in b):
            continue  # open-loop runs have no desired trajectory
        x, y = quantity(a, value, desired), quantity(b, value, desired)
        n = min(len(x), len(y))
        span = max(y[:n]) - min(y[:n]) if n else 0.0
        if span <= 0.0:
            continue
        e = max(abs(x[i] - y[i]) for i in range(n)) / span
        if e > worst:
            worst, which = e, name
    return worst, which


def tightened(text, factor=1e3):
    def scale(m):
        return f"{m.group(1)} = {float(m.group(2)) / factor:g}"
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
    print("| scenario | integrator | rtol | mode | duration [s] | wall [ms] (median of %d) | x real time | steps | RHS evaluations | max payload error vs 1000x tighter (rk4: h/8; see status) [m] | figure error (quantity) | status |" % a.repeats)
    print("|---|---|---:|---|---:|---:|---:|---:|---:|---:|---|---|")
    for f in files:
        walls = []
        for k in range(a.repeats):
            s = run(a.cli, f, tmp / f"{f.stem}_{k}")
            walls.append(s["wall_time_s"])
        # The reference: 1000x tighter; if that run ends otherwise than the scenario's (at rtol
        # 1e-11 the K_d / epsilon = 1e7 boundary layer on N = 2 can collapse its step in round-off),
        # 300x, then 100x tighter.
        tight = tmp / f"{f.stem}_tight.toml"
        for factor in (1e3, 3e2, 1e2):
            tight.write_text(tightened(f.read_text(), factor))
            ref = run(a.cli, tight, tmp / f"{f.stem}_tight")
            if ref["status"] == s["status"]:
                break
        note = "" if factor == 1e3 else f", reference {factor:g}x tighter"
        p, q = payload(tmp / f"{f.stem}_0"), payload(tmp / f"{f.stem}_tight")
        n = min(len(p), len(q))
        err = max(max(abs(p[i][0] - q[i][0]), abs(p[i][1] - q[i][1])) for i in range(n))
        fig, which = figure_error(tmp / f"{f.stem}_0", tmp / f"{f.stem}_tight")
        wall = statistics.median(walls)
        mode = s.get("controller", {}).get("mode", "-")
        rtol = f"{s['rtol']:g}" if s["integrator"] != "rk4" else "-"
        print(f"| {f.stem} | {s['integrator']} | {rtol} | {mode} | {s['final_time']:g} | {wall * 1e3:.1f} | "
              f"{s['final_time'] / wall:.0f} | {s['steps']} | {s['rhs_evaluations']} | {err:.1e} | "
              f"{fig:.1e} ({which}) | "
              f"{s['status']}{'' if ref['status'] == s['status'] else ' (reference: ' + ref['status'] + ')'}{note} |",
              flush=True)


if __name__ == "__main__":
    sys.exit(main())

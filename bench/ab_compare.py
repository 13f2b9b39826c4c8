#!/usr/bin/python3
"""Two builds of the CLI on the same scenarios, runs alternated (docs/performance.md, sections 0-0a).

On a VM whose speed drifts by 1.5x within minutes, two builds timed one after the other differ by
the drift; alternating their runs spreads the drift over both. For each scenario, each build runs
it R times (A, B, A, B, ...); the table gives the median of summary.json's wall_time_s (the
simulation alone, without loading and writing) with its quartiles, the real-time factor, and steps
and RHS evaluations, which must agree between builds that only change speed.

    /usr/bin/python3 bench/ab_compare.py OLD/cranelab NEW/cranelab SCENARIO.toml ... [--repeats 15]

The old build can come from `git worktree add /tmp/old REV` and a build there.
"""
import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def run_once(cli, scenario, out):
    # The CLI exits with 1 when a run stops early (a status other than finished) and still writes
    # its summary; only a missing summary is an error here.
    proc = subprocess.run([cli, "simulate", str(scenario), "-o", str(out), "--quiet"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    summary = Path(out) / "summary.json"
    if not summary.exists():
        sys.exit(f"ab_compare: {cli} simulate {scenario} wrote no summary (exit {proc.returncode}):"
                 f"\n{proc.stderr}")
    return json.loads(summary.read_text())


def quartiles(values):
    v = sorted(values)
    return v[len(v) // 4], statistics.median(v), v[(3 * len(v)) // 4]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("scenarios", nargs="+", type=Path)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats = {args.repeats}: need at least 1")

    print("| scenario | build | wall [ms], median (quartiles) | x real time | steps | RHS evaluations | status |")
    print("|---|---|---:|---:|---:|---:|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for scenario in args.scenarios:
            walls = {"old": [], "new": []}
            last = {}
            for i in range(args.repeats):
                for name, cli in (("old", args.old), ("new", args.new)):
                    s = run_once(cli, scenario, Path(tmp) / f"{name}{i}")
                    walls[name].append(s["wall_time_s"])
                    last[name] = s
            for name in ("old", "new"):
                lo, med, hi = quartiles(walls[name])
                s = last[name]
                print(f"| {scenario.stem} | {name} | {med * 1e3:.2f} ({lo * 1e3:.2f}-{hi * 1e3:.2f}) | "
                      f"{s['final_time'] / med:,.0f} | {s['steps']} | {s['rhs_evaluations']} | "
                      f"{s['status']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Plots of a sweep's results directory (cranelab sweep, cranelab.sweep in Python).

    /usr/bin/python3 scripts/plot_sweep.py DIR

Reads DIR/runs.csv and DIR/summary.json and writes into DIR/plots/:
  metric_<metric>.png     the metric against each factor, one colour per controller; runs that did
                          not finish are marked with crosses on the lower edge of each panel
  distributions.png       per metric, the distribution over the finished runs per controller (box
                          5-95 % whiskers, median line)
  paired_differences.png  per metric, the mean paired difference against the reference controller
                          with its bootstrap confidence interval
  status.png              run status counts per controller
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_runs(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def as_float(v):
    try:
        return float(v)
    except ValueError:
        return math.nan


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = argv[1]
    with open(os.path.join(d, "summary.json")) as f:
        summary = json.load(f)
    rows = read_runs(os.path.join(d, "runs.csv"))
    controllers = summary["controllers"]
    factors = [f["name"] for f in summary["factors"]]
    metrics = summary["metrics"]
    out = os.path.join(d, "plots")
    os.makedirs(out, exist_ok=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    written = []

    def save(fig, name):
        path = os.path.join(out, name)
        fig.savefig(path + ".tmp.png", dpi=110)
        os.replace(path + ".tmp.png", path)
        plt.close(fig)
        written.append(name)

    by_ctl = {c: [r for r in rows if r["controller"] == c] for c in controllers}
    for m in metrics:
        n = max(len(factors), 1)
        fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.2), squeeze=False)
        for j, fac in enumerate(factors):
            ax = axes[0][j]
            finite = [as_float(r[m]) for r in rows if r["status"] == "finished" and math.isfinite(as_float(r[m]))]
            floor = min(finite) if finite else 0.0
            for k, c in enumerate(controllers):
                ok = [r for r in by_ctl[c] if r["status"] == "finished"]
                bad = [r for r in by_ctl[c] if r["status"] != "finished"]
                ax.plot([as_float(r[fac]) for r in ok], [as_float(r[m]) for r in ok], ".", ms=3,
                        color=colours[k % len(colours)], label=c)
                if bad:
                    ax.plot([as_float(r[fac]) for r in bad], [floor] * len(bad), "x", ms=4,
                            color=colours[k % len(colours)], alpha=0.6)
            ax.set_xlabel(fac)
            if j == 0:
                ax.set_ylabel(m)
        axes[0][0].legend(fontsize=7, title="x: not finished", title_fontsize=7)
        fig.suptitle(f"{summary['sweep']}: {m}", fontsize=9)
        fig.tight_layout()
        save(fig, f"metric_{m}.png")

    stats = {(s["controller"], s["metric"]): s for s in summary["summary"]}
    cols = min(4, len(metrics))
    nrows = math.ceil(len(metrics) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.4 * cols, 2.8 * nrows), squeeze=False)
    for i, m in enumerate(metrics):
        ax = axes[i // cols][i % cols]
        boxes = []
        for c in controllers:
            s = stats[(c, m)]
            boxes.append({"label": c, "whislo": s["q05"], "q1": s["q25"], "med": s["median"],
                          "q3": s["q75"], "whishi": s["q95"], "fliers": []})
        boxes = [b for b in boxes if all(isinstance(b[k], (int, float)) and math.isfinite(b[k])
                                         for k in ("whislo", "q1", "med", "q3", "whishi"))]
        if boxes:
            ax.bxp(boxes, showfliers=False)
        ax.set_title(m, fontsize=8)
        ax.tick_params(labelsize=7)
    for i in range(len(metrics), nrows * cols):
        axes[i // cols][i % cols].axis("off")
    fig.suptitle(f"{summary['sweep']}: finished runs per controller (whiskers 5-95 %)", fontsize=9)
    fig.tight_layout()
    save(fig, "distributions.png")

    paired = summary.get("paired_differences", [])
    others = [c for c in controllers if c != summary["reference"]]
    if paired and others:
        fig, axes = plt.subplots(nrows, cols, figsize=(3.4 * cols, 2.6 * nrows), squeeze=False)
        for i, m in enumerate(metrics):
            ax = axes[i // cols][i % cols]
            for k, c in enumerate(others):
                p = next((p for p in paired if p["controller"] == c and p["metric"] == m), None)
                if p is None or not all(isinstance(p[x], (int, float)) and math.isfinite(p[x])
                                        for x in ("mean_difference", "ci_low", "ci_high")):
                    continue
                ax.errorbar([k], [p["mean_difference"]],
                            yerr=[[p["mean_difference"] - p["ci_low"]], [p["ci_high"] - p["mean_difference"]]],
                            fmt="o", color=colours[(k + 1) % len(colours)], capsize=3)
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_xticks(range(len(others)))
            ax.set_xticklabels(others, fontsize=7)
            ax.set_title(m, fontsize=8)
            ax.tick_params(labelsize=7)
        for i in range(len(metrics), nrows * cols):
            axes[i // cols][i % cols].axis("off")
        fig.suptitle(f"paired difference against {summary['reference']} "
                     f"({100 * summary['confidence']:.0f} % bootstrap interval)", fontsize=9)
        fig.tight_layout()
        save(fig, "paired_differences.png")

    counts = summary["status_counts"]
    statuses = sorted({s for c in counts.values() for s in c})
    fig, ax = plt.subplots(figsize=(1.8 + 1.2 * len(controllers), 3.0))
    bottom = [0] * len(controllers)
    for k, s in enumerate(statuses):
        v = [counts.get(c, {}).get(s, 0) for c in controllers]
        ax.bar(controllers, v, bottom=bottom, label=s, color=colours[k % len(colours)])
        bottom = [b + x for b, x in zip(bottom, v)]
    ax.set_ylabel("runs")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(fig, "status.png")
    print(f"plot_sweep: wrote {len(written)} plots into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

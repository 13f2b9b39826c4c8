#!/usr/bin/python3
"""Figures and an HTML index for cranelab runs.

    /usr/bin/python3 scripts/plot_results.py OUT_DIR           # figures + OUT_DIR/index.html
    /usr/bin/python3 scripts/plot_results.py --table OUT_DIR   # only print the summary table

Every directory under OUT_DIR that holds timeseries.csv and summary.json (as written by
`cranelab simulate ... -o DIR`) is a run. For each run the figures go next to its files
(DIR/fig_*.png): payload trajectory, states, payload position and velocity, inputs and hoist length,
cable tensions, energy balance. OUT_DIR/index.html lists every run with its status, final time and
figures, after a table of the summaries.
"""
from __future__ import annotations

import argparse
import csv
import html
import json
import math
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

plt.rcParams.update({
    "figure.dpi": 110, "font.size": 10, "axes.grid": True, "grid.alpha": 0.3,
    "axes.titlesize": 11, "figure.titlesize": 12, "legend.fontsize": 9,
})


class RunData:
    def __init__(self, directory: Path):
        self.dir = directory
        self.summary = json.loads((directory / "summary.json").read_text())
        with open(directory / "timeseries.csv", newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader)
            rows = [[float(x) for x in row] for row in reader]
        self.names, self.units = [], {}
        for h in header:
            name, _, unit = h.partition(" [")
            self.names.append(name)
            self.units[name] = unit.rstrip("]")
        data = np.array(rows, dtype=float).reshape(len(rows), len(header))
        self.col = {n: data[:, i] for i, n in enumerate(self.names)}
        self.modes = sum(1 for n in self.names if n.startswith("q_e"))
        self.name = self.summary.get("scenario") or directory.name

    def __getitem__(self, name):
        return self.col[name]

    def label(self, name, symbol=None):
        return f"{symbol or name} [{self.units.get(name, '')}]"

    @property
    def status(self):
        return self.summary.get("status", "?")

    @property
    def title_suffix(self):
        s = self.summary
        end = "" if self.status == "finished" else f", ended early: {self.status}"
        return f"{self.name} (N = {self.modes}{end})"

    def residual(self):
        e = self["energy"]
        return e - e[0] - self["work_in"] + self["dissipated"]


def find_runs(out_dir: Path):
    runs = []
    for summary in sorted(out_dir.rglob("summary.json")):
        d = summary.parent
        if (d / "timeseries.csv").is_file():
            runs.append(d)
    return runs


def mark_end(ax, run: RunData):
    """Mark an early end on a time axis."""
    if run.status != "finished":
        ax.axvline(run.summary["final_time"], color="tab:red", ls=":", lw=1)


def fig_trajectory(run: RunData, path: Path):
    x, y = run["payload_x"], run["payload_y"]
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    sc = ax.scatter(x, y, c=run["t"], s=2, cmap="viridis")
    ax.plot(x[0], y[0], "o", color="tab:green", ms=7, label="start")
    ax.plot(x[-1], y[-1], "s", color="tab:red", ms=7, label="end")
    ax.plot(run["x_a"], np.zeros_like(x), color="0.4", lw=3, alpha=0.6, label="trolley path (y = 0)")
    ax.invert_yaxis()  # a2 points down: depth below the trolley rail grows downwards
    ax.set_xlabel(run.label("payload_x", "payload x"))
    ax.set_ylabel(run.label("payload_y", "payload y (down)"))
    ax.set_title(f"Payload trajectory: {run.title_suffix}")
    # Equal scales, so the geometry (cable angle, lift against traverse) is not distorted; the
    # view spans the trolley rail (y = 0) and the payload's path.
    xs = np.concatenate([x, run["x_a"]])
    span = max(np.ptp(xs), y.max(), 1e-3)
    ax.set_xlim(xs.min() - 0.1 * span, xs.max() + 0.1 * span)
    ax.set_ylim(y.max() + 0.1 * span, -0.1 * span)
    ax.set_aspect("equal", adjustable="datalim")
    fig.colorbar(sc, ax=ax, label=run.label("t", "time t"))
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def fig_states(run: RunData, path: Path):
    t = run["t"]
    panels = [("x_a", "trolley x_a"), ("phi", "winch angle phi"), ("theta", "sway theta")]
    n = len(panels) + (1 if run.modes else 0)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.0 * n + 0.6), sharex=True)
    for ax, (c, lbl) in zip(axes, panels):
        ax.plot(t, run[c], lw=1)
        ax.set_ylabel(run.label(c, lbl))
        mark_end(ax, run)
    if run.modes:
        ax = axes[-1]
        for k in range(1, run.modes + 1):
            ax.plot(t, run[f"q_e{k}"], lw=1, label=f"q_e{k}")
        ax.set_ylabel(run.label("q_e1", "axial q_e"))
        ax.legend(loc="best", ncol=min(run.modes, 4))
        mark_end(ax, run)
    axes[-1].set_xlabel(run.label("t", "time t"))
    fig.suptitle(f"Generalised coordinates: {run.title_suffix}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def fig_payload(run: RunData, path: Path):
    t = run["t"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True)
    axes[0].plot(t, run["payload_x"], lw=1, label="x (horizontal)")
    axes[0].plot(t, run["payload_y"], lw=1, label="y (down)")
    axes[0].set_ylabel(run.label("payload_x", "payload position"))
    axes[1].plot(t, run["payload_vx"], lw=1, label="v_x")
    axes[1].plot(t, run["payload_vy"], lw=1, label="v_y (down)")
    axes[1].set_ylabel(run.label("payload_vx", "payload velocity"))
    axes[1].set_xlabel(run.label("t", "time t"))
    for ax in axes:
        ax.legend(loc="best")
        mark_end(ax, run)
    fig.suptitle(f"Payload position and velocity: {run.title_suffix}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def fig_inputs(run: RunData, path: Path):
    t = run["t"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.6), sharex=True)
    axes[0].plot(t, run["f"], lw=1.2, color="tab:blue")
    axes[0].set_ylabel(run.label("f", "trolley force f"))
    axes[1].plot(t, run["tau"], lw=1.2, color="tab:orange")
    axes[1].set_ylabel(run.label("tau", "winch torque tau"))
    axes[2].plot(t, run["hoist_length"], lw=1.2, color="tab:green")
    axes[2].set_ylabel(run.label("hoist_length", "hoist length l"))
    axes[2].set_xlabel(run.label("t", "time t"))
    for ax in axes:
        ax.ticklabel_format(axis="y", useOffset=False)
        mark_end(ax, run)
    fig.suptitle(f"Inputs and hoist length: {run.title_suffix}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def fig_tensions(run: RunData, path: Path):
    t = run["t"]
    fig, ax = plt.subplots(figsize=(8, 3.8))
    ax.plot(t, run["tension_winch"], lw=1, label="at the winch (x_hat = 0)")
    ax.plot(t, run["tension_payload"], lw=1, label="at the payload (x_hat = l)", alpha=0.8)
    m2g = None
    plant = run.summary.get("plant", {})
    if "payload_mass" in plant and "gravity" in plant:
        m2g = plant["payload_mass"] * plant["gravity"]
        ax.axhline(m2g, color="0.3", ls="--", lw=0.8, label=f"payload weight m2 g = {m2g:.5g} N")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel(run.label("t", "time t"))
    ax.set_ylabel(run.label("tension_winch", "cable tension"))
    ax.legend(loc="best")
    mark_end(ax, run)
    ax.set_title(f"Cable tension: {run.title_suffix}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def fig_energy(run: RunData, path: Path):
    t = run["t"]
    e = run["energy"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True)
    axes[0].plot(t, e - e[0], lw=1.2, label="E(t) - E(0)")
    axes[0].plot(t, run["work_in"], lw=1, ls="--", label="W_in (inputs)")
    axes[0].plot(t, run["dissipated"], lw=1, ls="-.", label="W_diss (damping)")
    axes[0].plot(t, run["kinetic_energy"], lw=0.8, alpha=0.7, label="kinetic energy")
    axes[0].set_ylabel(run.label("energy", "energy"))
    axes[0].legend(loc="best", ncol=2)
    res = run.residual()
    axes[1].plot(t, res, lw=1, color="tab:red")
    axes[1].set_ylabel("E - E(0) - W_in + W_diss [J]")
    axes[1].set_xlabel(run.label("t", "time t"))
    axes[1].set_title(f"energy balance residual (max |.| = {np.max(np.abs(res)):.3g} J)")
    for ax in axes:
        mark_end(ax, run)
    fig.suptitle(f"Energy balance: {run.title_suffix}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


FIGURES = [
    ("fig_trajectory.png", "payload trajectory", fig_trajectory),
    ("fig_states.png", "states vs time", fig_states),
    ("fig_payload.png", "payload position and velocity", fig_payload),
    ("fig_inputs.png", "inputs and hoist length", fig_inputs),
    ("fig_tensions.png", "cable tensions", fig_tensions),
    ("fig_energy.png", "energy balance", fig_energy),
]


def summary_row(run: RunData):
    s = run.summary
    res = s.get("energy_balance", {}).get("residual", float("nan"))
    return {
        "scenario": run.name,
        "status": s.get("status", "?"),
        "final_time": float(s.get("final_time", float("nan"))),
        "steps": s.get("steps", ""),
        "rhs": s.get("rhs_evaluations", ""),
        "wall_time": float(s.get("wall_time_s", float("nan"))),
        "residual": float(res) if not isinstance(res, str) else float("nan"),
        "max_residual": float(np.max(np.abs(run.residual()))) if len(run["t"]) else float("nan"),
    }


def print_table(runs, stream=sys.stdout):
    rows = [summary_row(r) for r in runs]
    cols = [("scenario", "scenario", "{}"), ("status", "status", "{}"),
            ("final_time", "final time [s]", "{:.6g}"), ("steps", "steps", "{}"),
            ("rhs", "rhs evals", "{}"), ("wall_time", "wall time [s]", "{:.3g}"),
            ("residual", "energy residual [J]", "{:.3g}")]
    cells = [[h for _, h, _ in cols]] + [[f.format(r[k]) for k, _, f in cols] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(cols))]
    for j, line in enumerate(cells):
        print("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in
                        enumerate(zip(line, widths))), file=stream)
        if j == 0:
            print("  ".join("-" * w for w in widths), file=stream)


def write_index(out_dir: Path, runs, figures):
    esc = html.escape
    parts = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">",
             "<title>cranelab demo results</title>",
             "<style>body{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 8px}"
             "td.n{text-align:right;font-variant-numeric:tabular-nums}"
             ".early{color:#b00}img{max-width:100%;border:1px solid #ddd;margin:4px 0}"
             ".figs{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:8px}"
             "</style></head><body>",
             "<h1>cranelab demo results</h1>",
             f"<p>{len(runs)} run(s) under <code>{esc(str(out_dir))}</code>. Energy residual: "
             "E(T) - E(0) - W_in + W_diss from summary.json; max |residual| over all rows from "
             "timeseries.csv.</p>",
             "<h2>Summary</h2>", "<table><tr><th>scenario</th><th>status</th><th>final time [s]</th>"
             "<th>steps</th><th>rhs evaluations</th><th>wall time [s]</th>"
             "<th>energy residual [J]</th><th>max |residual| [J]</th></tr>"]
    for run in runs:
        r = summary_row(run)
        cls = "" if r["status"] == "finished" else " class=\"early\""
        parts.append(
            f"<tr><td><a href=\"#{esc(run.name)}\">{esc(r['scenario'])}</a></td>"
            f"<td{cls}>{esc(r['status'])}</td><td class=n>{r['final_time']:.6g}</td>"
            f"<td class=n>{r['steps']}</td><td class=n>{r['rhs']}</td>"
            f"<td class=n>{r['wall_time']:.3g}</td><td class=n>{r['residual']:.3g}</td>"
            f"<td class=n>{r['max_residual']:.3g}</td></tr>")
    parts.append("</table>")
    for run in runs:
        s = run.summary
        rel = os.path.relpath(run.dir, out_dir)
        cls = "" if run.status == "finished" else " class=\"early\""
        parts.append(f"<h2 id=\"{esc(run.name)}\">{esc(run.name)}</h2>")
        if s.get("description"):
            parts.append(f"<p>{esc(s['description'])}</p>")
        parts.append(
            f"<p>Status: <b{cls}>{esc(run.status)}</b> &mdash; {esc(s.get('reason', ''))}<br>"
            f"Final time {float(s.get('final_time', float('nan'))):.6g} s, integrator "
            f"{esc(str(s.get('integrator', '')))} (rtol {s.get('rtol', '')}), "
            f"{s.get('steps', '')} steps, {s.get('samples', '')} samples, N = {run.modes}. "
            f"Files: <a href=\"{esc(rel)}/summary.json\">summary.json</a>, "
            f"<a href=\"{esc(rel)}/timeseries.csv\">timeseries.csv</a></p>")
        parts.append("<div class=figs>")
        for fname, caption in figures.get(run.dir, []):
            parts.append(f"<figure><img src=\"{esc(rel)}/{esc(fname)}\" alt=\"{esc(caption)} "
                         f"({esc(run.name)})\"><figcaption>{esc(caption)}</figcaption></figure>")
        parts.append("</div>")
    parts.append("</body></html>")
    (out_dir / "index.html").write_text("\n".join(parts) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--table", action="store_true", help="only print the summary table")
    a = ap.parse_args(argv)
    if not a.out_dir.is_dir():
        print(f"plot_results: {a.out_dir} is not a directory", file=sys.stderr)
        return 2
    dirs = find_runs(a.out_dir)
    runs, failed = [], 0
    for d in dirs:
        try:
            runs.append(RunData(d))
        except (OSError, ValueError, KeyError) as e:
            print(f"plot_results: skipping {d}: {e}", file=sys.stderr)
            failed += 1
    if a.table:
        print_table(runs)
        return 1 if failed else 0
    figures = {}
    for run in runs:
        figures[run.dir] = []
        for fname, caption, draw in FIGURES:
            try:
                draw(run, run.dir / fname)
                figures[run.dir].append((fname, caption))
            except Exception as e:  # one bad figure must not hide the others
                print(f"plot_results: {run.name}: {caption}: {type(e).__name__}: {e}",
                      file=sys.stderr)
                failed += 1
    write_index(a.out_dir, runs, figures)
    print(f"plot_results: {len(runs)} run(s), {sum(len(v) for v in figures.values())} figure(s), "
          f"{a.out_dir / 'index.html'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

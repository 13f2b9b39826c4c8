#!/usr/bin/python3
"""Figures and an HTML index for cranelab runs.

    /usr/bin/python3 scripts/plot_results.py OUT_DIR           # figures + OUT_DIR/index.html
    /usr/bin/python3 scripts/plot_results.py --table OUT_DIR   # only print the summary table

Every directory under OUT_DIR that holds timeseries.csv and summary.json (as written by
`cranelab simulate ... -o DIR`) is a run. For each run the figures go next to its files
(DIR/fig_*.png): payload trajectory, states, payload position and velocity, inputs and hoist length,
cable tensions, energy balance; closed-loop runs also get a tracking figure. If OUT_DIR/thesis/ holds
the runs of scenarios/thesis/*.toml, scripts/plot_thesis.py draws the thesis' figures from them
(OUT_DIR/thesis/figures/). OUT_DIR/index.html lists the thesis figures (number, caption, runs used,
in thesis order), a table of the summaries (with tracking metrics for closed-loop runs), and every
run with its status, final time and figures. --table prints the summary tables (one line per run,
then one per closed-loop run with its metrics), for a terminal of 120 columns.
"""
from __future__ import annotations

import argparse
import csv
import html
import json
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


def fig_tracking(run: RunData, path: Path):
    """Closed-loop runs: desired and actual payload position, and the error, on both axes."""
    if "rho_d_x" not in run.col:
        return False  # open loop: no reference
    t = run["t"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 5.8), sharex=True)
    for k, a in enumerate("xy"):
        des, act = run[f"rho_d_{a}"], run[f"payload_{a}"]
        axes[0, k].plot(t, des, color="k", ls="--", lw=1.1, label=f"desired rho_d,{a}")
        axes[0, k].plot(t, act, lw=1.1, label=f"payload {a}")
        axes[0, k].set_ylabel(run.label(f"payload_{a}", f"payload {a}{' (down)' if a == 'y' else ''}"))
        axes[0, k].set_title(f"{a}-axis")
        axes[1, k].plot(t, act - des, lw=1.1, color="tab:red")
        axes[1, k].axhline(0.0, color="0.3", lw=0.6)
        axes[1, k].set_ylabel(f"error {a} - rho_d,{a} [{run.units.get(f'payload_{a}', '')}]")
        axes[1, k].set_xlabel(run.label("t", "time t"))
        axes[0, k].legend(loc="best")
        for ax in axes[:, k]:
            mark_end(ax, run)
    law = run.summary.get("controller", {}).get("law", "?")
    fig.suptitle(f"Payload tracking ({law}): {run.title_suffix}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


FIGURES = [
    ("fig_trajectory.png", "payload trajectory", fig_trajectory),
    ("fig_tracking.png", "payload tracking (closed loop)", fig_tracking),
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


# Closed-loop metrics (summary.json "metrics"): key, table header (two lines), html header, format.
METRICS = [
    ("rms_position_error_x", ("rms e_x", "[m]"), "RMS position error x [m]", "{:.3g}"),
    ("rms_position_error_y", ("rms e_y", "[m]"), "RMS position error y [m]", "{:.3g}"),
    ("max_abs_theta", ("max|theta|", "[rad]"), "max |theta| [rad]", "{:.3g}"),
    ("residual_sway", ("res. sway", "[rad]"), "residual sway max |theta| after motion [rad]", "{:.3g}"),
    ("peak_abs_f", ("peak|f|", "[N]"), "peak |f| [N]", "{:.4g}"),
    ("peak_abs_tau", ("peak|tau|", "[N m]"), "peak |tau| [N m]", "{:.4g}"),
]
# Only in the html table (the terminal has no room).
METRICS_HTML = [
    ("max_position_error_x", "max |e_x| [m]", "{:.3g}"),
    ("max_position_error_y", "max |e_y| [m]", "{:.3g}"),
    ("rms_velocity_error_x", "RMS velocity error x [m/s]", "{:.3g}"),
    ("rms_velocity_error_y", "RMS velocity error y [m/s]", "{:.3g}"),
    ("passivity_margin", "passivity margin int y'w + V(0) (&ge; 0)", "{:.3g}"),
    ("dissipation_margin", "dissipation margin (&ge; 0)", "{:.3g}"),
]


def metric_text(run: RunData, key, fmt):
    v = run.summary.get("metrics", {}).get(key)
    if v is None:
        return "-"
    try:
        return fmt.format(float(v))
    except (TypeError, ValueError):
        return str(v)


def closed_loop(run: RunData):
    return "controller" in run.summary


def law_of(run: RunData):
    return str(run.summary.get("controller", {}).get("law", "?"))


def print_metrics_table(runs, stream=None):
    stream = stream or sys.stdout
    closed = [r for r in runs if closed_loop(r)]
    if not closed:
        return
    heads = [["scenario", "law"] + [h[0] for _, h, _, _ in METRICS] + ["status"],
             ["", ""] + [h[1] for _, h, _, _ in METRICS] + [""]]
    rows = [[r.name, law_of(r)] + [metric_text(r, k, f) for k, _, _, f in METRICS] + [r.status]
            for r in closed]
    # status last, left-aligned: a long early-end status only lengthens its own line
    cells = heads + rows
    widths = [max(len(c[i]) for c in cells) for i in range(len(cells[0]))]
    for j, line in enumerate(cells):
        print("  ".join(c.ljust(w) if i < 2 or i == len(line) - 1 else c.rjust(w)
                        for i, (c, w) in enumerate(zip(line, widths))).rstrip(), file=stream)
        if j == 1:
            print("  ".join("-" * w for w in widths), file=stream)


def print_table(runs, stream=None):
    stream = stream or sys.stdout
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
    if any(closed_loop(r) for r in runs):
        print("\nClosed-loop runs: tracking error e = payload - rho_d (RMS over the run), sway, "
              "peak inputs", file=stream)
        print_metrics_table(runs, stream)


def anchor(out_dir: Path, run_dir: Path):
    rel = os.path.relpath(run_dir, out_dir)
    return "run-" + "".join(c if c.isalnum() or c in "-_" else "-" for c in rel)


THESIS_SECTIONS = {
    ("3", "thesis"): "Section 3.4: &mu;-tip control (3.18) and PD control, flexible cable (N = 2)",
    ("4", "thesis"): "Section 4.5: adaptive sliding-mode control (4.21), (4.43), (4.46), rigid cable",
    ("4", "flexible"): "Beyond the thesis: the Section 4.5 laws on the flexible plant "
                       "(not in the thesis)",
    ("5", "thesis"): "Section 5.3: the laws (5.1) and (5.2) of the experiments, simulated on a model "
                     "of the Quanser rig (the thesis shows measurements)",
}


def thesis_section_html(out_dir: Path, entries, run_anchor):
    esc = html.escape
    parts = ["<h2 id=\"thesis\">Thesis figures</h2>"]
    if entries is None:
        parts.append(f"<p>No thesis runs under <code>{esc(str(out_dir / 'thesis'))}</code> (they are "
                     "made by scripts/run_demo.sh from scenarios/thesis/*.toml).</p>")
        return parts
    drawn = sum(1 for e in entries if e["file"])
    parts.append(f"<p>{drawn} of {len(entries)} figure(s) drawn by scripts/plot_thesis.py, in thesis "
                 "order, each with the thesis' caption and the runs it uses. List: "
                 "<a href=\"thesis/figures/figures.md\">figures.md</a>, "
                 "<a href=\"thesis/figures/figures.json\">figures.json</a>.</p>")
    section = None
    for e in entries:
        key = (e["figure"].split(".")[0], e["variant"])
        if key != section:
            if section is not None:
                parts.append("</div>")
            section = key
            parts.append(f"<h3>{THESIS_SECTIONS.get(key, esc(' '.join(key)))}</h3><div class=figs>")
        label = f"Fig. {e['figure']}" + (" (flexible plant, not in the thesis)"
                                         if e["variant"] == "flexible" else "")
        runs = ", ".join(
            (f"<a href=\"#{run_anchor[r['dir']]}\">{esc(r['stem'])}</a>" if r["dir"] in run_anchor
             else esc(r["stem"])) + ("" if r["status"] == "finished"
                                     else f" <span class=early>({esc(r['status'])})</span>")
            for r in e["runs"]) or "none"
        notes = "".join(f"<br><small>{esc(n)}</small>" for n in e["notes"])
        body = (f"<img src=\"{esc(e['file'])}\" alt=\"{esc(label)}\">" if e["file"] else
                f"<p class=early>not drawn: {esc(e['skipped'] or '')}</p>")
        parts.append(f"<figure id=\"fig-{esc(e['figure'].replace('.', '-'))}"
                     f"{'-' + e['variant'] if e['variant'] != 'thesis' else ''}\">{body}"
                     f"<figcaption><b>{esc(label)}</b>: {esc(e['caption'])}<br>runs: {runs}{notes}"
                     "</figcaption></figure>")
    if section is not None:
        parts.append("</div>")
    return parts


def sweeps_section_html(out_dir: Path):
    """The robustness sweeps under OUT_DIR/sweeps/ (cranelab sweep): status counts per controller,
    the median and 5-95 % range of each metric, and the sweep's plots (scripts/plot_sweep.py)."""
    esc = html.escape
    parts = []
    for summary_path in sorted((out_dir / "sweeps").glob("*/summary.json")):
        s = json.loads(summary_path.read_text())
        rel = os.path.relpath(summary_path.parent, out_dir)
        if not parts:
            parts.append("<h2 id=\"sweeps\">Robustness sweeps</h2>")
        parts.append(f"<h3>{esc(s['sweep'])}</h3>")
        if s.get("description"):
            parts.append(f"<p>{esc(s['description'])}</p>")
        factors = ", ".join(f["name"] for f in s["factors"])
        parts.append(f"<p>{s['samples']} sampled cranes ({esc(s['design'])}, seed {s['seed']}; factors: "
                     f"{esc(factors)}) x {len(s['controllers'])} controllers. Files: "
                     f"<a href=\"{esc(rel)}/runs.csv\">runs.csv</a>, "
                     f"<a href=\"{esc(rel)}/summary.csv\">summary.csv</a>, "
                     f"<a href=\"{esc(rel)}/paired.csv\">paired.csv</a>.</p>")
        parts.append("<table><tr><th>controller</th><th>status counts</th></tr>")
        for c in s["controllers"]:
            counts = ", ".join(f"{k} {v}" for k, v in sorted(s["status_counts"].get(c, {}).items()))
            parts.append(f"<tr><td>{esc(c)}</td><td>{esc(counts)}</td></tr>")
        parts.append("</table><table><tr><th>metric</th>"
                     + "".join(f"<th>{esc(c)}: median [5 %, 95 %]</th>" for c in s["controllers"]) + "</tr>")
        stats = {(m["controller"], m["metric"]): m for m in s["summary"]}
        for metric in s["metrics"]:
            cells = []
            for c in s["controllers"]:
                m = stats.get((c, metric), {})
                vals = [m.get(k) for k in ("median", "q05", "q95")]
                ok = all(isinstance(v, (int, float)) and np.isfinite(v) for v in vals)
                cells.append(f"<td class=n>{vals[0]:.4g} [{vals[1]:.4g}, {vals[2]:.4g}]</td>" if ok else "<td>-</td>")
            parts.append(f"<tr><td>{esc(metric)}</td>{''.join(cells)}</tr>")
        parts.append("</table><div class=figs>")
        for name in ("status.png", "distributions.png", "paired_differences.png"):
            if (summary_path.parent / "plots" / name).is_file():
                parts.append(f"<figure><img src=\"{esc(rel)}/plots/{name}\" alt=\"{esc(name)}\"></figure>")
        parts.append("</div>")
    return parts


def write_index(out_dir: Path, runs, figures, thesis_entries=None):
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
             f"<p>{len(runs)} run(s) under <code>{esc(str(out_dir))}</code>. "
             "<a href=\"#thesis\">Thesis figures</a>, <a href=\"#summary\">summary</a>, "
             "<a href=\"#sweeps\">robustness sweeps</a>, "
             "then every run. Energy residual: "
             "E(T) - E(0) - W_in + W_diss from summary.json; max |residual| over all rows from "
             "timeseries.csv.</p>",
             "<h2 id=\"summary\">Summary</h2>", "<table><tr><th>scenario</th><th>status</th><th>final time [s]</th>"
             "<th>steps</th><th>rhs evaluations</th><th>wall time [s]</th>"
             "<th>energy residual [J]</th><th>max |residual| [J]</th></tr>"]
    run_anchor = {os.path.relpath(run.dir, out_dir): anchor(out_dir, run.dir) for run in runs}
    thesis = thesis_section_html(out_dir, thesis_entries, run_anchor)
    parts[parts.index("<h2 id=\"summary\">Summary</h2>"):0] = thesis
    for run in runs:
        r = summary_row(run)
        cls = "" if r["status"] == "finished" else " class=\"early\""
        parts.append(
            f"<tr><td><a href=\"#{anchor(out_dir, run.dir)}\">{esc(r['scenario'])}</a></td>"
            f"<td{cls}>{esc(r['status'])}</td><td class=n>{r['final_time']:.6g}</td>"
            f"<td class=n>{r['steps']}</td><td class=n>{r['rhs']}</td>"
            f"<td class=n>{r['wall_time']:.3g}</td><td class=n>{r['residual']:.3g}</td>"
            f"<td class=n>{r['max_residual']:.3g}</td></tr>")
    parts.append("</table>")
    closed = [run for run in runs if closed_loop(run)]
    if closed:
        parts.append("<h3>Closed-loop runs</h3><p>Tracking error e = payload - rho_d (RMS: "
                     "time-weighted over the run); margins of the law's passivity theorem where it "
                     "has one.</p><table><tr><th>scenario</th><th>law</th><th>status</th>"
                     + "".join(f"<th>{esc(h)}</th>" for _, _, h, _ in METRICS)
                     + "".join(f"<th>{h}</th>" for _, h, _ in METRICS_HTML) + "</tr>")
        for run in closed:
            cls = "" if run.status == "finished" else " class=\"early\""
            parts.append(
                f"<tr><td><a href=\"#{anchor(out_dir, run.dir)}\">{esc(run.name)}</a></td>"
                f"<td>{esc(law_of(run))}</td><td{cls}>{esc(run.status)}</td>"
                + "".join(f"<td class=n>{metric_text(run, k, f)}</td>" for k, _, _, f in METRICS)
                + "".join(f"<td class=n>{metric_text(run, k, f)}</td>" for k, _, f in METRICS_HTML)
                + "</tr>")
        parts.append("</table>")
    parts += sweeps_section_html(out_dir)
    for run in runs:
        s = run.summary
        rel = os.path.relpath(run.dir, out_dir)
        cls = "" if run.status == "finished" else " class=\"early\""
        title = run.name if rel == run.name else f"{run.name} ({rel})"
        parts.append(f"<h2 id=\"{anchor(out_dir, run.dir)}\">{esc(title)}</h2>")
        if s.get("description"):
            parts.append(f"<p>{esc(s['description'])}</p>")
        parts.append(
            f"<p>Status: <b{cls}>{esc(run.status)}</b> &mdash; {esc(s.get('reason', ''))}<br>"
            f"Final time {float(s.get('final_time', float('nan'))):.6g} s, integrator "
            f"{esc(str(s.get('integrator', '')))} (rtol {s.get('rtol', '')}), "
            f"{s.get('steps', '')} steps, {s.get('samples', '')} samples, N = {run.modes}. "
            f"Files: <a href=\"{esc(rel)}/summary.json\">summary.json</a>, "
            f"<a href=\"{esc(rel)}/timeseries.csv\">timeseries.csv</a></p>")
        if closed_loop(run):
            c = s["controller"]
            parts.append(f"<p>Controller: <b>{esc(law_of(run))}</b>, {esc(str(c.get('mode', '')))}, "
                         f"sensing {esc(str(c.get('sensing', '')))}, stretch "
                         f"{esc(str(c.get('stretch', '')))}.</p>")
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
    ap.add_argument("--table", action="store_true", help="only print the summary tables")
    ap.add_argument("--no-thesis", action="store_true",
                    help="do not draw the thesis figures (OUT_DIR/thesis/figures)")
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
                if draw(run, run.dir / fname) is False:
                    (run.dir / fname).unlink(missing_ok=True)  # not applicable to this run
                    continue
                figures[run.dir].append((fname, caption))
            except Exception as e:  # one bad figure must not hide the others
                print(f"plot_results: {run.name}: {caption}: {type(e).__name__}: {e}",
                      file=sys.stderr)
                failed += 1
    thesis_entries = None
    if (a.out_dir / "thesis").is_dir() and not a.no_thesis:
        try:
            import plot_thesis  # same directory as this script
            thesis_entries = plot_thesis.make_figures(a.out_dir)
        except Exception as e:  # the per-run figures and the index still come out
            print(f"plot_results: thesis figures: {type(e).__name__}: {e}", file=sys.stderr)
            failed += 1
    write_index(a.out_dir, runs, figures, thesis_entries)
    thesis_text = ("" if thesis_entries is None else
                   f", {sum(1 for e in thesis_entries if e['file'])} of {len(thesis_entries)} thesis "
                   "figure(s)")
    print(f"plot_results: {len(runs)} run(s), {sum(len(v) for v in figures.values())} figure(s)"
          f"{thesis_text}, {a.out_dir / 'index.html'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

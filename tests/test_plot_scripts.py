#!/usr/bin/python3
"""Self-test of scripts/run_demo.sh, plot_results.py and plot_thesis.py on synthetic runs.

    /usr/bin/python3 tests/test_plot_scripts.py        (exit 0 = pass; no pytest needed)

Runs scripts/run_demo.sh with a fake `cranelab` (this file with --fake-cli) over the repository's
scenarios/*.toml and scenarios/thesis/*.toml; the fake CLI copies a prepared synthetic run for the
thesis stems, writes a generic one for other stems and fails with exit 2 ("bad input") for
pd3_3_6. The synthetic runs are fake run directories with the documented columns of
timeseries.csv and keys of summary.json: one open-loop run, and the thesis runs under thesis/<stem>/
with each law's controller columns. One thesis run (pd3_3_6) is left out and one (quanser_5_1)
lacks the qtilde_* diagnostics, so the scripts must skip Fig. 3.6 with a note and fall back to the
rigid map for the desired actuated coordinates. Checks: every other thesis figure is a PNG,
figures.json/.md map each figure to its caption and runs, index.html has the "Thesis figures"
section in thesis order and the per-run sections, and the --table output has the metrics and fits
120 columns. Also checks the rigid-map fallback numerically (an independent computation).
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
import plot_results  # noqa: E402
import plot_thesis  # noqa: E402

L, R = 5.0, 0.1  # nominal length, winch radius of the fake plant [m]
TERMINAL_COLUMNS = 120  # `make demo` prints the table in a terminal of this width


def quintic(t, t0, t1, a, b):
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def plant():
    return {"trolley_mass": 5.0, "payload_mass": 500.0, "winch_mass": 20.0, "winch_radius": R,
            "cable_youngs_modulus": 2e10, "cable_density": 1000.0, "cable_radius": 0.002,
            "nominal_length": L, "gravity": 9.81, "sway_damping": 1e-12, "modes": 0}


def write_run(directory: Path, name, law=None, modes=0, extra=(), drop=(), status="finished"):
    """A run with the documented columns; extra = [(name, unit, values)] controller columns."""
    t = np.linspace(0.0, 10.0, 201)
    rdx, rdy = quintic(t, 1.0, 5.0, 0.0, 4.0), quintic(t, 1.0, 5.0, 5.0, 1.0)
    vdx, vdy = np.gradient(rdx, t), np.gradient(rdy, t)
    ex, ey = 0.01 * np.sin(t), 0.005 * np.cos(t)
    theta = 0.02 * np.sin(2 * t)
    l = rdy - ey  # hoist length so that payload_y = l cos(theta) ~ rdy
    phi = (L - l) / R
    cols = [("t", "s", t), ("x_a", "m", rdx + ex), ("phi", "rad", phi), ("theta", "rad", theta)]
    cols += [(f"q_e{k}", "m", 1e-4 * np.sin(t * k)) for k in range(1, modes + 1)]
    cols += [("xdot_a", "m/s", np.gradient(rdx + ex, t)), ("phidot", "rad/s", np.gradient(phi, t)),
             ("thetadot", "rad/s", np.gradient(theta, t))]
    cols += [(f"qdot_e{k}", "m/s", 1e-4 * k * np.cos(t * k)) for k in range(1, modes + 1)]
    cols += [("payload_x", "m", rdx + ex), ("payload_y", "m", rdy + ey),
             ("payload_vx", "m/s", vdx + 0.01 * np.cos(t)), ("payload_vy", "m/s", vdy - 0.005 * np.sin(t)),
             ("f", "N", 100 * np.sin(t)), ("tau", "N m", 490 + 10 * np.cos(t)),
             ("hoist_length", "m", l), ("tension_winch", "N", 4905 + 0 * t),
             ("tension_payload", "N", 4905 + 0 * t), ("kinetic_energy", "J", 0 * t + 1),
             ("potential_energy", "J", 0 * t), ("energy", "J", 0 * t + 1), ("work_in", "J", 0 * t),
             ("dissipated", "J", 0 * t)]
    if law:
        cols += [("rho_d_x", "m", rdx), ("rho_d_y", "m", rdy), ("rhodot_d_x", "m/s", vdx),
                 ("rhodot_d_y", "m/s", vdy)]
        cols += [(n, u, v(t) if callable(v) else v) for n, u, v in extra]
        cols += [(n, "", 0 * t) for n in ("passive_output_1", "passive_output_2", "passive_input_1",
                                          "passive_input_2", "supply", "storage")]
        cols += [("effort_f", "N^2 s", t), ("effort_tau", "N^2 m^2 s", t)]
    cols = [c for c in cols if c[0] not in drop]
    directory.mkdir(parents=True, exist_ok=True)
    header = ",".join(f"{n} [{u}]" for n, u, _ in cols)
    data = np.column_stack([np.broadcast_to(v, t.shape) for _, _, v in cols])
    np.savetxt(directory / "timeseries.csv", data, delimiter=",", header=header, comments="",
               fmt="%.10g")
    summary = {"status": status, "reason": "" if status == "finished" else "sway left (-pi/2, pi/2)",
               "final_time": float(t[-1]), "scenario": name, "plant": dict(plant(), modes=modes),
               "steps": 100, "rhs_evaluations": 600, "wall_time_s": 0.01, "integrator": "dopri5",
               "rtol": 1e-8, "samples": len(t), "energy_balance": {"residual": 1e-9}}
    if law:
        summary["controller"] = {"law": law, "mode": "continuous", "sensing": "ideal",
                                 "stretch": "none", "design": plant()}
        summary["metrics"] = {"rms_position_error_x": 0.00707, "rms_position_error_y": 0.0035,
                              "max_position_error_x": 0.01, "max_position_error_y": 0.005,
                              "max_abs_theta": 0.02, "residual_sway": 0.0199,
                              "residual_sway_after": 5.0, "peak_abs_f": 100.0,
                              "peak_abs_tau": 500.0, "effort_f": 1.0, "effort_tau": 2.0}
    (directory / "summary.json").write_text(json.dumps(summary))
    return t


def sliding_columns(rho=False, boundary=False, states=True):
    keys = ["m11", "m12", "m21", "m22", "b11", "b12", "b21", "b22", "c1", "c2", "g1", "g2"]
    pre = "a_hat_rho_" if rho else "a_hat_"
    out = [(pre + k, "kg", (lambda t, i=i: 1.0 + 0.01 * i * t)) for i, k in enumerate(keys)] if states else []
    s = "s_rho_" if rho else "s_"
    out += [(f"{s}1", "m/s", lambda t: 0.02 * np.sin(t)), (f"{s}2", "m/s" if rho else "rad/s",
                                                         lambda t: 0.1 * np.cos(t))]
    if boundary:
        out += [("sat_1", "1", lambda t: np.clip(2 * np.sin(t), -1, 1)),
                ("sat_2", "1", lambda t: np.clip(10 * np.cos(t), -1, 1))]
    out += [("qtilde_x_a", "m", lambda t: 0.01 * np.sin(t)), ("qtilde_phi", "rad", lambda t: 0.05 * np.cos(t)),
            ("qtilde_dot_x_a", "m/s", lambda t: 0.01 * np.cos(t)),
            ("qtilde_dot_phi", "rad/s", lambda t: -0.05 * np.sin(t)),
            ("u_hat_f", "N", lambda t: 10 + 0 * t), ("u_hat_tau", "N m", lambda t: 490 + 0 * t),
            ("u_delta_f", "N", lambda t: 0 * t), ("u_delta_tau", "N m", lambda t: 0 * t),
            ("u_bar_f", "N", lambda t: 100 * np.sin(t) - 10), ("u_bar_tau", "N m", lambda t: 10 * np.cos(t))]
    return out


def make_fixture(out: Path):
    write_run(out / "free_swing", "free_swing")
    th = out / "thesis"
    mu = [("rho_tilde_mu_x", "m", lambda t: 0.005 * np.sin(t)), ("rho_tilde_mu_y", "m", lambda t: 0 * t)]
    mu += [(n, u, lambda t: 0 * t) for n, u in (("s_mu_x", "m/s"), ("s_mu_y", "m/s"))]
    mu += mu[:2]  # states and diagnostics share the names
    mu += [("rho_tilde_mu_dot_x", "m/s", lambda t: 0.005 * np.cos(t)),
           ("rho_tilde_mu_dot_y", "m/s", lambda t: 0 * t)]
    write_run(th / "mu_tip_3_4", "mu_tip_3_4", "mu_tip", modes=2, extra=mu)
    for k in (1, 2):  # pd3 left out on purpose
        write_run(th / f"pd{k}_3_6", f"pd{k}_3_6", f"pd{k}", modes=2,
                  extra=[("rho_tilde_x", "m", lambda t: 0 * t)])
    for suffix, modes in (("4_5", 0), ("flexible", 2)):
        write_run(th / f"asmc_qa_{suffix}", f"asmc_qa_{suffix}", "asmc_qa", modes, sliding_columns())
        write_run(th / f"asmc_rho_a_{suffix}", f"asmc_rho_a_{suffix}", "asmc_rho_a", modes,
                  sliding_columns(rho=True))
        write_run(th / f"asmc_boundary_{suffix}", f"asmc_boundary_{suffix}", "asmc_boundary", modes,
                  sliding_columns(boundary=True), status="sway_out_of_range" if modes else "finished")
    # (5.1) without the qtilde diagnostics: the scripts must use the rigid map
    write_run(th / "quanser_5_1", "quanser_5_1", "asmc_5_1", 0, sliding_columns(states=False),
              drop=("qtilde_x_a", "qtilde_phi", "qtilde_dot_x_a", "qtilde_dot_phi"))
    # (5.2) without u_hat: G_hat from the estimates' gravity entries
    write_run(th / "quanser_5_2", "quanser_5_2", "asmc_5_2", 0, sliding_columns(),
              drop=("u_hat_f", "u_hat_tau", "u_bar_f", "u_bar_tau"))


def fake_cli(argv):
    """`cranelab simulate SCENARIO -o DIR --quiet`, from the fixture in $CRANELAB_FAKE_FIXTURE."""
    import os
    import shutil
    if len(argv) < 4 or argv[0] != "simulate" or argv[2] != "-o":
        print(f"fake cranelab: unexpected arguments {argv}", file=sys.stderr)
        return 2
    stem, out = Path(argv[1]).stem, Path(argv[3])
    thesis = Path(argv[1]).parent.name == "thesis"
    if stem == "pd3_3_6":
        print("fake cranelab: [controller] law = \"pd3\": bad input on purpose", file=sys.stderr)
        return 2
    src = Path(os.environ["CRANELAB_FAKE_FIXTURE"]) / ("thesis" if thesis else "") / stem
    if src.is_dir():
        shutil.copytree(src, out, dirs_exist_ok=True)
    elif thesis:  # a thesis scenario the fixture does not know: a generic closed-loop run
        write_run(out, stem, "asmc_qa", 0, sliding_columns())
    else:
        write_run(out, stem)
    return 0


def check(cond, msg):
    if not cond:
        raise AssertionError(msg)


def main():
    with tempfile.TemporaryDirectory(prefix="cranelab_plot_test_") as tmp:
        out = Path(tmp)
        make_fixture(out)

        # The rigid-map fallback, against an independent computation from the fixture's own l.
        run = plot_results.RunData(out / "thesis" / "quanser_5_1")
        notes = []
        _, d = plot_thesis.desired_qa(plot_thesis.Use("quanser_5_1", run), False, notes)
        check(np.allclose(d[1], (L - run["rho_d_y"]) / R) and np.allclose(d[0], run["rho_d_x"]),
              "rigid map x_a,d = rho_d,x, phi_d = (L - rho_d,y)/r")
        check(any("rigid map" in n for n in notes), "the figure must say it used the rigid map")
        run2 = plot_results.RunData(out / "thesis" / "asmc_qa_4_5")
        notes = []
        _, d = plot_thesis.desired_qa(plot_thesis.Use("asmc_qa_4_5", run2), True, notes)
        check(np.allclose(d[1], run2["phidot"] - run2["qtilde_dot_phi"]), "q_a,d = q_a - qtilde_a")

        # the demo pipeline, with a fake CLI serving the fixture
        fixture, out = out, Path(tmp) / "demo"
        cli = Path(tmp) / "cranelab"
        cli.write_text(f"#!/bin/sh\nexec {sys.executable} {Path(__file__).resolve()} --fake-cli \"$@\"\n")
        cli.chmod(0o755)
        env = dict(os.environ, CRANELAB_FAKE_FIXTURE=str(fixture), PYTHON=sys.executable)
        # The fixture's runs the repository has no scenario for (yet): in place before the demo,
        # which leaves other directories alone, so all of them are plotted.
        for d in [fixture / "free_swing", *(fixture / "thesis").iterdir()]:
            rel = d.relative_to(fixture)
            if not (ROOT / "scenarios" / rel.parent / f"{rel.name}.toml").is_file():
                shutil.copytree(d, out / rel)
        p = subprocess.run(["bash", str(ROOT / "scripts" / "run_demo.sh"), str(cli), str(out)],
                           capture_output=True, text=True, env=env)
        log = p.stdout + p.stderr
        pd3 = (ROOT / "scenarios" / "thesis" / "pd3_3_6.toml").is_file()
        check(p.returncode == (1 if pd3 else 0), f"run_demo exit {p.returncode}: {log}")
        if pd3:
            check("ERROR: thesis/pd3_3_6: bad input (exit 2)" in p.stderr, f"error reported: {log}")
        check("Fig. 3.6 skipped" in p.stderr and "pd3_3_6" in p.stderr,
              f"the missing run must be reported: {log}")
        check("Summary (" in p.stdout and "Closed-loop runs" in p.stdout, f"table printed: {log}")
        for toml in (ROOT / "scenarios").glob("*.toml"):
            check((out / toml.stem / "summary.json").is_file(), f"{toml.stem} ran into OUT/<stem>")
        for toml in (ROOT / "scenarios" / "thesis").glob("*.toml"):
            check(toml.stem == "pd3_3_6" or (out / "thesis" / toml.stem / "summary.json").is_file(),
                  f"{toml.stem} ran into OUT/thesis/<stem>")

        figdir = out / "thesis" / "figures"
        entries = json.loads((figdir / "figures.json").read_text())
        numbers = [e["figure"] for e in entries if e["variant"] == "thesis"]
        expected = ["3.2", "3.3", "3.4", "3.5", "3.6"] + [f"4.{k}" for k in range(4, 22)] + \
                   [f"5.{k}" for k in range(4, 10)]
        check(numbers == expected, f"thesis figures in thesis order: {numbers}")
        flex = [e["figure"] for e in entries if e["variant"] == "flexible"]
        check(flex == [f"4.{k}" for k in range(4, 22)], f"flexible variants: {flex}")
        for e in entries:
            check(e["caption"] and e["caption"].endswith("."), f"caption of {e['figure']}")
            if e["figure"] == "3.6":
                check(e["file"] is None and "pd3_3_6" in e["skipped"], "Fig. 3.6 skipped")
                continue
            check(e["file"] is not None, f"Fig. {e['figure']} {e['variant']}: {e['skipped']}")
            png = out / e["file"]
            check(png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{png} is a PNG")
            check(e["runs"] and all(r["status"] for r in e["runs"]), f"runs of {e['figure']}")
        by = {(e["figure"], e["variant"]): e for e in entries}
        check([r["stem"] for r in by[("4.16", "thesis")]["runs"]]
              == ["asmc_qa_4_5", "asmc_rho_a_4_5", "asmc_boundary_4_5"], "4.16 compares three laws")
        check(by[("4.4", "flexible")]["file"].endswith("fig_4_4_flexible.png"), "flexible file name")
        check("not in the thesis" in by[("4.4", "flexible")]["title"], "flexible label")
        check(any("rigid map" in n for n in by[("5.6", "thesis")]["notes"]) is False,
              "position errors need no desired q_a")
        check(any("a_hat_g1" in n for n in by[("5.9", "thesis")]["notes"]), "G_hat fallback noted")
        check(any("ended early" in n for n in by[("4.16", "flexible")]["notes"]), "early end noted")
        md = (figdir / "figures.md").read_text()
        check("| 3.2 | `thesis/figures/fig_3_2.png` | Payload position trajectories" in md, "markdown row")

        page = (out / "index.html").read_text()
        check("Thesis figures" in page, "index has the thesis section")
        pos = [page.find(f"<b>Fig. {n}</b>") for n in expected if n != "3.6"]
        check(all(p >= 0 for p in pos) and pos == sorted(pos), "index lists figures in thesis order")
        check("not drawn: " in page, "index shows the skipped figure")
        check(page.find("Thesis figures") < page.find("id=\"summary\""), "thesis section first")
        for d in ("run-free_swing", "run-thesis-asmc_qa_4_5"):
            check(f"id=\"{d}\"" in page, f"per-run section {d}")
        check((out / "thesis" / "asmc_qa_4_5" / "fig_tracking.png").is_file(), "closed-loop tracking")
        check(not (out / "free_swing" / "fig_tracking.png").exists(), "no tracking figure open loop")
        check((out / "free_swing" / "fig_energy.png").is_file(), "per-run figures kept")

        # the terminal table
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = plot_results.main(["--table", str(out)])
        text = buf.getvalue()
        check(rc == 0, "table exit code")
        lines = text.splitlines()
        wide = [ln for ln in lines if len(ln) > TERMINAL_COLUMNS]
        check(not wide, f"table lines wider than {TERMINAL_COLUMNS}: {wide}")
        for h in ("rms e_x", "rms e_y", "max|theta|", "res. sway", "peak|f|", "peak|tau|", "status"):
            check(h in text, f"table header {h}")
        row = next(ln for ln in lines if ln.startswith("asmc_qa_4_5 ") and "asmc_qa" in ln[12:])
        check("0.00707" in row and "0.0199" in row and "finished" in row, f"metrics row: {row}")
        check(any(ln.startswith("asmc_boundary_flexible") and "sway_out_of_range" in ln
                  for ln in lines), "early status in the metrics table")

        # plot_thesis standalone, and with no thesis runs at all: no crash
        p = subprocess.run([sys.executable, str(ROOT / "scripts" / "plot_thesis.py"), str(out)],
                           capture_output=True, text=True)
        check(p.returncode == 0 and "46 of 47" in p.stdout, f"plot_thesis: {p.stdout}{p.stderr}")
        empty = Path(tmp) / "empty"
        empty.mkdir()
        p = subprocess.run([sys.executable, str(ROOT / "scripts" / "plot_thesis.py"), str(empty)],
                           capture_output=True, text=True)
        check(p.returncode == 0 and "0 of 47" in p.stdout, f"no runs: {p.stdout}{p.stderr}")
    print("test_plot_scripts: all checks passed")
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["--fake-cli"]:
        sys.exit(fake_cli(sys.argv[2:]))
    try:
        sys.exit(main())
    except AssertionError as e:
        print(f"test_plot_scripts: FAILED: {e}", file=sys.stderr)
        sys.exit(1)

#!/usr/bin/python3
"""The figures of the thesis' numerical examples (Sections 3.4, 4.5) and experiments (5.3).

    /usr/bin/python3 scripts/plot_thesis.py OUT_DIR

Reads the runs of scenarios/thesis/*.toml from OUT_DIR/thesis/<stem>/ (timeseries.csv and
summary.json, as written by `cranelab simulate ... -o DIR`) and draws one PNG per thesis figure into
OUT_DIR/thesis/figures/ (fig_3_2.png ... fig_5_9.png; the sliding-mode figures of Section 4.5 once
more on the flexible plant as fig_4_4_flexible.png ..., which the thesis does not show). It also
writes figures.json and figures.md there: figure number -> file -> the thesis' caption -> runs used,
with a note where a figure was skipped (a missing run or column) or how a curve was computed.

Only the captions of the thesis' figures survive; what each one plots follows the text around it:
desired against actual payload position/velocity on the "x-axis" and "y-axis" (the thesis' words
for a_1 and a_2, with y the depth below the trolley rail), tracking errors (actual - desired, as the
thesis defines them), the actuated coordinates q_a = [x_a, phi] and the inputs f (blue) and tau
(orange). Desired actuated coordinates are not written by the CLI: they are q_a - qtilde_a from the
sliding-mode laws' diagnostics where present, else the rigid-cable map x_a,d = rho_d,x,
phi_d = (L - rho_d,y)/r; each figure says which.

Exit code 0 also when figures are skipped (a run not made yet is not an error); 2 on bad usage.
"""
from __future__ import annotations

import json
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plot_results as pr  # noqa: E402  (RunData, matplotlib set-up)

plt = pr.plt

DESIRED_STYLE = dict(color="k", ls="--", lw=1.2, zorder=3)  # on top of a close actual curve
RUN_COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
F_COLOR, TAU_COLOR, TOTAL_COLOR = "tab:blue", "tab:orange", "gold"


class MissingData(Exception):
    """A column or run a figure needs is not there: skip the figure with this note."""


# The thesis runs: stem -> (expected controller.law, legend subscript, equation).
RUNS = {
    "mu_tip_3_4": ("mu_tip", r"\mu", "(3.18)"),
    "pd1_3_6": ("pd1", "PD_1", "PD_1"),
    "pd2_3_6": ("pd2", "PD_2", "PD_2"),
    "pd3_3_6": ("pd3", "PD_3", "PD_3"),
    "asmc_qa_4_5": ("asmc_qa", "q", "(4.21)"),
    "asmc_rho_a_4_5": ("asmc_rho_a", r"\rho", "(4.43)"),
    "asmc_boundary_4_5": ("asmc_boundary", "T", "(4.46)"),
    "asmc_qa_flexible": ("asmc_qa", "q", "(4.21)"),
    "asmc_rho_a_flexible": ("asmc_rho_a", r"\rho", "(4.43)"),
    "asmc_boundary_flexible": ("asmc_boundary", "T", "(4.46)"),
    "quanser_5_1": ("asmc_5_1", "N", "(5.1)"),
    "quanser_5_2": ("asmc_5_2", "G", "(5.2)"),
}


@dataclass
class Use:
    """A run as a figure uses it."""
    stem: str
    run: pr.RunData

    @property
    def sub(self):
        return RUNS[self.stem][1]

    @property
    def eq(self):
        return RUNS[self.stem][2]


@dataclass
class Spec:
    number: str      # "3.2"
    caption: str     # the thesis' caption (LaTeX rendered as plain text)
    stems: list      # runs, in legend order
    draw: object     # draw(fig_notes, uses) -> matplotlib figure
    variant: str = ""  # "" (thesis) or "flexible"
    notes: list = field(default_factory=list)

    @property
    def file(self):
        return f"fig_{self.number.replace('.', '_')}{'_' + self.variant if self.variant else ''}.png"

    @property
    def title(self):
        if self.variant == "flexible":
            return (f"Fig. {self.number} (cranelab), flexible plant, not in the thesis: "
                    f"{self.caption}")
        return f"Fig. {self.number} (cranelab): {self.caption}"


# ---- column access ---------------------------------------------------------------------------------

def col(use: Use, *names):
    """The first of names that the run has; MissingData naming them otherwise."""
    for n in names:
        if n in use.run.col:
            return use.run.col[n]
    raise MissingData(f"{use.stem}: no column {' / '.join(names)} in timeseries.csv")


def unit(use: Use, name, fallback):
    u = use.run.units.get(name, "")
    return u if u else fallback


def plant_value(use: Use, key):
    plant = use.run.summary.get("plant", {})
    if key not in plant:
        raise MissingData(f"{use.stem}: summary.json has no plant.{key}")
    return float(plant[key])


def desired_qa(use: Use, rate: bool, notes: list):
    """[x_a,d, phi_d] (or their rates): q_a - qtilde_a from the law's diagnostics if written, else the
    rigid-cable map of rho_d (x_a,d = rho_d,x, phi_d = (L - rho_d,y)/r)."""
    q = [col(use, "xdot_a"), col(use, "phidot")] if rate else [col(use, "x_a"), col(use, "phi")]
    names = ("qtilde_dot_x_a", "qtilde_dot_phi") if rate else ("qtilde_x_a", "qtilde_phi")
    if all(n in use.run.col for n in names):
        note = ("desired rates qdot_a,d = qdot_a - qtilde_dot_a" if rate else
                "desired q_a,d = q_a - qtilde_a") + " (the law's diagnostics)"
        d = [q[0] - use.run.col[names[0]], q[1] - use.run.col[names[1]]]
    else:
        L, r = plant_value(use, "nominal_length"), plant_value(use, "winch_radius")
        if rate:
            note = "desired q_a rates from the rigid map: xdot_a,d = rhodot_d,x, phidot_d = -rhodot_d,y / r"
            d = [col(use, "rhodot_d_x"), -col(use, "rhodot_d_y") / r]
        else:
            note = "desired q_a from the rigid map: x_a,d = rho_d,x, phi_d = (L - rho_d,y) / r"
            d = [col(use, "rho_d_x"), (L - col(use, "rho_d_y")) / r]
    if note not in notes:
        notes.append(note)
    return q, d


def qa_error(use: Use, rate: bool, notes: list):
    names = ("qtilde_dot_x_a", "qtilde_dot_phi") if rate else ("qtilde_x_a", "qtilde_phi")
    if all(n in use.run.col for n in names):
        note = "qtilde_a from the law's diagnostics"
        if note not in notes:
            notes.append(note)
        return [use.run.col[names[0]], use.run.col[names[1]]]
    q, d = desired_qa(use, rate, notes)
    return [q[0] - d[0], q[1] - d[1]]


# ---- figure helpers --------------------------------------------------------------------------------

def new_figure(rows, cols=1, height=2.6):
    fig, axes = plt.subplots(rows, cols, figsize=(8.4 if cols == 1 else 11, height * rows + 1.0),
                             sharex=True, squeeze=False)
    return fig, axes


def finish(fig, axes, spec: Spec, uses):
    for ax in axes.flat:
        for u in uses:
            if u.run.status != "finished":
                ax.axvline(u.run.summary.get("final_time", np.nan), color="tab:red", ls=":", lw=1)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    # The planned span, so that an early end shows as such.
    spans = [float(u.run.summary["duration"]) for u in uses
             if isinstance(u.run.summary.get("duration"), (int, float))]
    if spans and max(spans) > 0:
        for ax in axes.flat:
            ax.set_xlim(0.0, max(spans))
    ended = [f"{u.stem} ended early ({u.run.status}) at t = "
             f"{float(u.run.summary.get('final_time', np.nan)):.6g} s: "
             f"{u.run.summary.get('reason', '')}" for u in uses if u.run.status != "finished"]
    spec.notes.extend(n for n in ended if n not in spec.notes)
    lines = textwrap.wrap(spec.title, 100)
    lines.append("runs: " + ", ".join(u.stem for u in uses))
    lines += [textwrap.shorten(n, 118) for n in spec.notes]
    fig.suptitle("\n".join(lines), fontsize=9.5, x=0.01, ha="left")
    fig.tight_layout()
    return fig


def axis_title(ax, k):
    ax.set_title(("x-axis", "y-axis")[k], loc="left", fontsize=10)


def draw_tracking(kind, with_desired=True):
    """Payload position (kind = "p") or velocity ("v") on the x- and y-axis, desired and actual."""
    def draw(spec: Spec, uses):
        fig, axes = new_figure(2)
        for k, ax_name in enumerate("xy"):
            ax = axes[k, 0]
            axis_title(ax, k)
            if kind == "p":
                act, des, base = f"payload_{ax_name}", f"rho_d_{ax_name}", r"\rho"
            else:
                act, des, base = f"payload_v{ax_name}", f"rhodot_d_{ax_name}", r"\dot\rho"
            sym = rf"{base}_{ax_name}"
            t0 = col(uses[0], "t")
            if with_desired:
                ax.plot(t0, col(uses[0], des), label=rf"desired ${base}_{{{ax_name},d}}$",
                        **DESIRED_STYLE)
            for i, u in enumerate(uses):
                many = len(uses) > 1
                lab = rf"${base}_{{{ax_name}{',' + u.sub if many else ''}}}$"
                ax.plot(col(u, "t"), col(u, act), color=RUN_COLORS[i % 4], lw=1.1,
                        label=f"{lab} {u.eq}" if many else f"actual {lab}")
            ax.set_ylabel(rf"${sym}$ [{unit(uses[0], act, 'm' if kind == 'p' else 'm/s')}]")
            if ax_name == "y":  # not inverted: the values as the thesis defines them
                ax.set_ylabel(rf"${sym}$ [{unit(uses[0], act, 'm' if kind == 'p' else 'm/s')}]"
                              + ("\n(depth below trolley)" if kind == "p" else "\n(+ = down)"))
        return finish(fig, axes, spec, uses)
    return draw


def draw_errors(kind, mu_tip=False):
    """Payload position/velocity tracking error (actual - desired) on both axes, for each run; for
    the mu-tip law also its mu-tip error (the controller's state / diagnostic)."""
    def draw(spec: Spec, uses):
        fig, axes = new_figure(2)
        for k, a in enumerate("xy"):
            ax = axes[k, 0]
            axis_title(ax, k)
            for i, u in enumerate(uses):
                t = col(u, "t")
                if kind == "p":
                    e = col(u, f"payload_{a}") - col(u, f"rho_d_{a}")
                    sym = r"\tilde\rho"
                else:
                    e = col(u, f"payload_v{a}") - col(u, f"rhodot_d_{a}")
                    sym = r"\dot{\tilde\rho}"
                sub = f",{u.sub}" if len(uses) > 1 else ""
                ax.plot(t, e, color=RUN_COLORS[i % 4], lw=1.1,
                        label=rf"${sym}_{{{a}{sub}}}$" + (" (payload)" if mu_tip else "")
                        + (f" {u.eq}" if sub else ""))
                if mu_tip:
                    names = ((f"rho_tilde_mu_{a}",) if kind == "p"
                             else (f"rho_tilde_mu_dot_{a}", f"rhodot_tilde_mu_{a}"))
                    try:
                        ax.plot(t, col(u, *names), color="tab:purple", lw=1.0, ls="-.",
                                label=rf"${sym}_{{\mu {a}}}$ ($\mu$-tip)")
                    except MissingData as exc:
                        if str(exc) not in spec.notes:
                            spec.notes.append(f"mu-tip error not drawn: {exc}")
            ax.axhline(0.0, color="0.3", lw=0.6)
            ax.set_ylabel(rf"${sym}_{a}$ [{'m' if kind == 'p' else 'm/s'}]")
        spec.notes.append("error = actual - desired")
        return finish(fig, axes, spec, uses)
    return draw


def draw_inputs(spec: Spec, uses):
    """f (blue) and tau (orange); in two panels since they differ in units and scale."""
    u = uses[0]
    fig, axes = new_figure(2)
    t = col(u, "t")
    axes[0, 0].plot(t, col(u, "f"), color=F_COLOR, lw=1.1, label="f")
    axes[0, 0].set_ylabel(f"trolley force f [{unit(u, 'f', 'N')}]")
    axes[1, 0].plot(t, col(u, "tau"), color=TAU_COLOR, lw=1.1, label=r"$\tau$")
    axes[1, 0].set_ylabel(rf"winch torque $\tau$ [{unit(u, 'tau', 'N m')}]")
    return finish(fig, axes, spec, uses)


def draw_inputs_gravity(spec: Spec, uses):
    """Inputs of (5.2): the feedback -K_d s, the adaptive gravity feedforward G_hat (orange in the
    thesis' Fig. 5.9) and their sum, the applied input (yellow)."""
    u = uses[0]
    fig, axes = new_figure(2)
    t = col(u, "t")
    if "u_hat_f" in u.run.col and "u_hat_tau" in u.run.col:
        g = [u.run.col["u_hat_f"], u.run.col["u_hat_tau"]]
        spec.notes.append("G_hat: the law's adaptive feedforward U_hat (u_hat_f, u_hat_tau), "
                          "which for (5.2) is G_hat")
    else:
        # W a_hat with only the gravity terms: the last two estimates enter with weight 1.
        g = [col(u, "a_hat_g1"), col(u, "a_hat_g2")]
        spec.notes.append("G_hat = [a_hat_g1, a_hat_g2] (the estimates' gravity entries)")
    total = [col(u, "f"), col(u, "tau")]
    if "u_bar_f" in u.run.col and "u_bar_tau" in u.run.col:
        fb = [u.run.col["u_bar_f"], u.run.col["u_bar_tau"]]
    else:
        fb = [total[0] - g[0], total[1] - g[1]]
        spec.notes.append("feedback -K_d s = applied input - G_hat")
    for k, (name, sym, un) in enumerate([("f", "f", "N"), ("tau", r"\tau", "N m")]):
        ax = axes[k, 0]
        ax.plot(t, fb[k], color=F_COLOR, lw=1.0, label=rf"feedback $-(K_d s)_{k + 1}$")
        ax.plot(t, g[k], color=TAU_COLOR, lw=1.2, label=rf"adaptive gravity $\hat G_{k + 1}$")
        ax.plot(t, total[k], color=TOTAL_COLOR, lw=1.2, label=f"applied ${sym}$ (total)")
        ax.set_ylabel(rf"${sym}$ [{unit(u, name, un)}]")
    return finish(fig, axes, spec, uses)


def draw_qa_rates(spec: Spec, uses):
    """States rate tracking: xdot_a and phidot, desired and actual."""
    u = uses[0]
    fig, axes = new_figure(2)
    q, d = desired_qa(u, True, spec.notes)
    t = col(u, "t")
    labels = [(r"\dot x_a", r"\dot x_{a,d}", unit(u, "xdot_a", "m/s")),
              (r"\dot\phi", r"\dot\phi_d", unit(u, "phidot", "rad/s"))]
    for k, (sym, dsym, un) in enumerate(labels):
        ax = axes[k, 0]
        ax.plot(t, d[k], label=f"desired ${dsym}$", **DESIRED_STYLE)
        ax.plot(t, q[k], color=RUN_COLORS[0], lw=1.1, label=f"actual ${sym}$")
        ax.set_ylabel(f"${sym}$ [{un}]")
    return finish(fig, axes, spec, uses)


def draw_qa_errors(rate):
    """qtilde_a (or its rate) of each run: x_a and phi panels."""
    def draw(spec: Spec, uses):
        fig, axes = new_figure(2)
        syms = ([r"\dot{\tilde x}_a", r"\dot{\tilde\phi}"] if rate else [r"\tilde x_a", r"\tilde\phi"])
        units = ["m/s", "rad/s"] if rate else ["m", "rad"]
        for i, u in enumerate(uses):
            e = qa_error(u, rate, spec.notes)
            for k in range(2):
                axes[k, 0].plot(col(u, "t"), e[k], color=RUN_COLORS[i % 4], lw=1.1,
                                label=rf"${syms[k]}$, ${u.sub}$ {u.eq}")
        for k in range(2):
            axes[k, 0].axhline(0.0, color="0.3", lw=0.6)
            axes[k, 0].set_ylabel(f"${syms[k]}$ [{units[k]}]")
        return finish(fig, axes, spec, uses)
    return draw


def draw_sliding(spec: Spec, uses):
    """s of (4.21) and (4.46) per component, and sat(s/epsilon) of (4.46)."""
    fig, axes = new_figure(3, height=2.3)
    sat_drawn = False
    for i, u in enumerate(uses):
        t = col(u, "t")
        for k in range(2):
            axes[k, 0].plot(t, col(u, f"s_{k + 1}"), color=RUN_COLORS[i % 4], lw=1.1,
                            label=rf"$s_{{{k + 1},{u.sub}}}$ {u.eq}")
        if "sat_1" in u.run.col:
            for k in range(2):
                axes[2, 0].plot(t, u.run.col[f"sat_{k + 1}"], lw=1.1, color=RUN_COLORS[2 + k],
                                label=rf"sat$(s_{{{k + 1},{u.sub}}})$ {u.eq}")
            sat_drawn = True
    if not sat_drawn:
        spec.notes.append("no sat_1/sat_2 columns: sat(s) not drawn")
    axes[0, 0].set_ylabel(rf"$s_1$ [{unit(uses[0], 's_1', 'm/s')}]")
    axes[1, 0].set_ylabel(rf"$s_2$ [{unit(uses[0], 's_2', 'rad/s')}]")
    axes[2, 0].set_ylabel("sat(s) [1]")
    axes[2, 0].set_ylim(-1.1, 1.1)
    return finish(fig, axes, spec, uses)


def draw_sliding_rho(spec: Spec, uses):
    u = uses[0]
    fig, axes = new_figure(2)
    for k in range(2):
        axes[k, 0].plot(col(u, "t"), col(u, f"s_rho_{k + 1}"), color=RUN_COLORS[k], lw=1.1,
                        label=rf"$s_{{\rho,{k + 1}}}$")
        axes[k, 0].axhline(0.0, color="0.3", lw=0.6)
        axes[k, 0].set_ylabel(rf"$s_{{\rho,{k + 1}}}$ [{unit(u, f's_rho_{k + 1}', 'm/s')}]")
    return finish(fig, axes, spec, uses)


# ---- the list of figures, in thesis order ------------------------------------------------------------

def sliding_specs(variant, suffix):
    q, rho, T = (f"asmc_qa_{suffix}", f"asmc_rho_a_{suffix}", f"asmc_boundary_{suffix}")
    return [
        Spec("4.4", "Payload position tracking with the control law in (4.21).", [q],
             draw_tracking("p"), variant),
        Spec("4.5", "Payload velocity tracking with the control law in (4.21).", [q],
             draw_tracking("v"), variant),
        Spec("4.6", "States rate tracking with the control law in (4.21).", [q], draw_qa_rates,
             variant),
        Spec("4.7", "Control inputs f (blue) and τ (orange) with the control law in (4.21).", [q],
             draw_inputs, variant),
        Spec("4.8", "Payload position tracking with the control law in (4.43).", [rho],
             draw_tracking("p"), variant),
        Spec("4.9", "Payload velocity tracking with the control law in (4.43).", [rho],
             draw_tracking("v"), variant),
        Spec("4.10", "Payload velocity tracking error with the control law in (4.43).", [rho],
             draw_errors("v"), variant),
        Spec("4.11", "Control inputs f (blue) and τ (orange) with the control law in (4.43).",
             [rho], draw_inputs, variant),
        Spec("4.12", "Payload position tracking with the control law in (4.46).", [T],
             draw_tracking("p"), variant),
        Spec("4.13", "Payload velocity tracking with the control law in (4.46).", [T],
             draw_tracking("v"), variant),
        Spec("4.14", "States rate tracking with the control law in (4.46).", [T], draw_qa_rates,
             variant),
        Spec("4.15", "Control inputs f (blue) and τ (orange) with the control law in (4.46).", [T],
             draw_inputs, variant),
        Spec("4.16", "Payload position tracking error with the control laws in (4.21), (4.43), "
             "and (4.46).", [q, rho, T], draw_errors("p"), variant),
        Spec("4.17", "Payload velocity tracking error with the control laws in (4.21), (4.43), "
             "and (4.46).", [q, rho, T], draw_errors("v"), variant),
        Spec("4.18", "States tracking error q̃_a with the control laws in (4.21), (4.43), and "
             "(4.46).", [q, rho, T], draw_qa_errors(False), variant),
        Spec("4.19", "State rates tracking error q̃̇_a with the control laws in (4.21), (4.43), "
             "and (4.46).", [q, rho, T], draw_qa_errors(True), variant),
        Spec("4.20", "Sliding surfaces s and sat(s) with the control laws in (4.21), and (4.46).",
             [q, T], draw_sliding, variant),
        Spec("4.21", "Sliding surfaces s_ρ with the control law in (4.43).", [rho],
             draw_sliding_rho, variant),
    ]


RIG_NOTE = "simulated on the model of the Quanser rig (the thesis' Figs 5.4-5.9 are measurements)"


def thesis_specs():
    """Every figure, in thesis order (the flexible-plant variants after Chapter 4's)."""
    mu = "mu_tip_3_4"
    return [
        Spec("3.2", "Payload position trajectories with the control law in (3.18).", [mu],
             draw_tracking("p")),
        Spec("3.3", "Payload position tracking errors with the control law in (3.18).", [mu],
             draw_errors("p", mu_tip=True)),
        Spec("3.4", "Payload velocity tracking errors with the control law in (3.18).", [mu],
             draw_errors("v", mu_tip=True)),
        Spec("3.5", "Control inputs f (blue) and τ (orange) with the control law in (3.18).", [mu],
             draw_inputs),
        Spec("3.6", "Payload position trajectories with PD control.",
             ["pd1_3_6", "pd2_3_6", "pd3_3_6"], draw_tracking("p")),
        *sliding_specs("", "4_5"),
        *sliding_specs("flexible", "flexible"),
        *[Spec(n, c, st, d, notes=[RIG_NOTE]) for n, c, st, d in [
            ("5.4", "Payload position with the control law in (5.1) and (5.2).",
             ["quanser_5_1", "quanser_5_2"], draw_tracking("p")),
            ("5.5", "Payload velocity with the control law in (5.1) and (5.2).",
             ["quanser_5_1", "quanser_5_2"], draw_tracking("v")),
            ("5.6", "Payload position error with the control law in (5.1) and (5.2).",
             ["quanser_5_1", "quanser_5_2"], draw_errors("p")),
            ("5.7", "Payload velocity error with the control law in (5.1) and (5.2).",
             ["quanser_5_1", "quanser_5_2"], draw_errors("v")),
            ("5.8", "Control inputs f (blue) and τ (orange) with the control law in (5.1).",
             ["quanser_5_1"], draw_inputs),
            ("5.9", "Control inputs with the control law in (5.2).", ["quanser_5_2"],
             draw_inputs_gravity)]],
    ]


# ---- driver -----------------------------------------------------------------------------------------

def load_runs(thesis_dir: Path):
    """stem -> RunData for the thesis runs that exist; stem -> reason for those that don't load."""
    runs, problems = {}, {}
    for stem in RUNS:
        d = thesis_dir / stem
        if not (d / "summary.json").is_file() or not (d / "timeseries.csv").is_file():
            problems[stem] = f"run {stem} not found"
            continue
        try:
            runs[stem] = pr.RunData(d)
        except (OSError, ValueError, KeyError) as e:
            problems[stem] = f"run {stem} unreadable: {type(e).__name__}: {e}"
    return runs, problems


def make_figures(out_dir: Path, log=sys.stderr):
    """Draw every figure it can; write figures.json and figures.md. Returns the list of entries:
    {figure, variant, file (relative to out_dir, or None), caption, title, runs, notes, skipped}."""
    thesis_dir = out_dir / "thesis"
    fig_dir = thesis_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    for old in fig_dir.glob("fig_*.png"):  # never show a figure of an earlier, now missing run
        old.unlink()
    runs, problems = load_runs(thesis_dir)
    if problems:
        print(f"plot_thesis: under {thesis_dir}: " + "; ".join(problems.values())
              + " (no summary.json/timeseries.csv: scenarios/thesis/<stem>.toml not run?); the "
              "figures that need them are skipped", file=log)
    entries = []
    for spec in thesis_specs():
        entry = {"figure": spec.number, "variant": spec.variant or "thesis", "file": None,
                 "caption": spec.caption, "title": spec.title, "runs": [], "notes": spec.notes,
                 "skipped": None}
        missing = [problems.get(s, f"run {s} not found") for s in spec.stems if s not in runs]
        uses = [Use(s, runs[s]) for s in spec.stems if s in runs]
        for u in uses:
            law = u.run.summary.get("controller", {}).get("law")
            entry["runs"].append({"stem": u.stem, "dir": str(u.run.dir.relative_to(out_dir)),
                                  "scenario": u.run.name, "law": law, "status": u.run.status})
            if law != RUNS[u.stem][0]:
                spec.notes.append(f"{u.stem}: controller.law is {law!r}, expected "
                                  f"{RUNS[u.stem][0]!r}")
        if missing:
            entry["skipped"] = "; ".join(missing)
        else:
            try:
                fig = spec.draw(spec, uses)
                fig.savefig(fig_dir / spec.file)
                plt.close(fig)
                entry["file"] = str((fig_dir / spec.file).relative_to(out_dir))
            except MissingData as e:
                entry["skipped"] = str(e)
            except Exception as e:  # one bad figure must not hide the others
                entry["skipped"] = f"drawing failed: {type(e).__name__}: {e}"
            finally:
                plt.close("all")
        if entry["skipped"]:
            print(f"plot_thesis: Fig. {spec.number}{' (' + spec.variant + ')' if spec.variant else ''}"
                  f" skipped: {entry['skipped']}", file=log)
        entries.append(entry)
    (fig_dir / "figures.json").write_text(json.dumps(entries, indent=1) + "\n")
    write_markdown(fig_dir / "figures.md", entries)
    return entries


def write_markdown(path: Path, entries):
    lines = ["# Thesis figures reproduced by cranelab", "",
             "Generated by scripts/plot_thesis.py. Files are relative to the demo output directory.",
             "", "| Figure | File | Caption (thesis) | Runs | Notes |", "|---|---|---|---|---|"]
    for e in entries:
        fig = e["figure"] + (" (flexible plant, not in the thesis)" if e["variant"] == "flexible"
                             else "")
        file = f"`{e['file']}`" if e["file"] else "not drawn"
        runs = ", ".join(f"{r['stem']} ({r['status']})" for r in e["runs"]) or "-"
        notes = "; ".join(([f"skipped: {e['skipped']}"] if e["skipped"] else []) + e["notes"])
        cells = [fig, file, e["caption"], runs, notes]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    path.write_text("\n".join(lines) + "\n")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    out_dir = Path(argv[0])
    if not out_dir.is_dir():
        print(f"plot_thesis: {out_dir} is not a directory", file=sys.stderr)
        return 2
    entries = make_figures(out_dir)
    drawn = sum(1 for e in entries if e["file"])
    print(f"plot_thesis: {drawn} of {len(entries)} figure(s) in {out_dir / 'thesis' / 'figures'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""PNG plots for `cranelab analyze` (docs/analysis.md).

Usage: plot_analysis.py {mass-bounds,modes,mu} OUTPUT_DIR

Reads the CSV files the command wrote into OUTPUT_DIR and writes PNGs next to them (each written to a
temporary name and renamed, like the CSVs).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def save(fig, path):
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=120, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def mass_bounds(d):
    head, rows = read_csv(os.path.join(d, "mass_bounds_grid.csv"))
    a = np.array(rows, dtype=float)
    th, ph = np.unique(a[:, 0]), np.unique(a[:, 1])
    shape = (len(th), len(ph))
    res = json.load(open(os.path.join(d, "results.json")))
    panels = [
        (3, "min eigenvalue of M_bar (Fig. 4.1)", "min_eig_Mbar_at"),
        (5, "max eigenvalue of dM_bar/dtheta (Fig. 4.3a)", None),
        (7, "max eigenvalue of dM_bar/dphi (Fig. 4.3b)", None),
        (9, "max eigenvalue of dM_rhorho/dtheta (Fig. 4.3c)", None),
        (11, "max eigenvalue of dM_rhorho/dphi (Fig. 4.3d)", None),
        (6, "min eigenvalue of dM_bar/dphi", None),
    ]
    fig, axes = plt.subplots(2, 3, figsize=(15, 8))
    for ax, (col, title, _) in zip(axes.flat, panels):
        z = a[:, col].reshape(shape)
        m = ax.pcolormesh(np.degrees(th), ph, z.T, shading="auto")
        fig.colorbar(m, ax=ax)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("theta [deg]")
        ax.set_ylabel("phi [rad]")
    fig.tight_layout()
    fig.suptitle("delta_theta = %.6g, delta_phi = %.6g, delta_theta_rho = %.6g, delta_phi_rho = %.6g"
                 % (res["delta_theta"], res["delta_phi"], res["delta_theta_rho"], res["delta_phi_rho"]))
    save(fig, os.path.join(d, "mass_bounds.png"))


def modes(d):
    head, rows = read_csv(os.path.join(d, "convergence.csv"))
    if rows:
        a = np.array(rows, dtype=float)
        fig, ax = plt.subplots(figsize=(7, 5))
        for k in np.unique(a[:, 1]):
            sel = a[:, 1] == k
            ax.semilogy(a[sel, 0], np.maximum(np.abs(a[sel, 4]), 1e-17), "o-", label="axial mode %d" % k)
        ax.set_xlabel("N (Ritz modes)")
        ax.set_ylabel("|omega_N - omega_exact| / omega_exact")
        ax.set_title("axial frequencies vs. fixed bar with tip mass (clamped)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        save(fig, os.path.join(d, "convergence.png"))
    head, rows = read_csv(os.path.join(d, "modes.csv"))
    nmax = max(int(r[0]) for r in rows)
    shape_cols = [i for i, h in enumerate(head) if h.startswith("shape_")]
    bcs = ["free", "held", "clamped"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for ax, bc in zip(axes, bcs):
        sel = [r for r in rows if int(r[0]) == nmax and r[1] == bc]
        for r in sel:
            shape = [float(r[i]) for i in shape_cols]
            ax.plot(range(len(shape)), shape, "o-", label="%s %.4g rad/s" % (r[3], float(r[4])))
        ax.set_xticks(range(len(shape_cols)))
        ax.set_xticklabels([head[i][6:] for i in shape_cols], rotation=45)
        ax.set_title("mode shapes, %s, N = %d" % (bc, nmax))
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    save(fig, os.path.join(d, "mode_shapes.png"))


def mu(d):
    head, rows = read_csv(os.path.join(d, "mu_scan.csv"))
    a = np.array(rows, dtype=float)
    res = json.load(open(os.path.join(d, "results.json")))
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(a[:, 0], a[:, 3], "o-")
    ax.axhline(0, color="k", lw=0.8)
    for key, style in (("mu_max", "r--"), ("mu_recommended", "g--")):
        v = res.get(key)
        if isinstance(v, (int, float)) and np.isfinite(v):
            ax.axvline(v, color=style[0], ls="--", label="%s = %.4f" % (key, v))
    ax.axvline(res["thesis_mu"], color="m", ls=":", label="thesis mu = %g" % res["thesis_mu"])
    ax.set_yscale("symlog", linthresh=1e-8)
    ax.set_xlabel("mu")
    ax.set_ylabel("min over l, omega of lambda_min(G + G^H) / |G|")
    ax.set_title("positive realness of the mu-tip map")
    ax.legend()
    ax.grid(True, alpha=0.3)
    save(fig, os.path.join(d, "mu_scan.png"))

    head, rows = read_csv(os.path.join(d, "bode.csv"))
    b = np.array(rows, dtype=float)
    idx = {h: i for i, h in enumerate(head)}
    for phi in np.unique(b[:, 0]):
        fig, axes = plt.subplots(3, 2, figsize=(13, 11))
        for m in np.unique(b[b[:, 0] == phi, 2]):
            s = (b[:, 0] == phi) & (b[:, 2] == m)
            w = b[s, 3]
            for k, g in enumerate(("G11", "G22")):
                axes[0, k].semilogx(w, b[s, idx[g + "_mag_dB"]], label="mu = %.4g" % m)
                axes[1, k].semilogx(w, b[s, idx[g + "_phase_deg"]], label="mu = %.4g" % m)
                axes[0, k].set_title("|%s| [dB]" % g)
                axes[1, k].set_title("phase %s [deg]" % g)
            axes[2, 0].semilogx(w, b[s, idx["lambda_min_normalized"]], label="mu = %.4g" % m)
            axes[2, 1].semilogx(w, b[s, idx["lambda_min_herm"]], label="mu = %.4g" % m)
        axes[2, 0].set_title("lambda_min(G + G^H) / |G| on the jw axis")
        axes[2, 0].set_yscale("symlog", linthresh=1e-6)
        axes[2, 1].set_title("lambda_min(G + G^H) [m/(N s)] (G12 = G21 = 0 at theta = 0)")
        axes[2, 1].set_yscale("symlog", linthresh=1e-9)
        for ax in axes.flat:
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("omega [rad/s]")
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("mu-tip map tau_hat_c -> rhodot_mu at l = %.3g m" % b[b[:, 0] == phi, 1][0])
        fig.tight_layout()
        save(fig, os.path.join(d, "bode_l%.3g.png" % b[b[:, 0] == phi, 1][0]))


def main():
    if len(sys.argv) != 3 or sys.argv[1] not in ("mass-bounds", "modes", "mu"):
        sys.stderr.write(__doc__)
        return 2
    {"mass-bounds": mass_bounds, "modes": modes, "mu": mu}[sys.argv[1]](sys.argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main())

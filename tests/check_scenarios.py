#!/usr/bin/python3
"""Physical checks of one scenario of scenarios/: run the CLI, then test the physics of its output.

    /usr/bin/python3 tests/check_scenarios.py --cli build/cranelab \
        --scenario scenarios/rigid_free_swing.toml --out build/tests/scenario_out/rigid_free_swing

Every scenario stem needs an entry in CHECKS below; a scenario without one FAILS, so nothing in
scenarios/ runs unchecked. Each check prints its measured value, its bound and the margin
(bound / measured); the script exits 0 only if every check passes.

Independence: the checks use the library only through the CLI's result files. Parameters come from
the scenario TOML (tomllib, with the defaults of docs/scenarios.md), cross-checked against the
plant echoed in summary.json. The Ritz constants are recomputed here by quadrature from the
definitions in include/cranelab/ritz_basis.h, the mass matrix is rebuilt here from the kinematics
of the cable (trolley, drum, span, payload), and the potential from the energies of thesis Sec. 2.4.

Tolerances. The adaptive integrators (dopri5, cvode) keep each step's local error below about
rtol |x| + atol (radau5: below its transformed tolerance 0.1 rtol^(2/3), radau5.f's, which
run.rtol then is). A quantity that the exact flow keeps fixed (an energy balance, a momentum) then
drifts by a sum of per-step errors of mixed sign, which grows like sqrt(steps) (a random walk);
INTEGRATION_SLACK(steps) = sqrt(steps) rtol is used as the relative tolerance of such invariants,
relative to the size of the terms that cancel in them (named per check).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.linalg import eigh, eigvals
from scipy.optimize import curve_fit

# --------------------------------------------------------------------------------------------------
# Scenario parameters (defaults of docs/scenarios.md)
# --------------------------------------------------------------------------------------------------
PLANT_DEFAULTS = {
    "trolley_mass": 5.0, "payload_mass": 500.0, "winch_mass": 20.0, "winch_radius": 0.1,
    "winch_inertia": 0.0,
    "cable_youngs_modulus": 20e9, "cable_density": 1000.0, "cable_radius": 0.002,
    "nominal_length": 5.0, "gravity": 9.81, "sway_damping": 1e-12, "modes": 2,
}
SIM_DEFAULTS = {"integrator": "dopri5", "rtol": 1e-8, "atol": 1e-10, "slack_tension": 0.0}
OUTPUT_DEFAULTS = {"interval": 0.01}

# Documented columns and units (docs/scenarios.md, "Result files"); q_e/qdot_e added per mode.
COLUMN_UNITS = {
    "t": "s", "x_a": "m", "phi": "rad", "theta": "rad", "xdot_a": "m/s", "phidot": "rad/s",
    "thetadot": "rad/s", "payload_x": "m", "payload_y": "m", "payload_vx": "m/s",
    "payload_vy": "m/s", "f": "N", "tau": "N m", "hoist_length": "m", "tension_winch": "N",
    "tension_payload": "N", "kinetic_energy": "J", "potential_energy": "J", "energy": "J",
    "work_in": "J", "dissipated": "J",
}


def integration_slack(steps: int, rtol: float) -> float:
    """Relative drift allowed for an exact invariant after `steps` steps (random walk of local
    errors of size rtol); see the module docstring."""
    return math.sqrt(max(steps, 1)) * rtol


# --------------------------------------------------------------------------------------------------
# Ritz basis: psi_k(xi) = sin(k pi xi / 2), own quadrature of the definitions in ritz_basis.h
# --------------------------------------------------------------------------------------------------
class Ritz:
    def __init__(self, n: int):
        self.n = n
        k = np.arange(1, n + 1)
        psi = lambda i, x: math.sin(i * math.pi * x / 2)
        dpsi = lambda i, x: i * math.pi / 2 * math.cos(i * math.pi * x / 2)
        q = lambda f: quad(f, 0.0, 1.0, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
        ks = range(1, n + 1)
        self.lambda1 = np.array([q(lambda x, i=i: (1 - x) * dpsi(i, x)) for i in ks])
        self.lambda2 = np.array([q(lambda x, i=i: psi(i, x)) for i in ks])
        self.lambda21 = np.array([q(lambda x, i=i: x * psi(i, x)) for i in ks])
        mat = lambda f: np.array([[q(lambda x, i=i, j=j: f(i, j, x)) for j in ks] for i in ks])
        self.lambda11 = mat(lambda i, j, x: (1 - x) ** 2 * dpsi(i, x) * dpsi(j, x))
        self.lambda12 = mat(lambda i, j, x: (1 - x) * dpsi(i, x) * psi(j, x))
        self.lambda22 = mat(lambda i, j, x: psi(i, x) * psi(j, x))
        self.lambda33 = mat(lambda i, j, x: dpsi(i, x) * dpsi(j, x))
        self.psi_tip = np.round(np.sin(k * math.pi / 2))  # Psi_l = [1, 0, -1, 0, ...]
        self.dpsi_root = k * math.pi / 2

    def shape(self, xi):
        k = np.arange(1, self.n + 1)
        return np.sin(np.outer(xi, k) * math.pi / 2)

    def shape_derivative(self, xi):
        k = np.arange(1, self.n + 1)
        return (k * math.pi / 2) * np.cos(np.outer(xi, k) * math.pi / 2)


# --------------------------------------------------------------------------------------------------
# The crane, rebuilt here (conventions of include/cranelab/crane_model.h)
# --------------------------------------------------------------------------------------------------
class Crane:
    """q = [x_a, phi, theta, q_e...]; l = L - r phi; payload at (x_a - P sin theta, P cos theta),
    P = l + Psi_l q_e; a2 (and gravity) down."""

    def __init__(self, plant: dict):
        p = plant
        self.m1, self.m2, self.mw = p["trolley_mass"], p["payload_mass"], p["winch_mass"]
        self.jm = p["winch_inertia"]
        self.r, self.L, self.g = p["winch_radius"], p["nominal_length"], p["gravity"]
        self.area = math.pi * p["cable_radius"] ** 2
        self.mu = p["cable_density"] * self.area  # rho_c A [kg/m]
        self.ea = p["cable_youngs_modulus"] * self.area  # E A [N]
        self.c_theta = p["sway_damping"]
        self.n = p["modes"]
        self.basis = Ritz(self.n)
        self.m11 = self.m1 + self.mw + self.m2 + self.mu * self.L
        xs, ws = np.polynomial.legendre.leggauss(2 * self.n + 40)
        self._xi, self._w = 0.5 * (xs + 1.0), 0.5 * ws  # Gauss-Legendre on [0, 1]

    def length(self, phi):
        return self.L - self.r * np.asarray(phi)

    # --- kinetic energy from the kinematics, by quadrature (independent of the library) ---------
    def mass_matrix(self, q):
        """M(q) = sum of J' m J over trolley, drum (+ wound cable), span elements and payload,
        where J maps qdot to the velocity of each mass. The span element of material coordinate x
        is at x_hat = x - r phi = xi l below the drum, displaced along the cable by u = Psi q_e, so
        at arclength s = x_hat + Psi q_e; at fixed x, d x_hat/dt = l_dot = -r phidot and
        dPsi/dt = l_dot (1 - xi) psi'(xi) / l (ritz_basis.h), so
        ds/dt = l_dot (1 + (1 - xi) psi'(xi) q_e / l) + Psi qdot_e; its position is
        (x_a - s sin(theta), s cos(theta)). The payload is the element at xi = 1."""
        n, r, mu = self.n, self.r, self.mu
        d = 3 + n
        phi, th = q[1], q[2]
        qe = np.asarray(q[3:])
        l = self.length(phi)
        s, c = math.sin(th), math.cos(th)
        m = np.zeros((d, d))
        # Trolley and the cable wound on the drum ride at x_a; the drum and its cable turn at
        # r phidot. Drum inertia mw r^2 / 2.
        m[0, 0] += self.m1 + self.mw + mu * (self.L - l)
        m[1, 1] += r * r * (self.mw / 2 + mu * (self.L - l)) + self.jm

        def jac(xi_arr):
            """Velocity Jacobians (horizontal, vertical) of material points at xi (rows)."""
            psi = self.basis.shape(xi_arr)  # (k, n)
            dpsi = self.basis.shape_derivative(xi_arr)
            u = psi @ qe
            sarc = xi_arr * l + u
            # ds/dt = l_dot * (1 + (1 - xi) psi' q_e / l) + psi qdot_e, l_dot = -r phidot
            dl = 1.0 + (1.0 - xi_arr) * (dpsi @ qe) / l
            ds = np.zeros((len(xi_arr), d))
            ds[:, 1] = -r * dl
            ds[:, 3:] = psi
            jx = -s * ds
            jx[:, 0] += 1.0
            jx[:, 2] += -c * sarc
            jy = c * ds
            jy[:, 2] += -s * sarc
            return jx, jy

        jx, jy = jac(self._xi)
        wl = mu * l * self._w  # mass of each span element
        m += (jx * wl[:, None]).T @ jx + (jy * wl[:, None]).T @ jy
        jx, jy = jac(np.array([1.0]))
        m += self.m2 * (jx.T @ jx + jy.T @ jy)
        return 0.5 * (m + m.T)

    # --- potential: elastic + gravity (zero at trolley height) ----------------------------------
    def potential(self, q):
        b = self.basis
        qe = np.asarray(q[3:])
        l = float(self.length(q[1]))
        c = math.cos(q[2])
        elastic = 0.5 * self.ea / l * qe @ b.lambda33 @ qe if self.n else 0.0
        pl = l + b.psi_tip @ qe
        gravity = -self.g * c * (self.m2 * pl + self.mu * (0.5 * l * l + l * b.lambda2 @ qe))
        return elastic + gravity

    def static_stretch(self, l):
        """Ritz static q_e at free length l: K_ee q = g (m2 Psi_l + rho A l Lambda_2)^T,
        K_ee = E A Lambda_33 / l."""
        b = self.basis
        if self.n == 0:
            return np.zeros(0)
        return (l / self.ea) * np.linalg.solve(b.lambda33, self.g * (self.m2 * b.psi_tip +
                                                                      self.mu * l * b.lambda2))

    def continuum_stretch(self, l):
        """Exact static elongation of a hanging bar (weight rho A g per length) with tip mass:
        u(l) = g l (m2 + rho A l / 2) / (E A)."""
        return self.g * l * (self.m2 + self.mu * l / 2) / self.ea

    def holding_torque(self, phi):
        """tau = dV/dphi = -r dV/dl (q_e fixed) at the static stretch, theta = 0:
        tau = r (E A q' Lambda_33 q / (2 l^2) + g (m2 + rho A (l + Lambda_2 q)))."""
        b = self.basis
        q = self.static_stretch(float(self.length(phi)))
        l = float(self.length(phi))
        el = 0.5 * self.ea * q @ b.lambda33 @ q / l ** 2 if self.n else 0.0
        return self.r * (el + self.g * (self.m2 + self.mu * (l + (b.lambda2 @ q if self.n else 0.0))))

    def stiffness_phi_qe(self, phi):
        """Hessian of V - tau phi (tau constant) in (phi, q_e) at the hanging equilibrium, theta = 0,
        from V(l, q) = E A q' L33 q / (2 l) - g (m2 (l + Psi_l q) + rho A (l^2/2 + l Lambda_2 q)):
        V_ll = E A q' L33 q / l^3 - g rho A, V_lq = -E A L33 q / l^2 - g rho A Lambda_2,
        V_qq = E A L33 / l; d/dphi = -r d/dl."""
        b, r = self.basis, self.r
        l = float(self.length(phi))
        q = self.static_stretch(l)
        v_ll = self.ea * q @ b.lambda33 @ q / l ** 3 - self.g * self.mu
        v_lq = -self.ea * b.lambda33 @ q / l ** 2 - self.g * self.mu * b.lambda2
        k = np.zeros((1 + self.n, 1 + self.n))
        k[0, 0] = r * r * v_ll
        k[0, 1:] = k[1:, 0] = -r * v_lq
        k[1:, 1:] = self.ea / l * b.lambda33
        return k

    def equilibrium(self, phi):
        q = np.zeros(3 + self.n)
        q[1] = phi
        q[3:] = self.static_stretch(float(self.length(phi)))
        return q

    def modal_damping(self, zeta, l):
        """D_ee = M_ee V diag(2 zeta w_k) V' M_ee, modes of the cable with trolley and winch held
        (theta = 0) at free length l (docs/scenarios.md, plant.cable_damping_ratio)."""
        b = self.basis
        mee = self.m2 * np.outer(b.psi_tip, b.psi_tip) + self.mu * l * b.lambda22
        kee = self.ea / l * b.lambda33
        w2, v = eigh(kee, mee)  # V' M V = I
        mv = mee @ v
        dee = mv @ np.diag(2 * zeta * np.sqrt(np.maximum(w2, 0))) @ mv.T
        return 0.5 * (dee + dee.T)

    # --- horizontal momentum, vectorised over rows (closed form of row 1 of M) ------------------
    def horizontal_momentum(self, q, qd):
        """p_x = dT/dxdot_a = M11 xdot_a + M12 phidot + M13 thetadot + M14 qdot_e with
        M11 = m1+mw+m2+rho A L, M12 = r s (m2 + rho A (l + Lambda_1 q_e)),
        M13 = -c (m2 P_l + rho A (l^2/2 + l Lambda_2 q_e)), M14 = -s (m2 Psi_l + rho A l Lambda_2).
        Returns p_x and the sum of the magnitudes of its terms (the scale that cancels)."""
        b, mu, m2 = self.basis, self.mu, self.m2
        phi, th = q[:, 1], q[:, 2]
        qe, qed = q[:, 3:], qd[:, 3:]
        l = self.length(phi)
        s, c = np.sin(th), np.cos(th)
        l1q = qe @ b.lambda1 if self.n else 0 * l
        l2q = qe @ b.lambda2 if self.n else 0 * l
        pl = l + (qe @ b.psi_tip if self.n else 0 * l)
        t1 = self.m11 * qd[:, 0]
        t2 = self.r * s * (m2 + mu * (l + l1q)) * qd[:, 1]
        t3 = -c * (m2 * pl + mu * (0.5 * l * l + l * l2q)) * qd[:, 2]
        if self.n:
            m14 = -s[:, None] * (m2 * b.psi_tip[None, :] + mu * l[:, None] * b.lambda2[None, :])
            t4 = (m14 * qed).sum(axis=1)
        else:
            t4 = 0 * l
        return t1 + t2 + t3 + t4, np.abs(t1) + np.abs(t2) + np.abs(t3) + np.abs(t4)

    def horizontal_moment(self, q):
        """X = M11 x_a - sin(theta) (m2 P_l + rho A (l^2/2 + l Lambda_2 q_e)); dX/dt = p_x
        (Lambda_1 = Lambda_2), so X / M11 is the horizontal centre of mass."""
        b = self.basis
        l = self.length(q[:, 1])
        qe = q[:, 3:]
        pl = l + (qe @ b.psi_tip if self.n else 0 * l)
        l2q = qe @ b.lambda2 if self.n else 0 * l
        return self.m11 * q[:, 0] - np.sin(q[:, 2]) * (self.m2 * pl + self.mu * (0.5 * l * l + l * l2q))


# --------------------------------------------------------------------------------------------------
# Run data and the check log
# --------------------------------------------------------------------------------------------------
class CheckFailed(Exception):
    pass


class Log:
    def __init__(self, stem: str):
        self.stem = stem
        self.results: list[tuple[bool, str, str]] = []

    def _add(self, ok: bool, name: str, detail: str):
        self.results.append((ok, name, detail))
        print(f"{'ok  ' if ok else 'FAIL'} {self.stem}: {name}: {detail}", flush=True)

    def le(self, name: str, measured: float, bound: float, unit: str = ""):
        """Pass if |measured| <= bound; margin = bound / |measured|."""
        m = abs(float(measured))
        ok = bool(np.isfinite(m)) and m <= bound
        margin = (bound / m) if m > 0 else math.inf
        self._add(ok, name, f"|measured| = {m:.4g}{unit} <= bound {bound:.4g}{unit} "
                            f"(margin x{margin:.3g})")
        return ok

    def within(self, name: str, measured: float, lo: float, hi: float, unit: str = ""):
        ok = bool(np.isfinite(measured)) and lo <= measured <= hi
        self._add(ok, name, f"measured {measured:.6g}{unit} in [{lo:.6g}, {hi:.6g}]{unit}")
        return ok

    def true(self, name: str, cond: bool, detail: str):
        self._add(bool(cond), name, detail)
        return bool(cond)

    def info(self, name: str, detail: str):
        print(f"info {self.stem}: {name}: {detail}", flush=True)

    def failed(self):
        return [r for r in self.results if not r[0]]


class Run:
    def __init__(self, scenario: Path, out: Path, exit_code: int, log: Log):
        self.scenario, self.out, self.exit_code, self.log = scenario, out, exit_code, log
        self.stem = scenario.stem
        with open(scenario, "rb") as fh:
            self.toml = tomllib.load(fh)
        self.plant = dict(PLANT_DEFAULTS)
        self.plant.update({k: v for k, v in self.toml.get("plant", {}).items()
                           if k in PLANT_DEFAULTS})
        self.plant_extra = {k: v for k, v in self.toml.get("plant", {}).items()
                            if k not in PLANT_DEFAULTS}
        self.sim = dict(SIM_DEFAULTS)
        self.sim.update(self.toml.get("simulation", {}))
        self.output = dict(OUTPUT_DEFAULTS)
        self.output.update(self.toml.get("output", {}))
        self.crane = Crane(self.plant)
        # Cable damping D_ee as the scenario defines it (docs/scenarios.md): a matrix, or modal
        # with ratio zeta at free length l_zeta (default L), or none.
        n = self.plant["modes"]
        if "cable_damping_ratio" in self.plant_extra:
            self.dee = self.crane.modal_damping(float(self.plant_extra["cable_damping_ratio"]),
                                                float(self.plant_extra.get("cable_damping_length",
                                                                           self.crane.L)))
        elif "cable_damping" in self.plant_extra:
            self.dee = np.array(self.plant_extra["cable_damping"], dtype=float).reshape(n, n)
        else:
            self.dee = np.zeros((n, n))
        self.summary = json.loads((out / "summary.json").read_text())
        with open(out / "timeseries.csv", newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader)
            rows = [[float(x) for x in row] for row in reader]
        self.names, self.units = [], []
        for h in header:
            name, _, unit = h.partition(" [")
            self.names.append(name)
            self.units.append(unit.rstrip("]"))
        self.data = np.array(rows, dtype=float).reshape(len(rows), len(header))
        self.col = {n: self.data[:, i] for i, n in enumerate(self.names)}
        n = self.crane.n
        qn = ["x_a", "phi", "theta"] + [f"q_e{k}" for k in range(1, n + 1)]
        qdn = ["xdot_a", "phidot", "thetadot"] + [f"qdot_e{k}" for k in range(1, n + 1)]
        self.q = np.stack([self.col[c] for c in qn], axis=1)
        self.qd = np.stack([self.col[c] for c in qdn], axis=1)
        self.t = self.col["t"]
        # The tolerance each step's error test reads (module docstring).
        rtol = float(self.sim["rtol"])
        self.rtol = 0.1 * rtol ** (2.0 / 3.0) if self.sim["integrator"] == "radau5" else rtol
        self.steps = int(self.summary["steps"])

    def __getitem__(self, name):
        return self.col[name]

    def q0(self):
        """Initial q as the scenario defines it (hanging equilibrium + offset, or a state)."""
        ini = self.toml.get("initial", {})
        if ini.get("type", "hanging_equilibrium") == "state":
            return np.array(ini["q"], dtype=float)
        q = self.crane.equilibrium(float(ini.get("phi", 0.0)))
        return q + np.array(ini.get("q_offset", np.zeros_like(q)), dtype=float)

    def holding_torque(self):
        return self.crane.holding_torque(float(self.q0()[1]))

    def signal(self, key: str):
        """Input f or tau of the TOML as a function of t (constant, step, sine, table, holding)."""
        spec = self.toml.get("input", {}).get(key)
        terms = [] if spec is None else (spec if isinstance(spec, list) else [spec])
        hold = self.holding_torque() if key == "tau" else 0.0

        def value(t):
            t = np.asarray(t, dtype=float)
            v = np.zeros_like(t)
            for term in terms:
                kind = term["type"]
                if kind == "constant":
                    v = v + term["value"]
                elif kind == "step":
                    v = v + np.where(t < term["time"], term.get("before", 0.0), term["after"])
                elif kind == "sine":
                    v = v + term["amplitude"] * np.sin(2 * np.pi * term["frequency"] * t +
                                                       term.get("phase", 0.0)) + term.get("offset", 0.0)
                elif kind == "table":
                    v = v + np.interp(t, term["times"], term["values"])
                elif kind == "holding":
                    v = v + term.get("scale", 1.0) * hold
                else:
                    raise CheckFailed(f"input.{key}: unknown term type {kind}")
            return v

        knots = sorted({x for term in terms if term["type"] == "table" for x in term["times"]} |
                       {term["time"] for term in terms if term["type"] == "step"})
        return value, knots


# --------------------------------------------------------------------------------------------------
# Checks every scenario gets
# --------------------------------------------------------------------------------------------------
def zero_crossings(t, y):
    i = np.where(np.signbit(y[:-1]) != np.signbit(y[1:]))[0]
    i = i[y[i] != y[i + 1]]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def common_checks(run: Run, expected_status: str, log: Log):
    sm = run.summary
    # Exit code and status: 0 <=> finished, 1 <=> ended early with a status (docs/scenarios.md).
    want_exit = 0 if expected_status == "finished" else 1
    log.true("exit code", run.exit_code == want_exit,
             f"exit {run.exit_code}, expected {want_exit}")
    log.true("status", sm["status"] == expected_status,
             f"status '{sm['status']}' (expected '{expected_status}'); reason: {sm['reason']}")

    # The plant the checks use is the plant the CLI used.
    bad = [k for k, v in run.plant.items()
           if not math.isclose(float(sm["plant"][k]), float(v), rel_tol=1e-15, abs_tol=0.0)]
    bad += [k for k in ("cable_damping_ratio", "cable_damping_length") if k in run.plant_extra and
            not math.isclose(float(sm["plant"].get(k, math.nan)), float(run.plant_extra[k]),
                             rel_tol=1e-15)]
    log.true("plant parameters (TOML + documented defaults == summary.json)", not bad,
             "all agree" if not bad else f"differ: {bad}")

    # Columns: the documented names and units, and no NaN/inf anywhere.
    n = run.crane.n
    units = dict(COLUMN_UNITS)
    units.update({f"q_e{k}": "m" for k in range(1, n + 1)})
    units.update({f"qdot_e{k}": "m/s" for k in range(1, n + 1)})
    closed = "controller" in run.toml
    if closed:  # the trajectory and the passivity bookkeeping (docs/scenarios.md)
        units.update({"rho_d_x": "m", "rho_d_y": "m", "rhodot_d_x": "m/s", "rhodot_d_y": "m/s",
                      "supply": "J", "storage": "J", "effort_f": "N^2 s", "effort_tau": "N^2 m^2 s"})
    got = dict(zip(run.names, run.units))
    wrong = [f"{k} [{got.get(k)}] (want [{u}])" for k, u in units.items() if got.get(k) != u]
    # Open loop: exactly the documented columns; closed loop: those plus the law's own.
    log.true("columns and units", not wrong and (closed or len(run.names) == len(units)) and
             len(set(run.names)) == len(run.names),
             f"{len(run.names)} columns" + ("" if not wrong else f"; wrong/missing: {wrong}") +
             ("" if len(set(run.names)) == len(run.names) else "; duplicate names"))
    log.true("no NaN/inf in timeseries.csv", bool(np.isfinite(run.data).all()),
             f"{run.data.shape[0]} rows x {run.data.shape[1]} columns")
    log.true("samples == rows", sm["samples"] == len(run.t),
             f"summary samples {sm['samples']}, rows {len(run.t)}")

    # Rows at multiples of [output].interval: row i at t = i dt (the simulator samples the dense
    # output at next_sample * dt), except a last row at final_time when the run ends between
    # samples. 1e-12 relative is round-off of i * dt.
    dt = float(run.output["interval"])
    t = run.t
    tf = float(sm["final_time"])
    idx = np.arange(len(t))
    on_grid = np.abs(t - idx * dt) <= 1e-12 * np.maximum(1.0, t)
    last_ok = on_grid[-1] or abs(t[-1] - tf) <= 1e-12 * max(1.0, tf)
    n_grid = int(math.floor(tf / dt * (1 + 1e-12))) + 1
    log.true("rows at multiples of output.interval", bool(on_grid[:-1].all()) and last_ok and
             len(t) in (n_grid, n_grid + 1),
             f"{len(t)} rows, dt = {dt} s, last row t = {t[-1]:.12g} s, final_time = {tf:.12g} s; "
             f"first off-grid row: {int(np.argmin(on_grid[:-1])) if not on_grid[:-1].all() else None}")
    if sm["status"] == "finished":
        log.le("last row at duration", t[-1] - float(run.sim["duration"]), 1e-12 * max(1.0, t[-1]), " s")

    # The energy columns are the energies of this file's own model: kinetic 1/2 qdot' M qdot with M
    # from the kinematics, potential V (elastic + gravity), at every row. Both are evaluated from
    # the same 17-digit states, so they agree to round-off: 1e-11 of the energy's magnitude.
    cr = run.crane
    ke = np.array([0.5 * qd @ cr.mass_matrix(q) @ qd for q, qd in zip(run.q, run.qd)])
    pe = np.array([cr.potential(q) for q in run.q])
    emag = max(np.max(np.abs(run["kinetic_energy"])), np.max(np.abs(run["potential_energy"])), 1.0)
    log.le("kinetic_energy == own 1/2 qdot' M qdot, every row", np.max(np.abs(ke - run["kinetic_energy"])),
           1e-11 * emag, " J")
    log.le("potential_energy == own V, every row", np.max(np.abs(pe - run["potential_energy"])),
           1e-11 * emag, " J")

    # Energy balance E(t) - E(0) - W_in(t) + W_diss(t) = 0 at every row. Scale: the terms that
    # cancel, independent of the gravity datum: max kinetic energy + max |V(t) - V(0)| +
    # max |W_in| + max |W_diss|. Tolerance: integration_slack(steps) of that scale.
    e, win, wd = run["energy"], run["work_in"], run["dissipated"]
    res = e - e[0] - win + wd
    scale = (np.max(np.abs(run["kinetic_energy"])) +
             np.max(np.abs(run["potential_energy"] - run["potential_energy"][0])) +
             np.max(np.abs(win)) + np.max(np.abs(wd)))
    tol = integration_slack(run.steps, run.rtol) * scale
    log.le(f"energy balance residual, every row (scale {scale:.4g} J, sqrt({run.steps}) rtol)",
           np.max(np.abs(res)), tol, " J")
    log.le("summary energy_balance.residual == last row", sm["energy_balance"]["residual"] - res[-1],
           1e-9 * scale + 1e-12, " J")
    # E = kinetic + potential as written.
    log.le("energy == kinetic + potential", np.max(np.abs(e - run["kinetic_energy"] -
                                                        run["potential_energy"])),
           1e-12 * max(1.0, np.max(np.abs(e))), " J")

    # Horizontal momentum balance: x_a is cyclic (T and V do not depend on it), so
    # d p_x / dt = f, i.e. p_x(t) = p_x(0) + int_0^t f. f is piecewise linear in every scenario
    # with knots on the sample grid, so the trapezoid rule over the rows is exact for it.
    p, pscale = run.crane.horizontal_momentum(run.q, run.qd)
    impulse = np.concatenate([[0.0], np.cumsum(0.5 * (run["f"][1:] + run["f"][:-1]) * np.diff(t))])
    ptol = integration_slack(run.steps, run.rtol) * max(np.max(pscale), np.max(np.abs(impulse))) + 1e-12
    if closed:
        ctl = run.toml["controller"]
        if ctl.get("mode", "continuous") == "sampled":
            # The held input jumps between rows: the trapezoid over rows does not integrate it.
            log.info("horizontal momentum", "not checked: sampled input jumps between rows")
            return None
        # A feedback force is smooth but not piecewise linear: add the trapezoid rule's own error
        # bound, T dt^2 max|f''| / 12, with f'' from second differences of the rows.
        f = run["f"]
        fpp = np.max(np.abs(np.diff(f, 2))) / dt ** 2 if len(f) > 2 else 0.0
        ptol += (t[-1] - t[0]) * dt ** 2 * fpp / 12
    log.le("horizontal momentum p_x(t) - p_x(0) - int f dt, every row", np.max(np.abs(p - p[0] - impulse)),
           ptol, " kg m/s")
    return p, pscale, ptol


# --------------------------------------------------------------------------------------------------
# Per-scenario checks
# --------------------------------------------------------------------------------------------------
def sway_frequency(run: Run, periods: int = 3):
    """Sway frequency from the zero crossings of theta over the first `periods` periods, and the
    mean hoist length over that window."""
    tc = zero_crossings(run.t, run["theta"])
    if len(tc) < 2 * periods + 1:
        raise CheckFailed(f"only {len(tc)} zero crossings of theta")
    t0, t1 = tc[0], tc[2 * periods]
    w = 2 * math.pi * periods / (t1 - t0)
    win = (run.t >= t0) & (run.t <= t1)
    return w, float(np.mean(run["hoist_length"][win])), (t0, t1)


def check_rigid_free_swing(run: Run, log: Log):
    cr = run.crane
    m1, mw, m2, mu, g = cr.m1, cr.mw, cr.m2, cr.mu, cr.g
    q0 = run.q0()
    th0 = abs(q0[2])
    p, pscale, ptol = run.momentum
    # x_a cyclic and f = 0: p_x conserved at its initial value, 0 (released at rest).
    log.le("p_x(0) = 0 (released at rest)", p[0], 1e-12, " kg m/s")
    log.le("p_x(t) stays at 0 (tolerance sqrt(steps) rtol x max sum of |M1j qdot_j|)",
           np.max(np.abs(p)), ptol, " kg m/s")

    # Sway frequency at the start vs the linear cart-pendulum value with a massless cable,
    # w_lin = sqrt(g / l (1 + m2 / (m1 + mw))), evaluated at the mean hoist length over the
    # measuring window (the cable pays out during it). Neglected, each computed:
    #  - the cable: the span (rho A l = 0.06 kg) is negligible next to m2, but the cable wound on
    #    the drum rides on the trolley (rho A (L - l) = 0.31 kg next to m1 + mw = 25 kg), and
    #    w^2 ~ (1 + m2 / m_trolley) is sensitive to the trolley side: delta_cable is the relative
    #    change of the linear frequency computed from the full rigid M and K at theta = 0,
    #    w^2 = g (m2 l + rho A l^2 / 2) / (M33 - M13^2 / M11);
    #  - amplitude: the light trolley swings about the nearly fixed payload while the light,
    #    torque-held winch keeps the tension ~ m2 g, so the restoring force is m2 g sin(theta) of
    #    a displacement l tan(theta): softening with w = w0 (1 - 3 theta0^2 / 16).
    w, lbar, (ta, tb) = sway_frequency(run)
    w_lin = math.sqrt(g / lbar * (1 + m2 / (m1 + mw)))
    m13 = m2 * lbar + mu * lbar ** 2 / 2
    m33 = m2 * lbar ** 2 + mu * lbar ** 3 / 3
    w_cable = math.sqrt(g * m13 / (m33 - m13 ** 2 / cr.m11))
    d_cable = w_cable / w_lin - 1
    d_amp = -3 * th0 ** 2 / 16
    # 0.2 %: what the corrected estimate still neglects (the winch's 2w motion, second order in
    # theta0; the drift of l within the window, second order in its 0.6 % change; the crossing
    # interpolation on the 0.01 s grid, whose error vanishes for a sinusoid at its zero).
    rest = 2e-3
    log.info("sway frequency", f"w = {w:.6g} rad/s from crossings in [{ta:.3f}, {tb:.3f}] s, "
             f"mean l = {lbar:.5g} m; w_lin = {w_lin:.6g}, delta_cable = {d_cable:+.4%}, "
             f"delta_amplitude = {d_amp:+.4%}")
    log.le("sway frequency vs linear cart-pendulum sqrt(g/l (1 + m2/(m1+mw))) "
           "(tol |delta_cable| + |delta_amp| + 0.2%)", w / w_lin - 1,
           abs(d_cable) + abs(d_amp) + rest)
    log.le("sway frequency vs the same with cable and amplitude corrections (tol 0.2%)",
           w / (w_cable * (1 + d_amp)) - 1, rest)
    w_l0 = math.sqrt(g / float(run["hoist_length"][0]) * (1 + m2 / (m1 + mw)))
    log.info("sway frequency vs w_lin at the initial l", f"{w / w_l0 - 1:+.3%} (includes the payout "
             f"during the window)")

    # The cable is paid out. The holding torque balances the weight only while the cable hangs
    # vertically. While the payload swings, the free winch keeps the cable tension at about its
    # torque / r ~ m2 g (the mean tension exceeds the weight only by the winch's inertia force),
    # but the tension's vertical component T cos(theta) averages m2 g (1 - theta0^2 / 4) < m2 g:
    # the payload sinks and pulls cable off the drum, with mean acceleration
    #   l_ddot ~ m2 g theta0^2 / 4 / (m2 + mw / 2 + rho A L)   (mass of the winch/payload mode).
    # (With a heavy trolley, i.e. a fixed pivot, the classical mean pendulum tension
    # m2 g (1 + theta0^2 / 4) exceeds torque / r and pays cable out directly. Here
    # m2 / (m1 + mw) = 20: the trolley is light, the payload nearly fixed, and the mean tension
    # exceeds the weight only slightly, by the drum side's inertia force, checked below.)
    l = run["hoist_length"]
    log.true("cable paid out (l increases)", l[-1] > l[0] + 0.01,
             f"l: {l[0]:.6g} m -> {l[-1]:.6g} m")
    T, th = run["tension_payload"], run["theta"]
    wnd = run.t <= tb  # from the release to the end of the 3 measured periods
    per = (run.t >= ta) & (run.t < tb)  # exactly 3 sway periods, for means
    mean_t = float(np.mean(T[per])) / (m2 * g) - 1
    mean_tv = float(np.mean(T[per] * np.cos(th[per]))) / (m2 * g) - 1
    log.info("mean payload tension over the window", f"T/(m2 g) - 1 = {mean_t:+.3e}, "
             f"T cos(theta)/(m2 g) - 1 = {mean_tv:+.3e} (theta0^2/4 = {th0 ** 2 / 4:.3e})")
    # The mean tension exceeds the weight by the inertia force of the drum side of the
    # winch/payload mode, (mw/2 + rho A (L - l)) l_ddot (tol 50 %: the mean over exactly 3 sway
    # periods of a tension rippling by ~theta0^2 m2 g at 2 w, sampled at 0.01 s, is left with a
    # fraction of that ripple comparable to this 5e-5 effect).
    acc = 2 * np.polyfit(run.t[wnd], l[wnd], 2)[0]  # early payout acceleration
    pred_t = (mw / 2 + mu * (cr.L - lbar)) * acc / (m2 * g)
    log.within("mean tension / weight - 1 over the window, / winch inertia prediction "
               f"{pred_t:.3e}", mean_t / pred_t, 0.5, 1.5)
    # Vertical component short of the weight by theta0^2/4 (tolerance 20 %: theta's amplitude
    # drops as l grows within the window and the payload itself moves a little).
    log.within("mean vertical tension deficit / (theta0^2/4)", -mean_tv / (th0 ** 2 / 4), 0.8, 1.2)
    # Early payout acceleration vs the estimate (10 %: fit window of 3 periods in which theta0^2
    # drops by ~1.5 Delta l / l ~ 3 %, plus the payload's own horizontal motion, ~5 % of the
    # trolley's, that the estimate neglects).
    acc_est = m2 * g * th0 ** 2 / 4 / (m2 + mw / 2 + mu * cr.L)
    log.le("early payout acceleration vs m2 g theta0^2/4 / (m2 + mw/2 + rho A L), relative "
           "(tol 10%)", acc / acc_est - 1, 0.10)


def check_held_n2(run: Run, log: Log):
    cr = run.crane
    b = cr.basis
    # Lambda_1 = Lambda_2 = [2/pi, 2/pi] for N = 2 (closed form: int_0^1 sin(k pi xi / 2) =
    # 2 (1 - cos(k pi / 2)) / (k pi)), from this file's quadrature of ritz_basis.h's definitions.
    ref = np.full(2, 2 / math.pi)
    log.le("own quadrature: Lambda_1 = [2/pi, 2/pi]", np.max(np.abs(b.lambda1 - ref)), 1e-13)
    log.le("own quadrature: Lambda_2 = [2/pi, 2/pi]", np.max(np.abs(b.lambda2 - ref)), 1e-13)
    log.le("own quadrature: Psi_l = [1, 0]", np.max(np.abs(b.psi_tip - [1.0, 0.0])), 0.0)
    # The closed-form row 1 of M (used for p_x) against the M rebuilt from the kinematics by
    # quadrature, at a generic state of this run.
    i = len(run.t) // 3
    mq = cr.mass_matrix(run.q[i])
    row = mq[0] @ run.qd[i]
    p_i, s_i = cr.horizontal_momentum(run.q[i:i + 1], run.qd[i:i + 1])
    log.le("closed-form p_x == (M from kinematics) row 1 . qdot", row - p_i[0], 1e-12 * s_i[0],
           " kg m/s")

    p, pscale, ptol = run.momentum
    log.le("p_x(0) = 0 (released at rest)", p[0], 1e-12, " kg m/s")
    log.le("p_x(t) stays at 0 (tolerance sqrt(steps) rtol x max sum of |M1j qdot_j|)",
           np.max(np.abs(p)), ptol, " kg m/s")

    # The initial q_e is the Ritz static stretch (hanging equilibrium), computed here.
    l = run["hoist_length"]
    qs0 = cr.static_stretch(float(l[0]))
    log.le("q_e(0) == own Ritz static stretch (relative)",
           np.max(np.abs(run.q[0, 3:] - qs0)) / np.max(np.abs(qs0)), 1e-12)
    # The axial coordinates stay near the static stretch at the current free length. The axial
    # mode of the (winch, cable, payload) chain (tens of rad/s) is far above the sway's tension
    # ripple (2 w_sway), so q_e follows the load quasi-statically; the load deviates from the
    # weight by O(theta0^2) (cos(theta) and the swing's accelerations), so 2 theta0^2 bounds the
    # relative deviation.
    th0 = abs(run.q0()[2])
    qs = np.array([cr.static_stretch(float(li)) for li in l])
    dev = np.linalg.norm(run.q[:, 3:] - qs, axis=1) / np.linalg.norm(qs, axis=1)
    ripple = np.max(np.abs(run["tension_payload"] / (cr.m2 * cr.g) - 1))
    log.info("payload tension ripple", f"max |T/(m2 g) - 1| = {ripple:.3e}")
    log.le("|q_e - q_static(l)| / |q_static(l)|, every row (tol 2 theta0^2)", np.max(dev),
           2 * th0 ** 2)
    log.true("cable paid out (l increases; as in rigid_free_swing)", l[-1] > l[0] + 0.01,
             f"l: {l[0]:.6g} m -> {l[-1]:.6g} m")


def linearised_chain(cr: Crane, phi: float, dee):
    """Eigenvalues of the (phi, q_e) subsystem about the hanging equilibrium at phi, trolley and
    theta at 0 (they decouple at theta = 0: M12 = M14 = M23 = 0), with the winch torque constant
    (holding): M from the kinematics (Crane.mass_matrix), K the Hessian of V - tau phi
    (Crane.stiffness_phi_qe), D = diag(0, D_ee) (or none)."""
    q = cr.equilibrium(phi)
    idx = [1] + list(range(3, 3 + cr.n))
    m = cr.mass_matrix(q)[np.ix_(idx, idx)]
    nd = len(idx)
    k = cr.stiffness_phi_qe(phi)
    d = np.zeros((nd, nd))
    if dee is not None:
        d[1:, 1:] = dee
    a_mat = np.block([[np.zeros((nd, nd)), np.eye(nd)],
                      [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    return eigvals(a_mat), m, k


def check_axial_vibration(run: Run, log: Log):
    cr = run.crane
    phi0 = float(run.q0()[1])
    l, y, t = run["hoist_length"], run["payload_y"], run.t
    # Holding torque applied == own dV/dphi at the static stretch.
    tau_h = run.holding_torque()
    log.le("applied torque == own holding torque (relative)", np.max(np.abs(run["tau"] / tau_h - 1)), 1e-12)

    # --- settling: the stretch at the end vs the static stretch at the final free length.
    # The stretch is payload_y - l (the payload's depth below the drum end of the span). The winch
    # is free, so the hanging equilibrium is neutral along the winch/payload rigid mode (constant
    # holding torque; l drifts, see below): compare at the final l.
    lf = float(l[-1])
    s_end = float(y[-1] - lf)
    u_exact = cr.continuum_stretch(lf)
    u_ritz = float(cr.basis.psi_tip @ cr.static_stretch(lf))
    ritz_err = u_ritz / u_exact - 1
    log.info("static stretch at final l", f"l = {lf:.6g} m; payload stretch {s_end:.8g} m; "
             f"continuum u(l) = {u_exact:.8g} m; Ritz N={cr.n} {u_ritz:.8g} m "
             f"(Ritz/continuum - 1 = {ritz_err:+.4%})")
    # 0.1 % for the settling: the slowest oscillatory mode (the chain mode, decay rate from the
    # linearisation below, ~10 1/s) has decayed by exp(-sigma t_end) ~ 1e-80; what remains is
    # the slow drift of l (quasi-static), far below 0.1 %.
    settle = 1e-3
    log.le(f"final stretch vs continuum u(l) (tol |Ritz N={cr.n} error| + 0.1%)",
           s_end / u_exact - 1, abs(ritz_err) + settle)
    log.le("final stretch vs own Ritz static stretch (tol 0.1%)", s_end / u_ritz - 1, settle)
    ke_end = float(run["kinetic_energy"][-1])
    drop = 0.5 * cr.m2 * cr.g * u_ritz  # energy released into motion by the drop onto the cable
    log.le("kinetic energy at the end / drop energy m2 g u / 2 (settled: tol 1e-3)", ke_end / drop, 1e-3)

    # --- early oscillation of the payload's vertical motion.
    lam, m, k = linearised_chain(cr, phi0, run.dee)
    # K (analytic Hessian) against central differences of the own potential V - tau phi.
    q_eq = cr.equilibrium(phi0)
    idx = [1] + list(range(3, 3 + cr.n))
    hs = np.array([1e-3] + [1e-5] * cr.n)

    def vt(dx):
        qq = q_eq.copy()
        qq[idx] += dx
        return cr.potential(qq) - tau_h * qq[1]

    e = np.eye(len(idx)) * hs
    kfd = np.array([[(vt(e[a] + e[c]) - vt(e[a] - e[c]) - vt(e[c] - e[a]) + vt(-e[a] - e[c])) /
                     (4 * hs[a] * hs[c]) for c in range(len(idx))] for a in range(len(idx))])
    log.le("own K (analytic) vs central differences of own V (relative to max |K|)",
           np.max(np.abs(kfd - k)) / np.max(np.abs(k)), 1e-6)
    osc = lam[lam.imag > 1e-6]
    low = osc[np.argmin(osc.imag)]  # first oscillatory mode: (winch, cable, payload) chain
    w_d, sigma = float(low.imag), float(-low.real)
    lam0, _, _ = linearised_chain(cr, phi0, None)
    w_chain = float(np.min(lam0.imag[lam0.imag > 1e-6]))
    l0 = float(cr.length(phi0))
    b = cr.basis
    # Held cable (winch fixed): mass on spring sqrt(E A / (l m2)) with the cable's mass
    # (Rayleigh: m2 + rho A l / 3), and the Ritz value of the same held cable.
    w_held = math.sqrt(cr.ea / (l0 * (cr.m2 + cr.mu * l0 / 3)))
    mee = cr.m2 * np.outer(b.psi_tip, b.psi_tip) + cr.mu * l0 * b.lambda22
    w_held_ritz = float(np.sqrt(eigh(cr.ea / l0 * b.lambda33, mee, eigvals_only=True)[0]))
    # Two-mass estimate of the chain: the drum (mw/2 + wound cable, referred to the cable) and m2
    # on the cable spring: w^2 = E A / l (1 / m_w + 1 / m2).
    m_w = cr.mw / 2 + cr.mu * (cr.L - l0)
    w_two = math.sqrt(cr.ea / l0 * (1 / m_w + 1 / cr.m2))
    log.info("axial modes", f"held cable: {w_held:.5g} rad/s (continuum, cable mass by Rayleigh), "
             f"{w_held_ritz:.5g} (Ritz); free winch (winch, cable, payload) chain: linearised "
             f"{w_chain:.5g} rad/s undamped, {w_d:.5g} rad/s damped with decay {sigma:.4g} 1/s; "
             f"two-mass estimate {w_two:.5g} rad/s; rigid-mode eigenvalues "
             f"{np.sort(lam[np.abs(lam.imag) <= 1e-6].real)}")

    # Measure: least-squares fit of a cubic (the rigid-mode drift) plus a damped cosine to
    # payload_y over the first 4 periods; start from the FFT peak of the detrended signal.
    win = t <= 4 * 2 * math.pi / w_d
    tw, yw = t[win], y[win]
    if len(tw) < 40:
        raise CheckFailed("too few samples in the first 4 periods of the chain mode")
    det = yw - np.polyval(np.polyfit(tw, yw, 3), tw)
    nfft = 1 << 16
    spec = np.abs(np.fft.rfft(det * np.hanning(len(det)), n=nfft))
    w_fft = 2 * math.pi * np.fft.rfftfreq(nfft, tw[1] - tw[0])[np.argmax(spec[1:]) + 1]
    f = lambda tt, a0, a1, a2, a3, A, s, om, ph: (a0 + a1 * tt + a2 * tt ** 2 + a3 * tt ** 3 +
                                                 A * np.exp(-s * tt) * np.cos(om * tt + ph))
    amp0 = float(np.max(np.abs(det)))
    popt, _ = curve_fit(f, tw, yw, p0=[yw[0], 0, 0, 0, amp0, 1.0, w_fft, 0.0], maxfev=50000)
    w_meas, s_meas = abs(popt[6]), popt[5]
    fit_rms = float(np.std(yw - f(tw, *popt)))
    log.info("payload vertical oscillation", f"FFT peak {w_fft:.5g} rad/s; fit w = {w_meas:.5g} "
             f"rad/s, decay {s_meas:.4g} 1/s, amplitude {abs(popt[4]):.3g} m, fit rms {fit_rms:.2g} m")
    # Tolerance: the drop starts from the unstretched cable, so the oscillation's amplitude is
    # the whole static stretch; the model's nonlinear terms (l-dependence of the elastic energy
    # E A q' Lambda_33 q / (2 l), the winch/cable coupling linear in q_e) are of relative size
    # u / l (the static strain), which bounds the shift from the linearised frequency; + 0.5 %
    # for the fit over 4 heavily damped periods.
    strain = u_ritz / l0
    log.le(f"payload oscillation frequency vs linearised chain mode {w_d:.5g} rad/s (tol u/l + 0.5%)",
           w_meas / w_d - 1, strain + 5e-3)
    log.le("payload oscillation decay rate vs linearised chain mode (tol 2 (u/l) + 2%)",
           s_meas / sigma - 1, 2 * strain + 0.02)
    # The held-cable frequency does not apply: the free winch (m_w = mw/2 + wound cable, 10 kg
    # referred to the cable, against m2 = 500 kg) makes the first elastic mode the chain mode,
    # sqrt(1 + m2 / m_w) ~ 7 times the held value. Check the ratio is what the two-mass picture
    # says (tol 5 %: the two-mass estimate lumps the cable and ignores the Ritz stiffening, ~1 %).
    log.info("held-cable mode vs measured", f"measured / held = {w_meas / w_held:.4g}; "
             f"sqrt(1 + m2/m_w) = {math.sqrt(1 + cr.m2 / m_w):.4g}")
    log.le("measured / held-cable frequency vs sqrt(1 + m2 / m_w) (free winch; tol 5%)",
           (w_meas / w_held) / math.sqrt(1 + cr.m2 / m_w) - 1, 0.05)

    # --- tension never negative beyond round-off: tensions are differences of forces of size
    # m2 g; 1e-9 of that (the simulator's own allowance) is far above double round-off.
    tmin = float(min(np.min(run["tension_winch"]), np.min(run["tension_payload"])))
    log.true("tension >= -1e-9 m2 g at every row", tmin >= -1e-9 * cr.g * (cr.m2 + cr.mu * cr.L),
             f"min tension {tmin:.6g} N")


def m22_of(cr: Crane) -> float:
    """M22 at theta = 0, q_e = 0: r^2 (mw/2 + m2 + rho A L) (drum, payload and cable all move with
    r phidot)."""
    return cr.r ** 2 * (cr.mw / 2 + cr.m2 + cr.mu * cr.L) + cr.jm


def check_hoisting(run: Run, log: Log):
    cr = run.crane
    t, l = run.t, run["hoist_length"]
    tau_fn, tau_knots = run.signal("tau")
    f_fn, f_knots = run.signal("f")
    tau_h = run.holding_torque()
    # The torque column is the TOML's inputs (own evaluation, own holding torque).
    log.le("tau column == TOML inputs (relative to holding torque)",
           np.max(np.abs(run["tau"] - tau_fn(t))) / tau_h, 1e-12)
    log.le("f column == TOML inputs", np.max(np.abs(run["f"] - f_fn(t))), 1e-9 * max(1.0, np.max(np.abs(run["f"]))), " N")

    # --- lift: while the torque exceeds the holding torque the payload rises.
    dense = np.linspace(0, float(run.sim["duration"]), 200001)
    extra = tau_fn(dense) - tau_h
    above = dense[extra > 1e-9 * tau_h]
    t_lift = float(above[-1]) if len(above) else 0.0
    log.true("torque exceeds the holding torque for a while", t_lift > 0, f"until t = {t_lift:.4g} s")
    if not (t_lift > 0 and run.summary["final_time"] >= t_lift):
        log.true("run reaches the end of the lift", False,
                 f"final_time {run.summary['final_time']:.4g} s < {t_lift:.4g} s")
    else:
        lift = t <= t_lift
        y = run["payload_y"]  # depth below the trolley (a2 down): rising = decreasing
        log.true("payload rises while the torque exceeds holding (payload_y decreases)",
                 bool(np.all(np.diff(y[lift]) < 0)),
                 f"payload_y: {y[0]:.5g} m -> {np.interp(t_lift, t, y):.5g} m at t = {t_lift:.4g} s")
        log.true("hoist length decreases while the torque exceeds holding",
                 bool(np.all(np.diff(l[lift]) < 0)),
                 f"l: {l[0]:.5g} m -> {np.interp(t_lift, t, l):.5g} m")
        # Plausible amount. Rigid estimate with the extra torque only (theta = 0):
        #   M22 phi_dd = tau(t) - tau_hold,  M22 = r^2 (mw/2 + m2 + rho A L)  (winch + payload mode).
        # The trolley's force tilts the cable; the tension's vertical component then falls short
        # of the weight by m2 g (1 - cos theta), taken from the net lift force (tau - tau_hold)/r:
        # at most a fraction tilt = m2 g r (1 - cos theta_max) / max(tau - tau_hold) of the lift
        # is lost. The payload's height change is then in [1 - tilt - 2 %, 1 + 2 %] of the
        # estimate (2 %: the stretch's change with l and the cable weight reeled in). The hoist
        # length also carries the geometry l = depth / cos(theta): a tilted cable is longer by
        # depth (1 / cos(theta) - 1) for the same depth, so its band's lower end drops by that over
        # the estimate.
        sol = solve_ivp(lambda tt, x: [x[1], (tau_fn(tt) - tau_h) / m22_of(cr)], [0, t_lift],
                        [0.0, 0.0], rtol=1e-10, atol=1e-12, max_step=0.01)
        d_est = -cr.r * sol.y[0, -1]
        th_max = float(np.max(np.abs(run["theta"][lift])))
        tilt = cr.m2 * cr.g * cr.r * (1 - math.cos(th_max)) / float(np.max(extra))
        dy = float(np.interp(t_lift, t, y) - y[0])
        depth = float(np.interp(t_lift, t, y))
        geom = depth * (1 / math.cos(th_max) - 1) / abs(d_est)
        dl = float(np.interp(t_lift, t, l) - l[0])
        log.info("lift", f"rigid estimate {d_est:.5g} m over [0, {t_lift:.4g}] s; theta_max "
                 f"{th_max:.3g} rad: tilt loss <= {tilt:.2%}, geometry {geom:.2%}")
        log.within("payload height change over the lift / rigid estimate", dy / d_est,
                   1 - tilt - 0.02, 1.02)
        log.within("hoist length change over the lift / rigid estimate", dl / d_est,
                   1 - tilt - geom - 0.02, 1.02)

    # --- after the manoeuvre (the description): the payload swings on a free winch at the holding
    # torque, and a swinging payload pays cable out (mean acceleration ~ g theta^2 / 4, see
    # rigid_free_swing), so it sinks back: it is no longer at rest and below its highest point.
    y = run["payload_y"]
    vy = run["payload_vy"]
    rise = float(y[0] - y[-1])
    sink = float(y[-1] - np.min(y))
    log.true("payload sinks back after its highest point (cable paid out by the swing)",
             sink > 0.0 and vy[-1] > 0.0,
             f"y(end) - min y = {sink:.4g} m, payload_vy(end) = {vy[-1]:.4g} m/s (+ = sinking)")
    th_end = float(np.max(np.abs(run["theta"][t >= t[-1] - 2.0])))
    log.info("payload at the end", f"rise {rise:.4g} m, payload_vy = {vy[-1]:.4g} m/s (+ = sinking), "
             f"sway amplitude over the last 2 s {th_end:.3g} rad: payout acceleration "
             f"g theta^2/4 = {cr.g * th_end ** 2 / 4:.3g} m/s^2")

    # --- trolley: moves +x and ends near rest. The impulse of f is zero, so the horizontal
    # momentum returns to 0 after the last force knot (momentum balance: common checks); the
    # centre of mass X / M11, X = M11 x_a - sin(theta)(m2 P_l + rho A (l^2/2 + l Lambda_2 q_e)),
    # then rests at int int f / M11 > 0. The trolley itself then only swings against the payload:
    # its velocity averaged over one sway period is ~0.
    t_f_end = max(f_knots) if f_knots else 0.0
    tf = float(run.summary["final_time"])
    ok_time = log.true("run reaches the end of the trolley manoeuvre",
                       tf >= t_f_end + 1.0, f"final_time {tf:.4g} s, last force knot {t_f_end:.4g} s "
                       f"(+1 s to judge the rest)")
    xcm = cr.horizontal_moment(run.q) / cr.m11
    f = run["f"]
    imp = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
    # second integral of f: exact by trapezoid on the first integral (f piecewise linear).
    imp2 = np.concatenate([[0.0], np.cumsum(0.5 * (imp[1:] + imp[:-1]) * np.diff(t))])
    # (the trapezoid rule on the first integral, quadratic between knots, errs by dt^3 f' / 12 per
    # step; bound it with the step's max |f'|)
    fp = np.max(np.abs(np.diff(f) / np.diff(t))) if len(t) > 1 else 0.0
    dt = float(run.output["interval"])
    quad_err = t[-1] * dt ** 2 * fp / 12
    p, pscale, ptol = run.momentum
    log.le("centre of mass X/M11 - x_cm(0) - int int f / M11, every row",
           np.max(np.abs(xcm - xcm[0] - imp2 / cr.m11)),
           (ptol * t[-1] + quad_err) / cr.m11 + 1e-12, " m")
    log.true("trolley moves in +x", run["x_a"][-1] > 0.1 and xcm[-1] - xcm[0] > 0.1,
             f"x_a(end) = {run['x_a'][-1]:.4g} m, centre of mass moved {xcm[-1] - xcm[0]:.4g} m")
    if ok_time:
        after = t >= t_f_end
        log.le("p_x after the manoeuvre (zero impulse)", np.max(np.abs(p[after])), ptol, " kg m/s")
        lend = float(l[-1])
        w_sway = math.sqrt(cr.g / lend * (1 + cr.m2 / (cr.m1 + cr.mw)))
        period = 2 * math.pi / w_sway
        last = t >= t[-1] - period
        vmean = (run["x_a"][-1] - np.interp(t[-1] - period, t, run["x_a"])) / period
        vpeak = float(np.max(np.abs(run["xdot_a"])))
        # 2 % of the peak trolley speed: the sway period is the linear estimate (amplitude and
        # cable corrections ~1 %, see rigid_free_swing), so the mean over it retains ~1 % of the
        # swing velocity.
        log.le("trolley velocity averaged over the last sway period / peak trolley speed (tol 2%)",
               vmean / vpeak, 0.02)
        log.info("trolley at the end", f"x_a = {run['x_a'][-1]:.4g} m, xdot_a = {run['xdot_a'][-1]:.4g} "
                 f"m/s (swinging against the payload, theta amplitude "
                 f"{np.max(np.abs(run['theta'][last])):.3g} rad)")

    # --- the inputs do work: the torque lifts (W > 0) and the energy gained is the work
    # (energy balance: common checks).
    win = run["work_in"]
    log.true("inputs do positive work", win[-1] > 0, f"W_in(end) = {win[-1]:.6g} J")
    e = run["energy"]
    log.info("energy", f"E(end) - E(0) = {e[-1] - e[0]:.6g} J, W_in = {win[-1]:.6g} J, "
             f"W_diss = {run['dissipated'][-1]:.6g} J")


def check_free_fall(run: Run, log: Log):
    cr = run.crane
    sm = run.summary
    log.true("reason mentions the drum", "drum" in sm["reason"], f"reason: {sm['reason']}")
    # No torque, theta = 0 and x_a = 0 stay exactly (symmetry: nothing pushes sideways).
    log.le("theta and x_a stay 0", max(np.max(np.abs(run["theta"])), np.max(np.abs(run["x_a"]))), 0.0)
    # Rigid winch equation with theta = 0 and no torque (N = 0):
    #   M22 phi_dd = -g r (m2 + rho A l),  M22 = r^2 (mw/2 + m2 + rho A L),  l = L - r phi.
    m22 = cr.r ** 2 * (cr.mw / 2 + cr.m2 + cr.mu * cr.L)
    phi0 = float(run.q0()[1])
    rhs = lambda tt, x: [x[1], -cr.g * cr.r * (cr.m2 + cr.mu * (cr.L - cr.r * x[0])) / m22]
    ev = lambda tt, x: x[0]
    ev.terminal, ev.direction = True, -1
    sol = solve_ivp(rhs, [0, float(run.sim["duration"])], [phi0, 0.0], method="DOP853",
                    rtol=1e-13, atol=1e-14, events=ev, dense_output=True)
    t_ode = float(sol.t_events[0][0])
    # Closed form of the same linear ODE: phi'' = k^2 phi - c, phi = c/k^2 + (phi0 - c/k^2) cosh(k t)
    # -> cosh(k t) - 1 = phi0 / (c/k^2 - phi0), k t = 2 asinh(sqrt(eps / 2)).
    k2 = cr.g * cr.r * cr.mu * cr.r / m22
    c0 = cr.g * cr.r * (cr.m2 + cr.mu * cr.L) / m22
    if k2 > 0:
        eps = phi0 / (c0 / k2 - phi0)
        t_closed = 2 * math.asinh(math.sqrt(eps / 2)) / math.sqrt(k2)
    else:
        t_closed = math.sqrt(2 * phi0 / c0)
    log.le("scipy ODE time vs closed form (relative)", t_ode / t_closed - 1, 1e-11)
    phid_end = abs(float(sol.sol(t_ode)[1]))
    # Tolerance from the CLI's rtol: its phi errs by <= sqrt(steps) rtol phi0 (module docstring),
    # i.e. by that / |phidot| in time; + the drum's round-off allowance (phi >= -1e-12 rad) and
    # the event bisection (1e-13 t).
    tf = float(sm["final_time"])
    tol_t = (integration_slack(run.steps, run.rtol) * phi0 + 1e-12) / phid_end + 1e-13 * max(1.0, tf)
    log.info("free fall", f"final_time {tf:.15g} s, ODE {t_ode:.15g} s, closed form {t_closed:.15g} s")
    log.le("final_time vs rigid free-fall ODE", tf - t_ode, tol_t, " s")
    # The whole trajectory, row by row.
    phi_ode = sol.sol(run.t)[0]
    log.le("phi(t) vs rigid free-fall ODE, every row", np.max(np.abs(run["phi"] - phi_ode)),
           integration_slack(run.steps, run.rtol) * phi0 + 1e-12, " rad")
    log.le("final hoist length == L (drum empty)", run["hoist_length"][-1] - cr.L, 1e-9 * cr.L, " m")


# --------------------------------------------------------------------------------------------------
# Closed-loop scenarios (scenarios/thesis/): bounds that follow from the laws' definitions
# --------------------------------------------------------------------------------------------------
def gains2(value, default):
    """A 2 x 2 gain of [controller] (2 numbers = diagonal, or 2 x 2) as its diagonal."""
    if value is None:
        return np.array(default, dtype=float)
    a = np.array(value, dtype=float)
    return np.diag(a) if a.ndim == 2 else a


def filter_bound(t, e0, lam, drive):
    """Bound on |e(t)| for e' = -lam e + w with |w| <= drive(t) nondecreasing: the solution is
    e0 exp(-lam t) + int exp(-lam (t - s)) w(s) ds, so |e(t)| <= |e0| exp(-lam t) + drive(t) / lam
    (1 - exp(-lam t))."""
    return np.abs(e0) * np.exp(-lam * t) + drive / lam * (1.0 - np.exp(-lam * t))


def check_filter(log, name, t, e, lam, w_abs, unit):
    """e' = -lam e + w exactly (a definition of the law): every row within the bound above."""
    # Between rows |w| can peak above its sampled values by up to its change over a row.
    pad = np.concatenate([[0.0], np.abs(np.diff(w_abs))])
    pad = np.maximum(pad, np.concatenate([pad[1:], [0.0]]))
    drive = np.maximum.accumulate(w_abs + pad)
    bound = filter_bound(t - t[0], e[0], lam, drive)
    excess = np.abs(e) - bound
    # Round-off and dense-output error of e itself (relative 1e-6 of its range).
    tol = 1e-6 * max(np.max(np.abs(e)), 1e-12)
    log.le(f"{name}: |e| <= |e0| exp(-lambda t) + max|w| / lambda, every row", np.max(excess), tol, f" {unit}")


def rest_windows(run: Run):
    """(t_start, t_end) of the trajectory's rest rows (rho_i == rho_f) after the first motion."""
    rows = run.toml["trajectory"]["table"]
    moved = False
    out = []
    for r in rows:
        if r[2:4] != r[4:6]:
            moved = True
        elif moved:
            out.append((float(r[0]), float(r[1])))
    return out


def check_sliding_mode(run: Run, log: Log):
    """The law's tracking errors are the state minus the desired coordinates; Theorem 6 (8): phi
    error -> 0 over the last rest on the rigid plant it is proven for. Measured, not asserted: the
    rates and x_a, which Theorem 6 claims converge (docs/controllers.md: they do not while the
    undamped sway persists, since xdot_a = -lambda_1 x_tilde - alpha theta + s_1)."""
    ctl = run.toml["controller"]
    t = run.t
    continuous = ctl.get("mode", "continuous") == "continuous"
    stretch = run.toml["trajectory"].get("stretch", "none" if run.crane.n == 0 else "static")
    if continuous and stretch == "none":
        xd = run["rho_d_x"]
        phid = (run.crane.L - run["rho_d_y"]) / run.crane.r
        log.le("qtilde_x_a == x_a - rho_d_x", np.max(np.abs(run["qtilde_x_a"] - (run["x_a"] - xd))), 1e-9, " m")
        log.le("qtilde_phi == phi - (L - rho_d_y) / r",
               np.max(np.abs(run["qtilde_phi"] - (run["phi"] - phid))), 1e-9 * run.crane.L / run.crane.r, " rad")
    t0, t1 = rest_windows(run)[-1]
    w0 = (t >= t0) & (t <= t0 + 0.5)
    w1 = t >= t1 - 0.5
    for name in ("qtilde_phi", "qtilde_x_a", "qtilde_dot_x_a", "qtilde_dot_phi", "theta"):
        a0, a1 = np.max(np.abs(run[name][w0])), np.max(np.abs(run[name][w1]))
        log.info(f"{name} over the last rest", f"{a0:.3e} in its first 0.5 s -> {a1:.3e} in its last 0.5 s")
    if run.crane.n == 0 and continuous:
        # Theorem 6 (8 in rho_a): phi_tilde -> 0. Over the 7 s rest, the (4.23) filter alone decays
        # by exp(-28); halving is the loosest statement of convergence.
        a0, a1 = np.max(np.abs(run["qtilde_phi"][w0])), np.max(np.abs(run["qtilde_phi"][w1]))
        log.le("phi error decays over the last rest (Theorem 6): end <= start / 2", a1, 0.5 * a0, " rad")


def check_mu_tip(run: Run, log: Log):
    """s_mu = rho_tilde_mu_dot + Lambda rho_tilde_mu exactly (Sec. 3.3.2): the mu-tip error is a
    first-order filter of s_mu, bounded by the run's own s_mu; and over the last rest the mu-tip rate
    error does not grow (Theorem 4 says it tends to 0 under small sway; the run's sway is not small,
    max |theta| is in the summary, so only non-growth is asserted and the decay is reported)."""
    ctl = run.toml["controller"]
    lam = gains2(ctl.get("lambda"), [1.0, 1.0])
    t = run.t
    for k, axis in enumerate("xy"):
        check_filter(log, f"mu-tip error {axis}", t, run[f"rho_tilde_mu_{axis}"], lam[k],
                     np.abs(run[f"s_mu_{axis}"]), "m")
    t0, t1 = rest_windows(run)[-1]
    w0 = (t >= t0) & (t <= t0 + 0.5)
    w1 = t >= t1 - 0.5
    for axis in "xy":
        name = f"rho_tilde_mu_dot_{axis}"
        a0, a1 = np.max(np.abs(run[name][w0])), np.max(np.abs(run[name][w1]))
        log.info(f"{name} over the last rest", f"{a0:.3e} -> {a1:.3e} (ratio {a1 / a0:.3f})")
        log.le(f"{name} does not grow over the last rest", a1, a0, " m/s")


def check_pd(run: Run, log: Log):
    """PD baselines (Fig. 3.6): the gains are the largest of scripts/pd_gain_search.py, whose
    criterion is checked here: a run that finishes has no growing sway (max |theta| over the last
    rest <= 2 x max |theta| before it). PD1 is unstable at every gain and ends early (its status)."""
    t, th = run.t, np.abs(run["theta"])
    t0 = rest_windows(run)[-1][0]
    early = float(np.max(th[t < t0])) if np.any(t < t0) else 0.0
    late = float(np.max(th[t >= t0])) if np.any(t >= t0) else float("nan")
    log.info("sway before / in the last rest", f"{early:.4f} / {late:.4f} rad")
    if run.summary["status"] == "finished":
        log.le("no growing sway in the last rest (the gain search's criterion)", late, 2.0 * early, " rad")


# stem -> (expected status, check). Each scenario in scenarios/ must be here.
CHECKS = {
    "rigid_free_swing": ("finished", check_rigid_free_swing),
    "held_n2": ("finished", check_held_n2),
    "axial_vibration": ("finished", check_axial_vibration),
    "hoisting": ("finished", check_hoisting),
    "free_fall": ("hoist_length_out_of_range", check_free_fall),
    "mu_tip_3_4": ("finished", check_mu_tip),
    "pd1_3_6": ("hoist_length_out_of_range", check_pd),
    "pd2_3_6": ("finished", check_pd),
    "pd3_3_6": ("finished", check_pd),
    "asmc_qa_4_5": ("finished", check_sliding_mode),
    "asmc_rho_a_4_5": ("finished", check_sliding_mode),
    "asmc_boundary_4_5": ("finished", check_sliding_mode),
    "asmc_qa_flexible": ("finished", check_sliding_mode),
    "asmc_rho_a_flexible": ("finished", check_sliding_mode),
    "asmc_boundary_flexible": ("finished", check_sliding_mode),
    "quanser_5_1": ("finished", check_sliding_mode),
    "quanser_5_2": ("finished", check_sliding_mode),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cli", required=True, help="path to the cranelab executable")
    ap.add_argument("--scenario", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path, help="output directory of the run")
    ap.add_argument("--no-run", action="store_true", help="check an existing output directory")
    a = ap.parse_args(argv)
    stem = a.scenario.stem
    log = Log(stem)
    if stem not in CHECKS:
        log.true("registered check", False, f"no physical check registered for scenario '{stem}' "
                 f"in {Path(__file__).name} (CHECKS); every scenario must be checked")
        return 1
    expected, check = CHECKS[stem]
    if a.no_run:
        code = 0 if json.loads((a.out / "summary.json").read_text())["status"] == "finished" else 1
    else:
        a.out.mkdir(parents=True, exist_ok=True)
        for name in ("timeseries.csv", "summary.json"):  # never check a stale result
            (a.out / name).unlink(missing_ok=True)
        proc = subprocess.run([a.cli, "simulate", str(a.scenario), "-o", str(a.out), "--quiet"],
                              capture_output=True, text=True, timeout=600)
        code = proc.returncode
        if proc.stderr.strip():
            print(f"cranelab: {proc.stderr.strip()}")
        if code == 2:
            log.true("CLI accepted the scenario", False, f"exit 2 (bad input): {proc.stderr.strip()}")
            return 1
    try:
        run = Run(a.scenario, a.out, code, log)
        run.momentum = common_checks(run, expected, log)
        check(run, log)
    except (CheckFailed, KeyError, ValueError, RuntimeError, FileNotFoundError) as e:
        log.true("check completed", False, f"{type(e).__name__}: {e}")
    failed = log.failed()
    print(f"{stem}: {len(log.results) - len(failed)}/{len(log.results)} checks passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

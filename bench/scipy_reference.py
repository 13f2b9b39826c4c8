#!/usr/bin/python3
"""The crane model written again, independently of the C++, in NumPy, integrated by SciPy.

A plain reference, not an optimisation exercise: it times scipy.integrate.solve_ivp on the same
scenario (RK45 = Dormand-Prince 5(4), LSODA, BDF) for the ratio cranelab/SciPy, and it checks the
model: with a tight tolerance its payload trajectory must match cranelab's reference run.

What is shared with the C++ is the formulas, not the code: M(q) from the header comment of
src/dynamics_kernel.cpp, the Lambda matrices from their definitions in include/cranelab/ritz_basis.h
(by Gauss-Legendre quadrature, NumPy's nodes), and f_non = -Mdot qdot + (dT/dq)' - (dV/dq)' + K q
evaluated from hand-derived partial derivatives dM/dq_i, dV/dq (with T = 1/2 qdot' M qdot,
Mdot = sum_i dM/dq_i qdot_i, (dT/dq_i) = 1/2 qdot' dM/dq_i qdot), which are checked at start-up
against complex-step derivatives of M and V. The C++ kernel expands f_non term by term instead.
The hanging equilibrium, the holding torque and the modal damping matrix are computed here from
dV/dq = 0 and from scipy.linalg.eigh.

Run it with Debian's interpreter, which has SciPy:  /usr/bin/python3 bench/scipy_reference.py ...
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
import tomllib

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # 5x5 solves: threads only add overhead
import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

# [plant] defaults: thesis Section 3.4 (docs/scenarios.md).
PLANT_DEFAULTS = {
    "trolley_mass": 5.0, "payload_mass": 500.0, "winch_mass": 20.0, "winch_radius": 0.1,
    "cable_youngs_modulus": 20e9, "cable_density": 1000.0, "cable_radius": 0.002,
    "nominal_length": 5.0, "gravity": 9.81, "sway_damping": 1e-12, "modes": 2,
}


class Basis:
    """psi_k(xi) = sin(k pi xi / 2) and the constant Lambda matrices (ritz_basis.h)."""

    def __init__(self, n):
        self.n = n
        xg, wg = np.polynomial.legendre.leggauss(2 * n + 32)
        xi, w = 0.5 * (xg + 1.0), 0.5 * wg  # on [0, 1]
        a = np.arange(1, n + 1) * math.pi / 2.0
        psi = np.sin(np.outer(xi, a))            # (points, N)
        dpsi = a * np.cos(np.outer(xi, a))       # psi'
        phi = (1.0 - xi)[:, None] * dpsi         # Phi l = (1 - xi) psi'
        wc = w[:, None]
        self.l1 = w @ phi
        self.l2 = w @ psi
        self.l21 = (w * xi) @ psi
        self.l11 = phi.T @ (wc * phi)
        self.l12 = phi.T @ (wc * psi)
        self.l22 = psi.T @ (wc * psi)
        self.l33 = dpsi.T @ (wc * dpsi)
        self.psi_l = np.round(np.sin(a))         # [1, 0, -1, 0, ...]
        # Closed forms: Lambda_2 = int sin(a xi) = (1 - cos a) / a; diag Lambda_33 = a^2 / 2.
        assert np.allclose(self.l2, (1.0 - np.cos(a)) / a, rtol=0, atol=1e-14)
        assert np.allclose(self.l1, self.l2, rtol=0, atol=1e-14)
        assert np.allclose(np.diag(self.l33), a * a / 2.0, rtol=1e-14, atol=0)


class Crane:
    def __init__(self, plant):
        p = dict(PLANT_DEFAULTS)
        unknown = set(plant) - set(p) - {"cable_damping_ratio", "cable_damping_length"}
        if unknown:
            raise SystemExit(f"scipy_reference: [plant] keys not supported here: {sorted(unknown)}")
        p.update(plant)
        self.n = n = int(p["modes"])
        self.d = 3 + n
        self.m2, self.mw, self.r = p["payload_mass"], p["winch_mass"], p["winch_radius"]
        self.jm = p.get("winch_inertia", 0.0)
        self.L, self.g = p["nominal_length"], p["gravity"]
        area = math.pi * p["cable_radius"] ** 2
        self.mu = p["cable_density"] * area
        self.ea = p["cable_youngs_modulus"] * area
        self.m_total = p["trolley_mass"] + self.mw + self.m2 + self.mu * self.L
        self.b = Basis(n)
        self.damping_length = None
        self._diag = np.arange(self.d)
        self._tip_outer = self.m2 * np.outer(self.b.psi_l, self.b.psi_l)
        self.D = np.zeros((self.d, self.d))
        self.D[2, 2] = p["sway_damping"]
        if n > 0 and "cable_damping_ratio" in plant:
            # At plant.cable_damping_length if given, else at the nominal length (docs/scenarios.md).
            self.damping_length = float(plant.get("cable_damping_length", self.L))
            self.D[3:, 3:] = self.modal_damping(plant["cable_damping_ratio"], self.damping_length)

    # --- the model -------------------------------------------------------------------------------
    def _scalars(self, q):
        b, qe = self.b, q[3:]
        l = self.L - self.r * q[1]
        if not self.n:
            return np.sin(q[2]), np.cos(q[2]), l, qe, l, 0.0, 0.0, 0.0, 0.0, 0.0
        return (np.sin(q[2]), np.cos(q[2]), l, qe, l + b.psi_l @ qe, b.l1 @ qe, b.l2 @ qe,
                b.l21 @ qe, qe @ b.l11 @ qe, qe @ b.l22 @ qe)

    def mass(self, q, t=None):
        """M(q), from the header of src/dynamics_kernel.cpp. Works on complex q (complex step)."""
        b, m2, mu, r = self.b, self.m2, self.mu, self.r
        s, c, l, qe, pl, l1q, l2q, l21q, q11q, q22q = t or self._scalars(q)
        m = np.zeros((self.d, self.d), dtype=q.dtype)
        m[0, 0] = self.m_total
        m[0, 1] = r * s * (m2 + mu * (l + l1q))
        m[0, 2] = -c * (m2 * pl + mu * (l * l / 2 + l * l2q))
        m[1, 1] = r * r * (self.mw / 2 + m2 + mu * (self.L + 2 * l1q + q11q / l)) + self.jm
        m[2, 2] = m2 * pl ** 2 + mu * (l ** 3 / 3 + 2 * l * l * l21q + l * q22q)
        if self.n:
            m[0, 3:] = -s * (m2 * b.psi_l + mu * l * b.l2)
            m[1, 3:] = -r * (m2 * b.psi_l + mu * (l * b.l2 + qe @ b.l12))
        m += m.T  # the upper triangle is filled, bar the M_ee block
        m[self._diag, self._diag] *= 0.5
        if self.n:
            m[3:, 3:] = self._tip_outer + mu * l * b.l22
        return m

    def potential(self, q):
        """V = E A q_e' Lambda_33 q_e / (2 l) - g c (m2 P_l + mu (l^2/2 + l Lambda_2 q_e))."""
        s, c, l, qe, pl, l1q, l2q, l21q, q11q, q22q = self._scalars(q)
        return (self.ea * (qe @ self.b.l33 @ qe) / (2 * l)
                - self.g * c * (self.m2 * pl + self.mu * (l * l / 2 + l * l2q)))

    def mass_partials(self, q, t=None):
        """dM[i] = dM/dq_i, derived by hand from mass(); d/dphi = -r d/dl."""
        b, m2, mu, r, n = self.b, self.m2, self.mu, self.r, self.n
        s, c, l, qe, pl, l1q, l2q, l21q, q11q, q22q = t or self._scalars(q)
        u = np.zeros((self.d, self.d, self.d))  # upper triangles, symmetrised at the end
        # theta
        u[2, 0, 1] = r * c * (m2 + mu * (l + l1q))
        u[2, 0, 2] = s * (m2 * pl + mu * (l * l / 2 + l * l2q))
        # phi = -r d/dl
        u[1, 0, 1] = -r * (r * s * mu)
        u[1, 0, 2] = -r * (-c * (m2 + mu * (l + l2q)))
        u[1, 1, 1] = -r * (-r * r * mu * q11q / (l * l))
        u[1, 2, 2] = -r * (2 * m2 * pl + mu * (l * l + 4 * l * l21q + q22q))
        if n:
            u[2, 0, 3:] = -c * (m2 * b.psi_l + mu * l * b.l2)
            u[1, 0, 3:] = -r * (-s * mu * b.l2)
            u[1, 1, 3:] = -r * (-r * mu * b.l2)
            # q_e,k
            e = u[3:]
            e[:, 0, 1] = r * s * mu * b.l1
            e[:, 0, 2] = -c * (m2 * b.psi_l + mu * l * b.l2)
            e[:, 1, 1] = r * r * mu * (2 * b.l1 + 2 * (b.l11 @ qe) / l)
            e[:, 1, 3:] = -r * mu * b.l12          # d(q_e' Lambda_12)_j / dq_k = Lambda_12[k, j]
            e[:, 2, 2] = 2 * m2 * pl * b.psi_l + mu * (2 * l * l * b.l21 + 2 * l * (b.l22 @ qe))
        u += np.swapaxes(u, 1, 2)  # the upper triangles are filled, bar the M_ee block
        u[:, self._diag, self._diag] *= 0.5
        if n:
            u[1, 3:, 3:] = -r * mu * b.l22
        return u

    def potential_gradient(self, q, t=None):
        b, m2, mu, r, g = self.b, self.m2, self.mu, self.r, self.g
        s, c, l, qe, pl, l1q, l2q, l21q, q11q, q22q = t or self._scalars(q)
        dv = np.zeros(self.d)
        dv[2] = g * s * (m2 * pl + mu * (l * l / 2 + l * l2q))
        q33q = qe @ b.l33 @ qe if self.n else 0.0
        dv[1] = -r * (-self.ea * q33q / (2 * l * l) - g * c * (m2 + mu * (l + l2q)))
        if self.n:
            dv[3:] = self.ea * (b.l33 @ qe) / l - g * c * (m2 * b.psi_l + mu * l * b.l2)
        return dv

    def stiffness_times_q(self, q):
        kq = np.zeros(self.d)
        if self.n:
            kq[3:] = self.ea / (self.L - self.r * q[1]) * (self.b.l33 @ q[3:])
        return kq

    def nonlinear_forces(self, q, qd, t=None):
        t = t or self._scalars(q)
        dm = self.mass_partials(q, t)
        dm_qd = dm @ qd                         # (i, j): (dM/dq_i qdot)_j
        mdot_qd = qd @ dm_qd                    # Mdot qdot = sum_i qdot_i dM/dq_i qdot
        dt_dq = 0.5 * (dm_qd @ qd)              # 1/2 qdot' dM/dq_i qdot
        return -mdot_qd + dt_dq - self.potential_gradient(q, t) + self.stiffness_times_q(q)

    def forward_dynamics(self, q, qd, u):
        t = self._scalars(q)
        rhs = self.nonlinear_forces(q, qd, t) - self.D @ qd - self.stiffness_times_q(q)
        rhs[:2] += u
        return np.linalg.solve(self.mass(q, t), rhs)

    def payload_position(self, q):
        pl = self.L - self.r * q[1] + self.b.psi_l @ q[3:]
        return np.array([q[0] - math.sin(q[2]) * pl, math.cos(q[2]) * pl])

    # --- statics and damping ---------------------------------------------------------------------
    def hanging_equilibrium(self, phi):
        """q with theta = 0, x_a = 0 and dV/dq_e = 0; and the torque tau = dV/dphi that holds it."""
        q = np.zeros(self.d)
        q[1] = phi
        l = self.L - self.r * phi
        if self.n:
            load = self.g * (self.m2 * self.b.psi_l + self.mu * l * self.b.l2)
            q[3:] = np.linalg.solve(self.ea / l * self.b.l33, load)
        return q, self.potential_gradient(q)[1]

    def modal_damping(self, zeta, length):
        m_ee = self.m2 * np.outer(self.b.psi_l, self.b.psi_l) + self.mu * length * self.b.l22
        k_ee = self.ea / length * self.b.l33
        w2, v = eigh(k_ee, m_ee)  # v' m_ee v = I
        mv = m_ee @ v
        d = mv @ np.diag(2 * zeta * np.sqrt(np.maximum(w2, 0.0))) @ mv.T
        return 0.5 * (d + d.T)

    def axial_frequencies(self, length):
        m_ee = self.m2 * np.outer(self.b.psi_l, self.b.psi_l) + self.mu * length * self.b.l22
        return np.sqrt(eigh(self.ea / length * self.b.l33, m_ee, eigvals_only=True))

    # --- self-check ------------------------------------------------------------------------------
    def self_check(self, seed=12345):
        """Hand-derived dM/dq, dV/dq against complex-step derivatives at a random state."""
        rng = np.random.default_rng(seed)
        q = np.zeros(self.d)
        q[1] = rng.uniform(0.1, 0.9) * self.L / self.r
        q[2] = rng.uniform(-0.5, 0.5)
        q[3:] = rng.uniform(-1e-3, 1e-3, self.n)
        h = 1e-30
        dm_cs = np.empty((self.d, self.d, self.d))
        dv_cs = np.empty(self.d)
        for i in range(self.d):
            qc = q.astype(complex)
            qc[i] += 1j * h
            dm_cs[i] = self.mass(qc).imag / h
            dv_cs[i] = self.potential(qc).imag / h
        dm, dv = self.mass_partials(q), self.potential_gradient(q)
        err_m = np.max(np.abs(dm - dm_cs)) / max(1.0, np.max(np.abs(dm_cs)))
        err_v = np.max(np.abs(dv - dv_cs)) / max(1.0, np.max(np.abs(dv_cs)))
        if err_m > 1e-12 or err_v > 1e-12:
            raise SystemExit(f"scipy_reference: self-check failed (seed {seed}): "
                             f"dM/dq error {err_m:.3g}, dV/dq error {err_v:.3g}")
        return max(err_m, err_v)


# --- scenario ----------------------------------------------------------------------------------
def load(path):
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    for key in doc:
        if key not in ("description", "plant", "initial", "input", "simulation", "output"):
            raise SystemExit(f"scipy_reference: {path}: unknown section {key!r}")
    crane = Crane(doc.get("plant", {}))
    ini = doc.get("initial", {})
    if ini.get("type", "hanging_equilibrium") != "hanging_equilibrium":
        raise SystemExit(f"scipy_reference: {path}: only initial.type = 'hanging_equilibrium'")
    q0, _ = crane.hanging_equilibrium(float(ini.get("phi", 0.0)))
    q0 = q0 + np.asarray(ini.get("q_offset", np.zeros(crane.d)), dtype=float)
    qd0 = np.asarray(ini.get("qdot", np.zeros(crane.d)), dtype=float)
    _, holding = crane.hanging_equilibrium(q0[1])  # the simulator holds at phi0 = q0[1]

    def constant_input(name):
        terms = doc.get("input", {}).get(name, [])
        if isinstance(terms, dict):
            terms = [terms]
        total = 0.0
        for term in terms:
            kind = term.get("type")
            if kind == "constant":
                total += float(term["value"])
            elif kind == "holding" and name == "tau":
                total += float(term.get("scale", 1.0)) * holding
            else:
                raise SystemExit(f"scipy_reference: {path}: input.{name} type {kind!r} is not "
                                 "supported here (constant and holding only)")
        return total

    u = np.array([constant_input("f"), constant_input("tau")])
    sim = doc.get("simulation", {})
    return dict(crane=crane, q0=q0, qd0=qd0, u=u, duration=float(sim["duration"]),
                interval=float(doc.get("output", {}).get("interval", 0.01)))


def sample_times(duration, interval):
    """As the simulator samples: k * interval up to the duration, and the duration itself."""
    t = [k * interval for k in range(int(duration / interval + 1e-9) + 1)
         if k * interval <= duration * (1 + 1e-14)]
    if t[-1] < duration * (1 - 1e-14):
        t.append(duration)
    return np.minimum(np.array(t), duration)


def integrate(sc, method, rtol, atol, t_eval):
    crane, u, d = sc["crane"], sc["u"], sc["crane"].d

    def f(_t, y):
        return np.concatenate((y[d:], crane.forward_dynamics(y[:d], y[d:], u)))

    y0 = np.concatenate((sc["q0"], sc["qd0"]))
    # BDF/Radau's difference-quotient Jacobian overflows its step factor on the x_a column, which
    # the right-hand side does not depend on; harmless, so silenced.
    with np.errstate(over="ignore"):
        start = time.perf_counter()
        sol = solve_ivp(f, (0.0, sc["duration"]), y0, method=method, rtol=rtol, atol=atol,
                        t_eval=t_eval)
        wall = time.perf_counter() - start
    return sol, wall


def payload_rows(crane, sol):
    return np.array([crane.payload_position(sol.y[:crane.d, i]) for i in range(sol.t.size)])


def read_reference(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 0], data[:, 1:3]


def cli_check(cli, scenario_path, crane, seed=7):
    """qddot of this model against `cranelab model` at a random state."""
    rng = np.random.default_rng(seed)
    q = np.zeros(crane.d)
    q[0] = rng.uniform(-1, 1)
    q[1] = rng.uniform(0.2, 0.8) * crane.L / crane.r
    q[2] = rng.uniform(-0.4, 0.4)
    q[3:] = rng.uniform(-2e-3, 2e-3, crane.n)
    qd = rng.uniform(-0.5, 0.5, crane.d)
    qd[3:] *= 1e-2
    u = rng.uniform(-50, 50, 2)
    state = ",".join(f"{v:.17g}" for v in np.concatenate((q, qd)))
    out = subprocess.run([cli, "model", scenario_path, f"--state={state}",
                          f"--input={u[0]:.17g},{u[1]:.17g}"], capture_output=True, text=True,
                         check=True)
    theirs = json.loads(out.stdout)
    mine = dict(qddot=crane.forward_dynamics(q, qd, u), f_non=crane.nonlinear_forces(q, qd),
                M=crane.mass(q), D=crane.D)
    errors = {}
    for key, value in mine.items():
        ref = np.asarray(theirs[key], dtype=float)
        errors[key] = float(np.max(np.abs(value - ref)) / max(1e-300, np.max(np.abs(ref))))
    return errors


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--methods", default="RK45,LSODA,BDF",
                    help="solve_ivp methods to time (default RK45,LSODA,BDF)")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per method (median)")
    ap.add_argument("--budget", type=float, default=20.0,
                    help="no further repeat of a method once its runs took this long [s]")
    ap.add_argument("--reference-dir", help="directory of <scenario>.reference.csv from "
                    "`whole_run --dump-reference`: compare payload rows with cranelab's reference")
    ap.add_argument("--check-method", default="DOP853",
                    help="method of the tight run (rtol 1e-12, atol 1e-14) that checks the model "
                    "against cranelab's reference; 'none' to skip")
    ap.add_argument("--cli", help="path of the cranelab executable: also compare M, D, f_non and "
                    "qddot with `cranelab model` at a random state")
    ap.add_argument("--json", help="write one JSON object per line (per scenario and method) here")
    args = ap.parse_args()

    records = []
    for path in args.scenarios:
        sc = load(path)
        crane = sc["crane"]
        name = path.rsplit("/", 1)[-1].removesuffix(".toml")
        self_err = crane.self_check()
        print(f"## {name} (N = {crane.n}, {sc['duration']:g} s), SciPy {__import__('scipy').__version__}"
              f", NumPy {np.__version__}\n")
        print(f"Self-check: hand-derived dM/dq, dV/dq match complex-step derivatives to "
              f"{self_err:.1e} (relative).  ")
        if crane.n:
            l0 = crane.L - crane.r * sc["q0"][1]
            w_now = crane.axial_frequencies(l0)
            print(f"Axial modes (trolley, winch held) at l = {l0:g} m: "
                  f"{', '.join(f'{w:.1f}' for w in w_now)} rad/s; modal damping built at "
                  f"l = {crane.damping_length} m.  ")
        if args.cli:
            errs = cli_check(args.cli, path, crane)
            print("Against `cranelab model` at a random state (max relative difference): "
                  + ", ".join(f"{k} {v:.1e}" for k, v in errs.items()) + ".  ")
        ref_t = ref_p = None
        if args.reference_dir:
            ref_t, ref_p = read_reference(f"{args.reference_dir}/{name}.reference.csv")
        t_eval = ref_t if ref_t is not None else sample_times(sc["duration"], sc["interval"])

        def compare(sol):
            p = payload_rows(crane, sol)
            if ref_p is None or sol.status != 0 or p.shape != ref_p.shape:
                return p[-1], float("nan"), float("nan")
            diff = np.hypot(*(p - ref_p).T)
            return p[-1], float(diff[-1]), float(diff.max())

        print()
        print("| method | rtol, atol | wall [s] | runs | x real time | nfev | njev | nlu | final payload "
              "(x, y) [m] | final diff to cranelab ref [m] | max diff [m] |")
        print("|---|---|---:|---:|---:|---:|---:|---:|---|---:|---:|")

        def row(method, rtol, atol, sol, walls):
            final, dfinal, dmax = compare(sol)
            wall = statistics.median(walls)
            rec = dict(scenario=name, modes=crane.n, duration_s=sc["duration"], method=method,
                       rtol=rtol, atol=atol, repeats=len(walls), wall_median_s=wall,
                       nfev=int(sol.nfev), njev=int(sol.njev), nlu=int(sol.nlu),
                       status=int(sol.status), message=sol.message,
                       final_payload=[float(final[0]), float(final[1])],
                       final_diff_to_cranelab_reference_m=dfinal,
                       max_diff_to_cranelab_reference_m=dmax)
            records.append(rec)
            note = "" if sol.status == 0 else f" (failed: {sol.message})"
            print(f"| {method}{note} | {rtol:g}, {atol:g} | {wall:.3f} | {len(walls)} | {sc['duration'] / wall:.3g} "
                  f"| {sol.nfev} | {sol.njev} | {sol.nlu} | ({final[0]:.12f}, {final[1]:.12f}) "
                  f"| {dfinal:.2e} | {dmax:.2e} |", flush=True)

        for method in [m for m in args.methods.split(",") if m]:
            walls, sol = [], None
            while len(walls) < args.repeats and sum(walls) < args.budget:
                sol, wall = integrate(sc, method, args.rtol, args.atol, t_eval)
                walls.append(wall)
            row(method, args.rtol, args.atol, sol, walls)
        if args.check_method.lower() != "none":
            sol, wall = integrate(sc, args.check_method, 1e-12, 1e-14, t_eval)
            row(args.check_method, 1e-12, 1e-14, sol, [wall])
        print()

    if args.json:
        with open(args.json, "w") as fh:
            for rec in records:
                fh.write(json.dumps(rec) + "\n")


if __name__ == "__main__":
    sys.exit(main())

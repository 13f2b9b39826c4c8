#!/usr/bin/python3
"""Largest PD gain scale k (K_d = k I [N s/m], Lambda = I [1/s]) for which the Table 3.1 run stays
valid: bisection in log k. Plant: that of scenarios/thesis/mu_tip_3_4.toml (Section 3.4, N = 2, the
thesis' D_ee) with L = 30 m, as scenarios/thesis/pd*_3_6.toml (PD tracks too poorly for the 0.5 m of spare cable of mu_tip_3_4.toml). Criterion ("stable on the horizon"): the 37 s run ends with status
'finished' (no slack cable, |theta| < pi/2, hoist length within the drum, finite state) and
max |theta| over the last rest (29-37 s) does not exceed max |theta| over the run's first 29 s by
more than a factor 2 (no growing sway). Usage: /usr/bin/python3 scripts/pd_gain_search.py CLI LAW [kmin kmax iters]   (LAW: pd1, pd2, pd3)

Why a horizon criterion: linearised about the hanging payload, every PD variant has an unstable
sway pair for every k > 0 (PD2, PD3: real part ~ +9.5e-4 k 1/s; PD1: +0.49 1/s even as k -> 0, its
feedforward M_rhorho Lambda acting as a derivative gain of ~525 N s/m): PD on the non-collocated
payload with an undamped pendulum cannot be asymptotically stable (docs/controllers/mu_tip.md)."""
import json, subprocess, sys, os, math, csv, tempfile

TABLE = """[[0, 3, 0, 5, 0, 5], [3, 7, 0, 5, 4, 1], [7, 10, 4, 1, 4, 1], [10, 14, 4, 1, 3, 5],
         [14, 17, 3, 5, 3, 5], [17, 21, 3, 5, -3, 4], [21, 25, -3, 4, -3, 4],
         [25, 29, -3, 4, 0, 5], [29, 37, 0, 5, 0, 5]]"""

def run(cli, law, k, workdir):
    name = os.path.join(workdir, f"{law}_{k:.6g}")
    with open(name + ".toml", "w") as f:
        f.write(f"""[plant]
modes = 2
nominal_length = 30.0
cable_damping = [[12.4842, 11.5019], [0.5751, 1.2484]]
allow_indefinite_damping = true
[initial]
type = "trajectory_start"
[trajectory]
table = {TABLE}
stretch = "static"
[controller]
law = "{law}"
lambda = [1.0, 1.0]
kd = [{k!r}, {k!r}]
[simulation]
duration = 37.0
integrator = "dopri5"
rtol = 1e-8
atol = 1e-10
[output]
interval = 0.01
""")
    subprocess.run([cli, "simulate", name + ".toml", "-o", name, "-q"], check=False,
                   stderr=subprocess.DEVNULL)
    s = json.load(open(os.path.join(name, "summary.json")))
    rows = [r for r in csv.reader(open(os.path.join(name, "timeseries.csv"))) if r and not r[0].startswith("#")]
    head = [h.split(" [")[0] for h in rows[0]]
    it, ith = head.index("t"), head.index("theta")
    data = [(float(r[it]), float(r[ith])) for r in rows[1:]]
    early = max([abs(th) for t, th in data if t < 29.0] or [0.0])
    late = max([abs(th) for t, th in data if t >= 29.0] or [math.inf])
    finished = s["status"] == "finished"
    ok = finished and late <= 2.0 * early
    m = s["metrics"]
    print(f"  {law} k = {k:10.4g}: {s['status']:28s} t_end = {s['final_time']:6.2f} s  "
          f"max|theta| early {early:.3f} late {late:.3f}  rms err x {m['rms_position_error_x']:.3f} "
          f"y {m['rms_position_error_y']:.3f} m  -> {'stable' if ok else 'UNSTABLE'}", flush=True)
    return ok

def main():
    cli, law = sys.argv[1], sys.argv[2]
    kmin, kmax, iters = (float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])) if len(sys.argv) > 5 else (0.1, 1e4, 10)
    work = tempfile.mkdtemp(prefix="pd_gain_")
    lo, hi = kmin, kmax
    if not run(cli, law, lo, work):
        print(f"{law}: unstable already at k = {lo}"); return
    if run(cli, law, hi, work):
        print(f"{law}: stable up to k = {hi}"); return
    for _ in range(iters):
        mid = math.sqrt(lo * hi)
        if run(cli, law, mid, work): lo = mid
        else: hi = mid
    print(f"{law}: largest stable k in [{lo:.4g}, {hi:.4g}] N s/m (K_d = k I, Lambda = I)")

if __name__ == "__main__":
    main()

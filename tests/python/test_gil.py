"""The GIL is released while C++ runs.

Each simulate() call is timed from Python (t0 before, t1 after) and reports wall_time_s = w, measured
inside the C++ call by std::chrono::steady_clock (CLOCK_MONOTONIC, the clock of time.perf_counter on
Linux). The timed part [s, e] of the call lies in [t0, t1] and lasts w, so s <= t1 - w and e >= t0 + w:
the C++ run certainly goes on during the window [t1 - w, t0 + w]. If the binding held the GIL, two
calls in two threads could not overlap, so their windows could not intersect, and no other Python
thread could run (and read the clock) inside a window. The assertions below follow from the GIL
being released and cannot hold otherwise; the only timing assumption is that the call's overhead
outside the timed part is less than w (milliseconds against the ~0.3 s runs chosen here), which the
test checks rather than assumes.
"""

import threading
import time

import cranelab
from conftest import SOURCE_DIR

# Flexible cable, stiff closed loop, run with CVODE at rtol 1e-8 (not the scenario's faster radau5)
# 7 s into the manoeuvre (Table 4.1 holds still for the first 7 s, which CVODE now crosses in a few
# milliseconds): each call lasts 0.15-0.3 s, far above the call's overhead even on a loaded machine.
FLEXIBLE = SOURCE_DIR / "scenarios" / "thesis" / "asmc_qa_flexible.toml"
SLOW = {"duration": 14.0, "integrator": "cvode", "rtol": 1e-8, "atol": 1e-10}


class Stamps:
    """A Python thread that records perf_counter() about every 0.5 ms while it can get the GIL."""

    def __init__(self):
        self.times = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            self.times.append(time.perf_counter())
            time.sleep(5e-4)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()

    def inside(self, lo, hi):
        return [t for t in self.times if lo < t < hi]


def test_two_simulations_overlap_and_python_runs_meanwhile():
    sc = cranelab.scenario(cranelab.load_scenario(FLEXIBLE), simulation=SLOW)
    barrier = threading.Barrier(2)
    spans = [None, None]

    def run(i):
        barrier.wait()
        t0 = time.perf_counter()
        r = cranelab.simulate(sc)
        t1 = time.perf_counter()
        assert r.finished
        spans[i] = (t0, t1, r.wall_time_s)

    with Stamps() as stamps:
        threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert all(spans), "a simulation thread failed"
    windows = []
    for t0, t1, w in spans:
        lo, hi = t1 - w, t0 + w
        assert lo < hi, (f"the call took {t1 - t0:.3f} s for a {w:.3f} s run: it waited for the other one "
                         "(GIL held?) or its overhead exceeds the run")
        windows.append((lo, hi))
    (lo_a, hi_a), (lo_b, hi_b) = windows
    assert max(lo_a, lo_b) < min(hi_a, hi_b), f"the two C++ runs did not overlap: {windows}"
    for lo, hi in windows:
        assert stamps.inside(lo, hi), "no Python thread ran while a simulation was running"


def test_analysis_releases_the_gil():
    """analyze_mu has no internal timer; while it runs (0.2 s or more, all in C++ but for microseconds of
    argument conversion), the stamping thread must keep running: the largest gap between its stamps
    during the call stays far below the call's duration (with the GIL held it would span the call)."""
    model = cranelab.CraneModel(cranelab.load_scenario(SOURCE_DIR / "scenarios" / "hoisting.toml"))
    with Stamps() as stamps:
        time.sleep(0.01)
        t0 = time.perf_counter()
        cranelab.analyze_mu(model, mu_points=5, length_points=3)
        t1 = time.perf_counter()
    inside = [t0] + stamps.inside(t0, t1) + [t1]
    largest_gap = max(b - a for a, b in zip(inside, inside[1:]))
    assert t1 - t0 > 0.05, "the analysis is too short for this test"
    assert largest_gap < 0.5 * (t1 - t0), f"gap {largest_gap:.3f} s in a {t1 - t0:.3f} s call"

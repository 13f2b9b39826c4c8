#!/usr/bin/env bash
# All benchmarks in one invocation (docs/performance.md):
#   1. bench_dynamics: Google Benchmark kernels, medians of 10 repetitions, with reference kernels;
#   2. whole_run: Simulator::run on rigid_free_swing and held_n2, every integrator;
#   3. scipy_reference.py: the same model in NumPy/SciPy on the same scenarios;
#   4. the ratio cranelab/SciPy of this run, and the agreement of the two models' payload positions;
#   5. the controllers and thesis scenarios; 6. sweeps (sweep_throughput, dask_sweep.py).
#
# Usage: bench/run_benchmarks.sh BUILD_DIR        (`make bench` runs it on build/)
# Environment: PYTHON (default /usr/bin/python3, which has SciPy), REPEATS (whole_run, default 7),
# PY_REPEATS (SciPy, default 3), BENCH_MIN_TIME (seconds per kernel repetition, default 0.2),
# BENCH_OUT (where the raw results go; default a new temporary dir).
# Exit status 1 if the SciPy model and cranelab disagree by more than 1e-6 m.
set -euo pipefail

BUILD=${1:?usage: bench/run_benchmarks.sh BUILD_DIR}
PYTHON=${PYTHON:-/usr/bin/python3}
REPEATS=${REPEATS:-7}
PY_REPEATS=${PY_REPEATS:-3}
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT=${BENCH_OUT:-$(mktemp -d -t cranelab-bench.XXXXXX)}
mkdir -p "$OUT"
SCENARIOS=("$ROOT/scenarios/rigid_free_swing.toml" "$ROOT/scenarios/held_n2.toml")

for exe in bench/bench_dynamics bench/whole_run cranelab; do
  [[ -x "$BUILD/$exe" ]] || { echo "run_benchmarks: $BUILD/$exe not found; build first (make build)" >&2; exit 2; }
done
"$PYTHON" -c 'import numpy, scipy' 2>/dev/null || {
  echo "run_benchmarks: $PYTHON cannot import numpy and scipy; use PYTHON=/usr/bin/python3" >&2; exit 2; }

machine() {
  echo "- $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
  echo "- load average (1, 5, 15 min): $(cut -d' ' -f1-3 /proc/loadavg)"
}

echo "# cranelab benchmarks"
echo
echo "Raw results: $OUT"
echo
machine
echo

echo "# 1. Equations of motion (bench_dynamics)"
echo
"$BUILD/bench/bench_dynamics" --benchmark_repetitions=10 --benchmark_report_aggregates_only=true \
  --benchmark_min_time="${BENCH_MIN_TIME:-0.2}" \
  --benchmark_color=false --benchmark_out="$OUT/bench_dynamics.json" --benchmark_out_format=json \
  | tee "$OUT/bench_dynamics.txt"
echo

echo "# 2. Whole runs (whole_run, median of $REPEATS)"
echo
"$BUILD/bench/whole_run" --repeats "$REPEATS" --csv "$OUT/whole_run.csv" --dump-reference "$OUT" \
  "${SCENARIOS[@]}" | tee "$OUT/whole_run.md"

echo "# 3. SciPy reference (scipy_reference.py, median of up to $PY_REPEATS)"
echo
# RK45 is Dormand-Prince 5(4) like cranelab's dopri5, DOP853 Dormand-Prince 8(5,3) like its
# dop853; BDF and LSODA are the implicit/switching methods to set against cvode. LSODA and DOP853
# are left out on held_n2, where LSODA takes as long as BDF and tells nothing more (both about 3e5
# RHS evaluations) and DOP853 is held by the stiff axial mode like RK45 (2e5 evaluations, ~30 s);
# Radau (order 5, like radau5) is run there, where the stiff mode makes it the method to compare.
: > "$OUT/scipy.jsonl"
for scenario in "${SCENARIOS[@]}"; do
  case "$(basename "$scenario")" in
    held_n2.toml) methods=RK45,BDF,Radau ;;
    *) methods=RK45,DOP853,LSODA,BDF ;;
  esac
  "$PYTHON" "$ROOT/bench/scipy_reference.py" --repeats "$PY_REPEATS" --methods "$methods" \
    --reference-dir "$OUT" --cli "$BUILD/cranelab" --json "$OUT/scipy.part.jsonl" "$scenario" \
    | tee -a "$OUT/scipy.md"
  cat "$OUT/scipy.part.jsonl" >> "$OUT/scipy.jsonl"
done
rm -f "$OUT/scipy.part.jsonl"

echo "# 4. cranelab / SciPy (this run)"
echo
status=0
"$PYTHON" - "$OUT/whole_run.csv" "$OUT/scipy.jsonl" <<'EOF' || status=$?
import csv, json, math, sys

crane = {(r["scenario"], r["integrator"], r["settings"], r["output"]): r
         for r in csv.DictReader(open(sys.argv[1]))}
scipy = {(r["scenario"], r["method"], r["rtol"]): r for r in map(json.loads, open(sys.argv[2]))}
scenarios = sorted({k[0] for k in crane}, key=lambda s: [k[0] for k in crane].index(s))
TOLERANCE_M = 1e-6  # required agreement of the payload positions

def sampled(scenario, integrator):
    rows = [r for (s, i, st, o), r in crane.items()
            if s == scenario and i == integrator and o != "end only" and "stability" not in st]
    return rows[0] if rows else None

print("Both sides sample the payload at the scenario's output interval (SciPy: t_eval on the same "
      "times); wall = median. ratio = cranelab wall / SciPy wall.\n")
print("| scenario | cranelab | wall [ms] | SciPy | wall [ms] | ratio cranelab/SciPy | SciPy/cranelab "
      "| final payload difference [m] |")
print("|---|---|---:|---|---:|---:|---:|---:|")
for s in scenarios:
    for integrator, methods in (("dopri5", ("RK45", "LSODA")), ("dop853", ("DOP853",)),
                                ("cvode", ("BDF", "LSODA")), ("radau5", ("Radau",))):
        c = sampled(s, integrator)
        for m in methods:
            p = next((r for (ss, mm, _), r in scipy.items() if ss == s and mm == m and r["rtol"] > 1e-11), None)
            if c is None or p is None:
                continue
            wc, wp = float(c["wall_median_s"]), p["wall_median_s"]
            d = math.hypot(float(c["final_payload_x"]) - p["final_payload"][0],
                           float(c["final_payload_y"]) - p["final_payload"][1])
            print(f"| {s} | {integrator} {c['settings']} | {wc * 1e3:.2f} | {m} rtol {p['rtol']:g} "
                  f"| {wp * 1e3:.0f} | {wc / wp:.2e} | {wp / wc:.0f} | {d:.2e} |")

print("\nModel agreement: SciPy's tight run (rtol 1e-12, atol 1e-14) against cranelab's reference "
      f"(dopri5 rtol 1e-12, atol 1e-14), payload rows at the same times; required <= {TOLERANCE_M:g} m.\n")
print("| scenario | SciPy method | final difference [m] | max difference over the run [m] | verdict |")
print("|---|---|---:|---:|---|")
ok = True
for s in scenarios:
    for (ss, m, rtol), p in scipy.items():
        if ss != s or rtol > 1e-11:
            continue
        dmax = p["max_diff_to_cranelab_reference_m"]
        good = p["status"] == 0 and math.isfinite(dmax) and dmax <= TOLERANCE_M
        ok &= good
        print(f"| {s} | {m} | {p['final_diff_to_cranelab_reference_m']:.2e} | {dmax:.2e} | "
              f"{'agree' if good else 'DISAGREE'} |")
sys.exit(0 if ok else 1)
EOF
echo
echo "## Controllers: one evaluation per law (bench_controllers), medians of 5 repetitions"
"$BUILD/bench/bench_controllers" "$ROOT" --benchmark_min_time="${BENCH_MIN_TIME:-0.2}" \
    --benchmark_out="$OUT/controllers.json" --benchmark_out_format=json | grep -E "_median" || status=1
echo
echo "## Thesis scenarios: whole runs through the CLI (bench/thesis_runs.py)"
"$PYTHON" "$ROOT/bench/thesis_runs.py" "$BUILD/cranelab" --repeats "${REPEATS}" | tee "$OUT/thesis_runs.md" || status=1
echo
echo "## Sweeps: simulated seconds per wall second per core (sweep_throughput), Dask overhead (dask_sweep.py)"
"$BUILD/bench/sweep_throughput" --repeats 3 --runs 300 "$ROOT/scenarios/sweeps/asmc_payload.toml" | tee "$OUT/sweeps.md" || status=1
"$BUILD/bench/sweep_throughput" --repeats 1 --runs 10 "$ROOT/scenarios/sweeps/mu_tip_flexible.toml" | tail -1 | tee -a "$OUT/sweeps.md" || status=1
echo "| sweep | runs | simulated [s] | workers | local [s] | Dask [s] | tasks | Dask / local | Dask sim-s / wall-s / worker |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
PYTHONPATH="$BUILD/python" "$PYTHON" "$ROOT/bench/dask_sweep.py" "$ROOT/scenarios/sweeps/asmc_payload.toml" \
    --repeats 3 2>/dev/null | tee -a "$OUT/sweeps.md" || status=1
echo
echo "Load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
exit $status

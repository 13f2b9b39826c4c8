#!/usr/bin/env bash
# The demo pipeline: run every scenario, draw the figures, print a summary table.
#   usage: scripts/run_demo.sh PATH/TO/cranelab OUT_DIR        (`make demo`)
# Each scenarios/*.toml runs into OUT_DIR/<stem>/, each scenarios/thesis/*.toml (the thesis'
# numerical examples and experiments) into OUT_DIR/thesis/<stem>/, each scenarios/sweeps/*.toml
# (robustness sweeps) into OUT_DIR/sweeps/<stem>/. Exit code 1 of the CLI (the run ended early with
# a status, e.g. free_fall's hoist_length_out_of_range) is a result, not an error: the files are
# written and the demo continues. Exit code 2 (bad input) or any other failure is an error: the
# other scenarios still run, and the script exits 1 at the end.
# Figures and OUT_DIR/index.html: scripts/plot_results.py, with $PYTHON (default /usr/bin/python3,
# which has numpy and matplotlib); it also runs scripts/plot_thesis.py, which draws the thesis'
# figures from the thesis runs into OUT_DIR/thesis/figures/ (a figure whose runs are missing is
# skipped with a note).
set -u

if [ $# -ne 2 ]; then
  echo "usage: $0 PATH/TO/cranelab OUT_DIR" >&2
  exit 2
fi
PYTHON=${PYTHON:-/usr/bin/python3}
SOURCE_DIR=$(cd "$(dirname "$0")/.." && pwd)
CLI=$1
OUT=$2
if [ ! -x "$CLI" ]; then
  echo "run_demo: $CLI is not an executable (build first: cmake --build build)" >&2
  exit 2
fi
mkdir -p "$OUT" || exit 2

shopt -s nullglob
scenarios=("$SOURCE_DIR"/scenarios/*.toml)
thesis_scenarios=("$SOURCE_DIR"/scenarios/thesis/*.toml)
if [ ${#scenarios[@]} -eq 0 ] && [ ${#thesis_scenarios[@]} -eq 0 ]; then
  echo "run_demo: no scenarios in $SOURCE_DIR/scenarios" >&2
  exit 2
fi

errors=0
# run_one SCENARIO DIR LABEL: simulate into DIR; count errors as described above.
run_one() {
  local scenario=$1 dir=$2 label=$3 rc
  local err="$dir.stderr"
  mkdir -p "$(dirname "$dir")" || { errors=$((errors + 1)); return; }
  # Never show a stale result: drop this scenario's previous files and figures first.
  rm -f "$dir"/timeseries.csv "$dir"/summary.json "$dir"/fig_*.png
  "$CLI" simulate "$scenario" -o "$dir" --quiet 2>"$err"
  rc=$?
  case $rc in
    0) echo "run_demo: $label: finished" ;;
    1) echo "run_demo: $label: ended early: $(tr '\n' ' ' <"$err")" ;;
    2) echo "run_demo: ERROR: $label: bad input (exit 2): $(cat "$err")" >&2
       errors=$((errors + 1)) ;;
    *) echo "run_demo: ERROR: $label: exit $rc: $(cat "$err")" >&2
       errors=$((errors + 1)) ;;
  esac
  # Keep warnings (e.g. an indefinite cable_damping) visible; drop the empty files.
  if [ -s "$err" ] && [ $rc -eq 0 ]; then cat "$err" >&2; fi
  rm -f "$err"
}

for scenario in "${scenarios[@]}"; do
  stem=$(basename "$scenario" .toml)
  run_one "$scenario" "$OUT/$stem" "$stem"
done
for scenario in "${thesis_scenarios[@]}"; do
  stem=$(basename "$scenario" .toml)
  run_one "$scenario" "$OUT/thesis/$stem" "thesis/$stem"
done

# The robustness sweeps of scenarios/sweeps/ into OUT_DIR/sweeps/<stem>/ (fresh each time; each
# draws its plots into plots/), then the summary of each printed.
for sweep in "$SOURCE_DIR"/scenarios/sweeps/*.toml; do
  stem=$(basename "$sweep" .toml)
  if "$CLI" sweep "$sweep" -o "$OUT/sweeps/$stem" --fresh --quiet; then
    "$PYTHON" - "$OUT/sweeps/$stem/summary.json" <<'PY' || errors=$((errors + 1))
import json, sys
s = json.load(open(sys.argv[1]))
print(f"sweep {s['sweep']}: {s['samples']} sampled cranes x {len(s['controllers'])} controllers; status counts:")
for c, counts in s["status_counts"].items():
    print(f"  {c:12s} " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
for m in s["summary"]:
    if m["metric"] in ("rms_position_error_x", "max_abs_theta"):
        print(f"  {m['controller']:12s} {m['metric']}: median {m['median']:.4g}, 5-95 % {m['q05']:.4g} .. {m['q95']:.4g}"
              f" ({m['finished']} finished)")
PY
  else
    echo "run_demo: ERROR: sweep $stem failed" >&2
    errors=$((errors + 1))
  fi
done

# Per-run figures, the thesis figures (plot_results.py runs plot_thesis.py) and index.html.
if ! "$PYTHON" "$SOURCE_DIR/scripts/plot_results.py" "$OUT"; then
  echo "run_demo: ERROR: plot_results.py failed" >&2
  errors=$((errors + 1))
fi

echo
echo "Summary ($OUT/index.html):"
"$PYTHON" "$SOURCE_DIR/scripts/plot_results.py" --table "$OUT" || errors=$((errors + 1))

if [ $errors -ne 0 ]; then
  echo "run_demo: $errors error(s)" >&2
  exit 1
fi

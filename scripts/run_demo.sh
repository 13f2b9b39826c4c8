#!/usr/bin/env bash
# The demo pipeline: run every scenario, draw the figures, print a summary table.
#   usage: scripts/run_demo.sh PATH/TO/cranelab OUT_DIR        (`make demo`)
# Each scenarios/*.toml runs into OUT_DIR/<stem>/. Exit code 1 of the CLI (the run ended early with
# a status, e.g. free_fall's hoist_length_out_of_range) is a result, not an error: the files are
# written and the demo continues. Exit code 2 (bad input) or any other failure is an error: the
# other scenarios still run, and the script exits 1 at the end.
# Figures and OUT_DIR/index.html: scripts/plot_results.py, with $PYTHON (default /usr/bin/python3,
# which has numpy and matplotlib).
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
if [ ${#scenarios[@]} -eq 0 ]; then
  echo "run_demo: no scenarios in $SOURCE_DIR/scenarios" >&2
  exit 2
fi

errors=0
for scenario in "${scenarios[@]}"; do
  stem=$(basename "$scenario" .toml)
  dir="$OUT/$stem"
  # Never show a stale result: drop this scenario's previous files and figures first.
  rm -f "$dir"/timeseries.csv "$dir"/summary.json "$dir"/fig_*.png
  "$CLI" simulate "$scenario" -o "$dir" --quiet 2>"$OUT/$stem.stderr"
  rc=$?
  case $rc in
    0) echo "run_demo: $stem: finished" ;;
    1) echo "run_demo: $stem: ended early: $(tr '\n' ' ' <"$OUT/$stem.stderr")" ;;
    2) echo "run_demo: ERROR: $stem: bad input (exit 2): $(cat "$OUT/$stem.stderr")" >&2
       errors=$((errors + 1)) ;;
    *) echo "run_demo: ERROR: $stem: exit $rc: $(cat "$OUT/$stem.stderr")" >&2
       errors=$((errors + 1)) ;;
  esac
  # Keep warnings (e.g. an indefinite cable_damping) visible; drop the empty files.
  if [ -s "$OUT/$stem.stderr" ] && [ $rc -eq 0 ]; then cat "$OUT/$stem.stderr" >&2; fi
  rm -f "$OUT/$stem.stderr"
done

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

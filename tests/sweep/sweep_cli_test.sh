#!/usr/bin/env bash
# `cranelab sweep` end to end: the files and plots, thread-count independence, interrupt (SIGINT)
# and resume to the same rows, and bad input (exit 2, message naming the key).
#   usage: sweep_cli_test.sh PATH/TO/cranelab SOURCE_DIR
set -u
CLI=$1
SRC=$2
PY=/usr/bin/python3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# A small version of the demo sweep: 40 samples, 2 controllers.
sed -e 's/^samples = 200/samples = 40/' -e "s|^base = \"../thesis/|base = \"$SRC/scenarios/thesis/|" \
    "$SRC/scenarios/sweeps/asmc_payload.toml" | "$PY" -c '
import sys
text = sys.stdin.read()
head, *blocks = text.split("[[controller]]")
sys.stdout.write(head + "[[controller]]" + "[[controller]]".join(b for b in blocks if "boundary" not in b))
' > "$work/small.toml"

"$CLI" sweep "$work/small.toml" -o "$work/a" -j 1 -q > "$work/a.log" || fail "sweep -j 1 exit $?: $(cat "$work/a.log")"
for f in runs.csv summary.json summary.csv paired.csv plots/distributions.png plots/paired_differences.png \
         plots/status.png plots/metric_rms_position_error_x.png; do
  [ -s "$work/a/$f" ] || fail "missing $f"
done
[ ! -e "$work/a/runs.csv.partial" ] || fail "runs.csv.partial left behind"
rows=$(($(wc -l < "$work/a/runs.csv") - 1))
[ "$rows" -eq 80 ] || fail "expected 80 rows, found $rows"

"$CLI" sweep "$work/small.toml" -o "$work/b" -j 2 -q --no-plots > /dev/null || fail "sweep -j 2"
cmp -s "$work/a/runs.csv" "$work/b/runs.csv" || fail "runs.csv differs between -j 1 and -j 2"
cmp -s "$work/a/summary.json" "$work/b/summary.json" || fail "summary.json differs between -j 1 and -j 2"

# Interrupt: a bigger sweep, SIGINT after a moment; exit 3 and a partial file, then resume.
sed -e 's/^samples = 40/samples = 400/' "$work/small.toml" > "$work/big.toml"
"$CLI" sweep "$work/big.toml" -o "$work/c" -j 2 -q --no-plots > /dev/null 2> "$work/c.err" &
pid=$!
for _ in $(seq 100); do
  [ -s "$work/c/runs.csv.partial" ] && [ "$(wc -l < "$work/c/runs.csv.partial")" -gt 20 ] && break
  sleep 0.05
done
kill -INT $pid
wait $pid
rc=$?
echo "sweep_cli_test: interrupted sweep exit $rc"
if [ $rc -eq 3 ]; then
  grep -q "run the same command to resume" "$work/c.err" || fail "no resume hint: $(cat "$work/c.err")"
  [ -s "$work/c/runs.csv.partial" ] || fail "no partial file after the interrupt"
  [ ! -e "$work/c/runs.csv" ] || fail "runs.csv written by an interrupted sweep"
elif [ $rc -ne 0 ]; then
  fail "interrupted sweep exit $rc: $(cat "$work/c.err")"
fi
"$CLI" sweep "$work/big.toml" -o "$work/c" -j 2 -q --no-plots > "$work/c2.log" || fail "resume exit $?"
"$CLI" sweep "$work/big.toml" -o "$work/d" -j 2 -q --no-plots > /dev/null || fail "uninterrupted big sweep"
cmp -s "$work/c/runs.csv" "$work/d/runs.csv" || fail "resumed runs.csv differs from an uninterrupted run"

# Bad input: exit 2 and a message naming the key and what is allowed.
printf 'base = "%s/scenarios/thesis/asmc_qa_4_5.toml"\n[design]\nkind = "lhs"\nsamples = 0\n' "$SRC" > "$work/bad.toml"
"$CLI" sweep "$work/bad.toml" -o "$work/e" -q 2> "$work/bad.err"
[ $? -eq 2 ] || fail "bad sweep: expected exit 2"
grep -q "design.samples = 0" "$work/bad.err" || fail "message does not name the key: $(cat "$work/bad.err")"
[ ! -e "$work/e" ] || fail "bad input wrote $work/e"
echo "sweep_cli_test: ok"

#!/usr/bin/env bash
# End-to-end test of the `cranelab` executable (run by CTest).
#   usage: cli_test.sh PATH/TO/cranelab SOURCE_DIR
# Checks exit codes (0 finished, 1 ended early, 2 bad input), that bad input writes nothing and
# names the key, that `model` prints valid JSON with a symmetric M, that `simulate` writes both
# result files, and runs the complete example of docs/scenarios.md with an energy-balance check.
set -u

CRANELAB=$(realpath "$1")
SOURCE_DIR=$(realpath "${2:-$(dirname "$0")/..}")
PYTHON=${PYTHON:-/usr/bin/python3}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/cranelab_cli_test.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
cd "$WORK" || exit 1

failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }

# expect_exit CODE NAME -- command...   (stdout -> $WORK/stdout, stderr -> $WORK/stderr)
expect_exit() {
  local want=$1 name=$2
  shift 3
  "$@" >"$WORK/stdout" 2>"$WORK/stderr"
  local got=$?
  if [ "$got" -ne "$want" ]; then
    fail "$name: exit code $got, expected $want; stderr:"
    cat "$WORK/stderr" >&2
    return 1
  fi
  pass "$name (exit $got)"
}
stderr_has() {
  if grep -qF -- "$2" "$WORK/stderr"; then pass "$1: stderr names '$2'"; else
    fail "$1: stderr lacks '$2':"
    cat "$WORK/stderr" >&2
  fi
}

# --- version and usage errors -----------------------------------------------------------------
expect_exit 0 "--version" -- "$CRANELAB" --version
grep -q '^cranelab [0-9]' "$WORK/stdout" || fail "--version prints '$(cat "$WORK/stdout")'"
expect_exit 2 "no subcommand" -- "$CRANELAB"
stderr_has "no subcommand" "cranelab: error:"
expect_exit 2 "unknown subcommand" -- "$CRANELAB" fly x.toml
stderr_has "unknown subcommand" "cranelab: error:"
expect_exit 2 "missing scenario file" -- "$CRANELAB" simulate "$WORK/nonexistent.toml"
stderr_has "missing scenario file" "nonexistent.toml"

# --- bad scenarios: exit 2, the key is named, nothing is written --------------------------------
mkdir -p bad && cd bad || exit 1
printf '[plant]\nmodes = 2\n[simulation]\nduration = 1\ndurration = 2\n' >typo.toml
expect_exit 2 "unknown key" -- "$CRANELAB" simulate typo.toml
stderr_has "unknown key" "typo.toml:5: unknown key 'simulation.durration'"
printf '[plant]\npayload_mass = -5\n[simulation]\nduration = 1\n' >range.toml
expect_exit 2 "out of range" -- "$CRANELAB" simulate range.toml -o "$WORK/bad/explicit_dir"
stderr_has "out of range" "range.toml:2: plant.payload_mass = -5"
printf '[initial]\nq_offset = [0, 0]\n[simulation]\nduration = 1\n' >size.toml
expect_exit 2 "wrong array size" -- "$CRANELAB" simulate size.toml
stderr_has "wrong array size" "initial.q_offset"
printf '[simulation\nduration = 1\n' >syntax.toml
expect_exit 2 "syntax error" -- "$CRANELAB" simulate syntax.toml
stderr_has "syntax error" "syntax.toml:1:"
printf '[plant]\nmodes = 1\n' >no_duration.toml
expect_exit 2 "no duration" -- "$CRANELAB" simulate no_duration.toml
stderr_has "no duration" "no_duration.toml: simulation.duration is required to simulate"
if [ -n "$(find . -mindepth 1 ! -name '*.toml' -print -quit)" ]; then
  fail "bad scenarios wrote files:"
  find . -mindepth 1 ! -name '*.toml' >&2
else
  pass "bad scenarios wrote nothing (no out/, no -o directory)"
fi
cd "$WORK" || exit 1

# --- model --------------------------------------------------------------------------------------
printf '[plant]\nmodes = 2\ncable_damping_ratio = 0.02\n[simulation]\nduration = 1\n' >plant.toml
expect_exit 0 "model" -- "$CRANELAB" model plant.toml \
  --state=-0.1,1,0.05,0.09,-0.02,0.5,0.1,0.2,0.01,0 --input 10,480
if "$PYTHON" - "$WORK/stdout" <<'EOF'; then pass "model JSON: valid, M symmetric, keys present"; else fail "model JSON"; fi
import json, math, sys
d = json.load(open(sys.argv[1]))
for key in ["M", "K", "D", "f_non", "qddot", "energy", "payload_position", "payload_velocity",
            "tension", "hoist_length"]:
    assert key in d, key
M = d["M"]
n = len(M)
assert n == 5 and all(len(row) == n for row in M), "M is not 5 x 5"
# Symmetric to round-off: the model fills both triangles from the same expressions.
scale = max(abs(x) for row in M for x in row)
asym = max(abs(M[i][j] - M[j][i]) for i in range(n) for j in range(n))
assert asym <= 1e-12 * scale, f"M asymmetric by {asym}"
e = d["energy"]
assert abs(e["total"] - (e["kinetic"] + e["elastic"] + e["gravity"])) <= 1e-9 * abs(e["total"])
assert abs(d["hoist_length"] - (5.0 - 0.1 * 1.0)) < 1e-12, d["hoist_length"]
EOF
printf '[plant]\nmodes = 1\n' >plant_only.toml  # the model needs no [simulation]
expect_exit 0 "model without a duration" -- "$CRANELAB" model plant_only.toml --state 0,1,0,0,0,0,0,0
expect_exit 2 "model: wrong --state count" -- "$CRANELAB" model plant.toml --state 1,2,3
stderr_has "model: wrong --state count" "--state has 3 numbers; required: 10"
expect_exit 2 "model: non-number in --state" -- "$CRANELAB" model plant.toml --state 0,1,x,0,0,0,0,0,0,0
stderr_has "model: non-number in --state" "'x' is not a finite number"

# --- simulate: a small valid scenario ------------------------------------------------------------
cat >small.toml <<'EOF'
[plant]
modes = 1
[initial]
phi = 1.0
q_offset = [0, 0, 0.05, 0]
[input]
tau = { type = "holding" }
[simulation]
duration = 0.5
[output]
interval = 0.05
EOF
expect_exit 0 "simulate small" -- "$CRANELAB" simulate small.toml -o "$WORK/small_out"
grep -q "finished" "$WORK/stdout" || fail "simulate small: status line '$(cat "$WORK/stdout")'"
for f in timeseries.csv summary.json; do
  [ -s "$WORK/small_out/$f" ] && pass "simulate small wrote $f" || fail "simulate small: no $f"
done
ls "$WORK/small_out" | grep -q tmp && fail "temporary files left in small_out"

# Energy balance E(T) - E(0) - W_in + W_diss = 0 to integration accuracy. The integrator's rtol is
# 1e-8; 1e-6 of the energy scale leaves a margin of 100 for accumulation over the steps.
check_run() {
  "$PYTHON" - "$1" "$2" <<'EOF'
import csv, json, sys
d = json.load(open(sys.argv[1] + "/summary.json"))
assert d["status"] == sys.argv[2], f"status {d['status']}: {d['reason']}"
rows = list(csv.reader(open(sys.argv[1] + "/timeseries.csv")))
assert rows[0][0] == "t [s]", rows[0][:3]
assert d["samples"] == len(rows) - 1, (d["samples"], len(rows) - 1)
assert all(len(r) == len(rows[0]) for r in rows), "ragged CSV"
if sys.argv[2] == "finished":
    assert abs(float(rows[-1][0]) - d["duration"]) < 1e-9, rows[-1][0]
    e = d["energy_balance"]
    scale = max(abs(e["initial_energy"]), abs(e["final_energy"]), abs(e["work_in"]),
                abs(e["dissipated"]))
    assert abs(e["residual"]) <= 1e-6 * scale, f"energy residual {e['residual']} J (scale {scale} J)"
EOF
}
check_run "$WORK/small_out" finished && pass "simulate small: summary, CSV and energy balance" ||
  fail "simulate small: summary/CSV/energy balance"

# --- simulate: a run that ends early exits 1 and still writes its files -------------------------
printf '[initial]\nphi = 1.0\n[simulation]\nduration = 1\n' >falling.toml  # no holding torque
expect_exit 1 "simulate ending early" -- "$CRANELAB" simulate falling.toml --quiet -o "$WORK/falling_out"
"$PYTHON" -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["status"] != "finished"' \
  "$WORK/falling_out/summary.json" && pass "early end: status in summary.json" ||
  fail "early end: summary.json"

# --- an opted-in indefinite D_ee warns once, although the run builds two models (plant, design) ---
sed 's/^duration = .*/duration = 0.5/' "$SOURCE_DIR/scenarios/thesis/mu_tip_3_4.toml" >indefinite.toml
expect_exit 0 "indefinite D_ee opted in" -- "$CRANELAB" simulate indefinite.toml --quiet -o "$WORK/indef_out"
warnings=$(grep -c "plant.cable_damping is indefinite" "$WORK/stderr")
[ "$warnings" -eq 1 ] && pass "indefinite D_ee: warned once" ||
  fail "indefinite D_ee: $warnings warnings, expected 1"

# --- the complete example of docs/scenarios.md ---------------------------------------------------
"$PYTHON" - "$SOURCE_DIR/docs/scenarios.md" >example.toml <<'EOF'
import re, sys
text = open(sys.argv[1]).read()
tail = text[text.index("<!-- cli_test: complete example -->"):]
sys.stdout.write(re.search(r"```toml\n(.*?)```", tail, re.S).group(1))
EOF
expect_exit 0 "docs example" -- "$CRANELAB" simulate example.toml
check_run "$WORK/out/complete_example" finished && pass "docs example: energy balance" ||
  fail "docs example: summary/CSV/energy balance"

if [ "$failures" -ne 0 ]; then
  echo "$failures check(s) failed" >&2
  exit 1
fi
echo "all CLI checks passed"

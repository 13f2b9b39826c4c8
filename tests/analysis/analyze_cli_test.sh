#!/bin/bash
# Smoke test of `cranelab analyze`: each analysis with --json on a scenario; checks the documented
# keys (docs/analysis.md) with /usr/bin/python3, the CSV/PNG files, and that bad input exits with 2.
# Usage: analyze_cli_test.sh CRANELAB_BINARY SOURCE_DIR
set -euo pipefail
cli="$1"
src="$2"
py=/usr/bin/python3
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
scenario="$src/scenarios/held_n2.toml"
export CRANELAB_PLOT_SCRIPT="$src/scripts/plot_analysis.py"

check() {  # check NAME JSONFILE KEY...
  local name="$1" file="$2"
  shift 2
  "$py" - "$file" "$@" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
missing = [k for k in sys.argv[2:] if k not in d]
if missing:
    sys.exit("missing keys: %s" % missing)
PY
  echo "ok: $name"
}

# mass-bounds on the Section 3.4 plant (the scenario's [plant] with L = 30 m here).
"$cli" analyze mass-bounds "$scenario" --json -o "$out/mb" --theta-points 61 --phi-points 41 > "$out/mb.json"
check mass-bounds "$out/mb.json" min_eig_Mbar delta_theta delta_phi delta_theta_rho delta_phi_rho grid method thesis
"$py" - "$out/mb.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["min_eig_Mbar"] > 0, d["min_eig_Mbar"]
for k in ("delta_theta", "delta_phi", "delta_theta_rho", "delta_phi_rho"):
    assert d[k] > 0, k
PY
test -s "$out/mb/mass_bounds_grid.csv"
test -s "$out/mb/extrema.csv"
test -s "$out/mb/results.json"
test -s "$out/mb/mass_bounds.png"
echo "ok: mass-bounds files"

"$cli" analyze modes "$scenario" --json --length 5 -o "$out/modes" > "$out/modes.json"
check modes "$out/modes.json" holding_torque free held clamped convergence damping_check
"$py" - "$out/modes.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for bc in ("free", "held", "clamped"):
    w = d[bc]["frequencies_rad_s"]; z = d[bc]["damping_ratios"]
    assert len(w) == len(z) and len(w) > 0, bc
    assert all(a <= b for a, b in zip(w, w[1:])), "not ascending: %s" % bc
assert d["holding_torque"] > 0
PY
test -s "$out/modes/modes.csv"
test -s "$out/modes/A_free.csv"
test -s "$out/modes/convergence.png"
echo "ok: modes files"

"$cli" analyze mu "$scenario" --json --mu-points 6 --length-points 2 --no-plots -o "$out/mu" > "$out/mu.json"
check mu "$out/mu.json" mu_max mu_recommended thesis_mu method
"$py" - "$out/mu.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert 0 < d["mu_max"] <= 1 and d["mu_recommended"] <= d["mu_max"], d
PY
test -s "$out/mu/bode.csv"
echo "ok: mu files"

# Bad input: exit code 2 and a message naming the option.
set +e
"$cli" analyze modes "$scenario" --length -3 > /dev/null 2> "$out/err.txt"
rc=$?
set -e
[ "$rc" -eq 2 ] || { echo "expected exit 2, got $rc"; exit 1; }
grep -q -- "--length" "$out/err.txt"
echo "ok: bad input rejected"

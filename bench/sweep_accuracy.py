#!/usr/bin/python3
"""How far a sweep's metrics are from the same sweep run tighter.

Runs a sweep file as it is, and again with its [set.simulation] integrator and tolerances
(and every controller's own `simulation = { ... }` line) replaced by a reference setting (default: CVODE at rtol 1e-9, atol 1e-11), then compares the two
runs.csv files row by row: runs whose status differs, and per controller the largest and the
median relative difference of every metric over the runs both finished. Extra settings given
with --variant (integrator:rtol:atol, with ":patient" for radau5_patient_newton) are run and
compared too. This is the check docs/sweeps.md quotes for scenarios/sweeps/asmc_payload.toml:

    /usr/bin/python3 bench/sweep_accuracy.py build/cranelab scenarios/sweeps/asmc_payload.toml \\
        --variant cvode:1e-6:1e-8
"""
import argparse
import csv
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile

SIMULATION_KEYS = ("integrator", "rtol", "atol", "radau5_patient_newton", "radau5_jacobian_reuse")


def with_setting(text, source, spec):
    """The sweep file's text with [set.simulation]'s integrator and tolerances set by spec."""
    parts = spec.split(":")
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "patient"):
        sys.exit(f"sweep_accuracy: setting {spec!r}: expected integrator:rtol:atol[:patient]")
    integrator, rtol, atol = parts[:3]
    lines = [f'integrator = "{integrator}"', f"rtol = {rtol}", f"atol = {atol}"]
    if len(parts) == 4:
        lines.append("radau5_patient_newton = true")
    header = text.find("[set.simulation]")
    if header < 0:
        sys.exit(f"sweep_accuracy: {source} has no [set.simulation] table")
    body_start = header + len("[set.simulation]\n")
    next_table = re.search(r"^\[", text[body_start:], re.MULTILINE)
    body_end = body_start + next_table.start() if next_table else len(text)
    kept = [line for line in text[body_start:body_end].splitlines()
            if line.split("=")[0].strip() not in SIMULATION_KEYS]
    body = "\n".join(kept + lines) + "\n"
    text = text[:body_start] + body + text[body_end:]
    # A controller's own [simulation] keys (its entry's one-line `simulation = { ... }`) give way
    # to the setting too.
    return re.sub(r"^simulation = \{.*\}\n", "", text, flags=re.MULTILINE)


def with_absolute_base(text, source):
    """The text with its base made absolute: the base is relative to the sweep file, which the
    copies this script runs do not sit beside."""
    return re.sub(r'^base = "([^"]+)"',
                  lambda m: f'base = "{(source.parent / m.group(1)).resolve()}"', text,
                  count=1, flags=re.MULTILINE)


def run_sweep(cranelab, sweep_file, out_dir):
    subprocess.run([cranelab, "sweep", str(sweep_file), "-o", str(out_dir), "--quiet",
                    "--no-plots", "--fresh"], check=True)
    with open(out_dir / "runs.csv", newline="") as f:
        return {(r["controller"], r["sample"]): r for r in csv.DictReader(f)}


def compare(reference, runs, metrics, label):
    differing = [k for k in reference if reference[k]["status"] != runs[k]["status"]]
    print(f"{label}: {len(differing)} of {len(reference)} runs end with another status")
    for controller in dict.fromkeys(k[0] for k in reference):
        both = [k for k in reference if k[0] == controller
                and reference[k]["status"] == runs[k]["status"] == "finished"]
        if not both:
            print(f"  {controller}: no run finished in both")
            continue
        worst = {}
        every = []
        for m in metrics:
            errors = [abs(float(runs[k][m]) - float(reference[k][m]))
                      / max(abs(float(reference[k][m])), sys.float_info.min) for k in both]
            worst[m] = max(errors)
            every += errors
        top = max(worst, key=worst.get)
        print(f"  {controller}: {len(both)} finished in both; largest relative difference "
              f"{worst[top]:.2e} ({top}), median {statistics.median(every):.1e}; per metric: "
              + ", ".join(f"{m} {v:.1e}" for m, v in worst.items()))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cranelab", help="the cranelab binary")
    parser.add_argument("sweep", type=pathlib.Path, help="sweep file")
    parser.add_argument("--reference", default="cvode:1e-9:1e-11",
                        help="integrator:rtol:atol[:patient] of the reference (%(default)s)")
    parser.add_argument("--variant", action="append", default=[],
                        help="another setting to compare (repeatable)")
    args = parser.parse_args()
    text = args.sweep.read_text()
    metric_list = re.search(r"^metrics = \[(.*?)\]", text, re.MULTILINE | re.DOTALL)
    if not metric_list:
        sys.exit(f"sweep_accuracy: {args.sweep} lists no metrics")
    metrics = re.findall(r'"([^"]+)"', metric_list.group(1))
    with tempfile.TemporaryDirectory(prefix="sweep_accuracy_") as tmp:
        tmp = pathlib.Path(tmp)

        def run(label, spec):
            sweep_file = tmp / f"{label}.toml"
            given = with_setting(text, args.sweep, spec) if spec else text
            sweep_file.write_text(with_absolute_base(given, args.sweep))
            return run_sweep(args.cranelab, sweep_file, tmp / label)

        reference = run("reference", args.reference)
        compare(reference, run("as_given", None), metrics,
                f"{args.sweep.name} as given, against {args.reference}")
        for k, spec in enumerate(args.variant):
            compare(reference, run(f"variant{k}", spec), metrics, f"{spec}, against {args.reference}")


if __name__ == "__main__":
    main()

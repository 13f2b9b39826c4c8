"""simulate() against the CLI: the same scenario gives the same numbers, to the full precision the CLI
prints (17 significant digits, which round-trip every double), and Result.write() writes the CLI's
files."""

import csv
import json
import math

import numpy as np
import pytest

import cranelab
from conftest import SOURCE_DIR, run_cli, with_duration

HOISTING = SOURCE_DIR / "scenarios" / "hoisting.toml"
FREE_FALL = SOURCE_DIR / "scenarios" / "free_fall.toml"


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    names = [h.split(" [")[0] for h in header]
    units = [h.split(" [")[1][:-1] if " [" in h else "" for h in header]
    return names, units, np.array([[float(x) for x in r] for r in rows[1:]])


def cli_run(cli, scenario_file, out_dir):
    proc = run_cli(cli, "simulate", scenario_file, "-o", out_dir, "--quiet")
    names, units, data = read_csv(out_dir / "timeseries.csv")
    with open(out_dir / "summary.json") as f:
        summary = json.load(f)
    return proc.returncode, names, units, data, summary


def json_number(x):
    return float(x) if not isinstance(x, str) else {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}[x]


def assert_same_as_cli(result, names, units, data, summary):
    assert result.names == names
    assert [result.units[n] for n in names] == units
    assert result.data.shape == data.shape
    np.testing.assert_array_equal(result.data, data)  # exact: the CLI prints 17 significant digits
    assert result.status == summary["status"] and result.reason == summary["reason"]
    assert result.final_time == summary["final_time"]
    np.testing.assert_array_equal(result.final_state, summary["final_state"])
    for key in ("steps", "rejected_steps", "rhs_evaluations", "jacobian_evaluations"):
        assert result.stats[key] == summary[key], key
    cli_metrics = {k: json_number(v) for k, v in summary.get("metrics", {}).items()}
    assert sorted(result.metrics) == sorted(cli_metrics)  # summary.json sorts its keys
    for key, value in cli_metrics.items():
        np.testing.assert_array_equal(result.metrics[key], value, err_msg=key)


def test_closed_loop_run_equals_cli(cli, short_asmc_file, tmp_path):
    path = short_asmc_file.with_name("asmc_10s.toml")
    path.write_text(with_duration(short_asmc_file.read_text(), 10.0))  # includes a move (7 s to 14 s)
    code, names, units, data, summary = cli_run(cli, path, tmp_path / "cli")
    assert code == 0
    result = cranelab.simulate(cranelab.load_scenario(path))
    assert result.finished and result.rows == 1001
    assert result.metrics["max_position_error_x"] > 0.0  # the move happened
    assert_same_as_cli(result, names, units, data, summary)


def test_open_loop_flexible_run_equals_cli(cli, tmp_path):
    code, names, units, data, summary = cli_run(cli, HOISTING, tmp_path / "cli")
    assert code == 0
    result = cranelab.load_scenario(HOISTING).simulate()
    assert result.metrics == {}
    assert_same_as_cli(result, names, units, data, summary)


def test_early_end_equals_cli(cli, tmp_path):
    code, names, units, data, summary = cli_run(cli, FREE_FALL, tmp_path / "cli")
    assert code == 1  # ended early: files written, status says why
    result = cranelab.simulate(cranelab.load_scenario(FREE_FALL))
    assert not result.finished and result.status == "hoist_length_out_of_range"
    assert "hoist length" in result.reason and result.final_time < 10.0
    assert_same_as_cli(result, names, units, data, summary)


def test_write_is_the_cli_writer(cli, tmp_path):
    run_cli(cli, "simulate", HOISTING, "-o", tmp_path / "cli", "--quiet")
    result = cranelab.simulate(cranelab.load_scenario(HOISTING))
    result.write(tmp_path / "py")
    assert (tmp_path / "py" / "timeseries.csv").read_bytes() == (tmp_path / "cli" / "timeseries.csv").read_bytes()
    assert result.timeseries_csv() == (tmp_path / "py" / "timeseries.csv").read_text()
    with open(tmp_path / "cli" / "summary.json") as f:
        cli_summary = json.load(f)
    with open(tmp_path / "py" / "summary.json") as f:
        py_summary = json.load(f)
    assert py_summary.pop("wall_time_s") == result.wall_time_s
    cli_summary.pop("wall_time_s")
    assert py_summary == cli_summary
    assert result.summary()["energy_balance"] == py_summary["energy_balance"]
    blocked = tmp_path / "file"
    blocked.write_text("")
    with pytest.raises(OSError):
        result.write(blocked / "sub")  # a path through a regular file


def test_result_views(short_asmc_file):
    sc = cranelab.scenario(cranelab.load_scenario(short_asmc_file), simulation={"duration": 9.0})
    r = cranelab.simulate(sc)
    cols = r.columns
    assert list(cols) == r.names and r.data.shape == (r.rows, len(r.names))
    np.testing.assert_array_equal(r.t, cols["t"])
    np.testing.assert_array_equal(r.t, np.arange(r.rows) * 0.01)
    assert r.dof == 3 and r.q.shape == (r.rows, 3) and r.qdot.shape == (r.rows, 3)
    for k, n in enumerate(["x_a", "phi", "theta"]):
        np.testing.assert_array_equal(r.q[:, k], cols[n])
    for k, n in enumerate(["xdot_a", "phidot", "thetadot"]):
        np.testing.assert_array_equal(r.qdot[:, k], r[n])
    np.testing.assert_array_equal(r.rho, np.column_stack([cols["payload_x"], cols["payload_y"]]))
    np.testing.assert_array_equal(r.rhodot, np.column_stack([cols["payload_vx"], cols["payload_vy"]]))
    np.testing.assert_array_equal(r.inputs, np.column_stack([cols["f"], cols["tau"]]))
    np.testing.assert_array_equal(r.rho_d, np.column_stack([cols["rho_d_x"], cols["rho_d_y"]]))
    np.testing.assert_array_equal(r.energy, r.column("energy"))
    assert r.units["tau"] == "N m" and r.units["t"] == "s"
    names = [n for n, _ in cranelab.make_controller(sc).state_names]
    assert r.controller_state_names == names and len(names) == 12
    np.testing.assert_array_equal(r.controller_states, np.column_stack([cols[n] for n in names]))
    assert r.controller_diagnostic_names == [n for n, _ in cranelab.make_controller(sc).diagnostic_names]
    assert r.controller_diagnostics.shape == (r.rows, len(r.controller_diagnostic_names))
    assert "supply" in r and "no_such_column" not in r
    with pytest.raises(KeyError, match="no_such_column"):
        r["no_such_column"]
    with pytest.raises(ValueError):
        r.q[0, 0] = 1.0  # read-only views of the result
    copy = np.array(r.q)
    copy[0, 0] = 1.0
    assert r.scenario.name == sc.name
    # Energy balance of the run (docs/scenarios.md: summary.json energy_balance)
    e, w, d = r.energy, cols["work_in"], cols["dissipated"]
    assert abs((e[-1] - e[0]) - (w[-1] - w[0]) + (d[-1] - d[0])) < 1e-6 * max(1.0, abs(w[-1]))
    assert r.wall_time_s > 0.0 and r.stats["steps"] > 0


def test_views_outlive_the_result():
    q = cranelab.simulate(cranelab.load_scenario(HOISTING)).q  # the Result itself is gone
    assert np.isfinite(q).all() and q.shape[1] == 5

"""cranelab.sweep(): the same rows as `cranelab sweep`, locally and on a Dask LocalCluster of two
worker processes, for any batch size; resuming a partial directory; errors as ValueError."""

import logging
import subprocess

import numpy as np
import pytest

import cranelab

from conftest import SOURCE_DIR

# Six cranes x two laws on a 2 s manoeuvre: ~1 ms per run.
SWEEP = f"""base = "{SOURCE_DIR / 'scenarios' / 'thesis' / 'asmc_qa_4_5.toml'}"
metrics = ["rms_position_error_x", "max_abs_theta", "peak_abs_f"]
[set.trajectory]
table = [[0, 2, 0, 5, 1, 4.5]]
[set.simulation]
duration = 2.0
rtol = 1e-5
atol = 1e-7
[set.output]
interval = 0.05
[set.initial]
q_offset = [0.0, 0.0, 0.0]
[design]
kind = "lhs"
samples = 6
seed = 11
[[factor]]
key = "plant.payload_mass"
range = [-50.0, 700.0]
[[factor]]
name = "sway0"
key = "initial.q_offset[2]"
range = [-0.01, 0.01]
[[controller]]
name = "qa"
law = "asmc_qa"
[[controller]]
name = "rho_a"
law = "asmc_rho_a"
"""


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "small.toml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def cli_dir(sweep_file, cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli")
    subprocess.run([str(cli), "sweep", str(sweep_file), "-o", str(out), "-q", "--no-plots", "-j", "2"],
                   check=True, capture_output=True)
    return out


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    logging.getLogger("distributed").setLevel(logging.ERROR)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.ERROR)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_local_sweep_writes_the_cli_files(sweep_file, cli_dir, tmp_path):
    result = cranelab.sweep(sweep_file, tmp_path / "py", threads=1)
    assert result.complete and result.resumed == 0
    assert (tmp_path / "py" / "runs.csv").read_bytes() == (cli_dir / "runs.csv").read_bytes()
    assert (tmp_path / "py" / "summary.json").read_bytes() == (cli_dir / "summary.json").read_bytes()


def test_result_columns_follow_the_plan(sweep_file):
    result = cranelab.sweep(sweep_file)
    plan = result.plan
    runs = result.runs
    assert list(runs["run"]) == list(range(plan.runs))
    assert list(runs["controller"]) == ["qa", "rho_a"] * plan.samples
    np.testing.assert_array_equal(runs["plant.payload_mass"], plan.values[runs["sample"], 0])
    # A negative sampled payload mass is a recorded run, never dropped.
    negative = runs["plant.payload_mass"] < 0
    assert negative.any()
    assert all(runs["status"][negative] == "invalid_scenario")
    assert all("payload_mass" in r for r in runs["reason"][negative])
    assert all(runs["status"][~negative] == "finished")
    # The metrics of a run are those of its scenario simulated directly.
    k = int(np.flatnonzero(~negative)[0])
    direct = cranelab.simulate(plan.scenario(k))
    assert runs["rms_position_error_x"][k] == direct.metrics["rms_position_error_x"]
    # Paired: the two laws of a sample see the same crane; designed on the nominal one.
    a, b = plan.scenario(k - k % 2), plan.scenario(k - k % 2 + 1)
    assert a.plant.payload_mass == b.plant.payload_mass
    assert a.controller["design"].payload_mass == 500.0


def test_dask_gives_the_local_rows_for_any_batch_size(sweep_file, cli_dir, client, tmp_path):
    local = cranelab.sweep(sweep_file)
    for batch_size in (1, 5, 100):
        out = tmp_path / f"dask{batch_size}"
        result = cranelab.sweep(sweep_file, out, client=client, batch_size=batch_size)
        assert result.complete
        assert result.batches == -(-12 // batch_size)
        assert (out / "runs.csv").read_bytes() == (cli_dir / "runs.csv").read_bytes()
        assert (out / "summary.json").read_bytes() == (cli_dir / "summary.json").read_bytes()
        for key in ("run", "final_time", "rms_position_error_x", "peak_abs_f"):
            np.testing.assert_array_equal(result.runs[key], local.runs[key])
        assert result.summary == local.summary
    # The tasks ran in the worker processes, not here.
    assert len(client.scheduler_info()["workers"]) == 2


def test_dask_resumes_a_partial_directory(sweep_file, cli_dir, client, tmp_path):
    plan = cranelab.load_sweep(sweep_file)
    out = tmp_path / "partial"
    writer = cranelab.SweepWriter(plan, str(out))
    writer.append(plan, cranelab._cranelab.run_sweep_items(plan, 0, 5))
    del writer
    assert (out / "runs.csv.partial").exists()
    seen = []
    result = cranelab.sweep(sweep_file, out, client=client, batch_size=3,
                            progress=lambda done, total, failures: seen.append(done))
    assert result.resumed == 5 and result.complete
    assert seen[-1] == 12 and seen == sorted(seen) and seen[0] > 5
    assert (out / "runs.csv").read_bytes() == (cli_dir / "runs.csv").read_bytes()
    assert not (out / "runs.csv.partial").exists()


def test_errors_are_value_errors_naming_the_key(tmp_path):
    with pytest.raises(ValueError, match="cannot open"):
        cranelab.sweep(tmp_path / "missing.toml")
    bad = SWEEP.replace('key = "plant.payload_mass"', 'key = "plant.payload_mss"')
    with pytest.raises(cranelab.SweepError, match="plant.payload_mss"):
        cranelab.sweep(bad)
    with pytest.raises(ValueError, match="design.samples = 0"):
        cranelab.parse_sweep(SWEEP.replace("samples = 6", "samples = 0"))
    other = tmp_path / "other"
    plan = cranelab.parse_sweep(SWEEP)
    cranelab.SweepWriter(plan, str(other)).append(plan, cranelab._cranelab.run_sweep_items(plan, 0, 2))
    with pytest.raises(ValueError, match="another sweep plan"):
        cranelab.sweep(SWEEP.replace("seed = 11", "seed = 12"), other)


def test_a_dict_sweep_gives_the_file_sweep_rows(sweep_file, cli_dir, client, tmp_path):
    import tomllib

    document = tomllib.loads(SWEEP)
    local = cranelab.sweep(document, tmp_path / "dict")
    from_file = cranelab.sweep(sweep_file)
    # The same rows; only the reasons of rejected samples name another source ("<dict>").
    for key in from_file.runs:
        if key != "reason":
            np.testing.assert_array_equal(local.runs[key], from_file.runs[key])
    assert all(r.startswith("<dict>") for r in local.runs["reason"][local.runs["status"] == "invalid_scenario"])
    assert local.plan.fingerprint == from_file.plan.fingerprint
    remote = cranelab.sweep(document, client=client, batch_size=4)
    np.testing.assert_array_equal(remote.runs["peak_abs_f"], local.runs["peak_abs_f"])
    document["design"]["samples"] = -1
    with pytest.raises(ValueError, match=r"design.samples = -1"):
        cranelab.sweep(document)


def test_ctrl_c_stops_a_local_sweep_and_it_resumes(tmp_path):
    import os
    import signal
    import threading

    big = SWEEP.replace("samples = 6", "samples = 3000")
    out = tmp_path / "interrupted"
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            cranelab.sweep(big, out, threads=2)
    finally:
        timer.cancel()
    assert (out / "runs.csv.partial").exists() and not (out / "runs.csv").exists()
    rows = len((out / "runs.csv.partial").read_text().splitlines()) - 1
    assert 0 < rows < 6000
    # A progress callback that raises stops it as well; the exception reaches the caller.
    def stop(done, total, failures):
        raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        cranelab.sweep(big, out, threads=2, progress=stop)
    resumed = cranelab.sweep(big, out, threads=2)
    assert resumed.complete and resumed.resumed >= rows


def test_dask_workers_see_an_edited_base_scenario(client, tmp_path):
    base = tmp_path / "base.toml"
    base.write_text((SOURCE_DIR / "scenarios" / "thesis" / "asmc_qa_4_5.toml").read_text())
    text = SWEEP.replace(f'base = "{SOURCE_DIR / "scenarios" / "thesis" / "asmc_qa_4_5.toml"}"', f'base = "{base}"')
    text = text.replace("[set.simulation]\nduration = 2.0\n", "[set.simulation]\n")
    base.write_text(base.read_text().replace("duration = 63.0", "duration = 2.0"))
    first = cranelab.sweep(text, client=client, batch_size=4)
    base.write_text(base.read_text().replace("duration = 2.0", "duration = 1.5"))
    second = cranelab.sweep(text, client=client, batch_size=4)
    ok = first.runs["status"] == "finished"
    assert set(first.runs["final_time"][ok]) == {2.0}
    assert set(second.runs["final_time"][ok]) == {1.5}
    assert first.plan.fingerprint != second.plan.fingerprint

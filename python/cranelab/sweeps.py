"""Robustness sweeps from Python: cranelab.sweep() (docs/sweeps.md, docs/python.md).

The same semantics as `cranelab sweep`: the plan (design, pairing, nominal design) comes from the
C++ library, every run depends only on the plan and its index, and with an output directory the
rows are appended in run order to DIR/runs.csv.partial, resumed after an interruption and renamed
to DIR/runs.csv with the summary when complete. Locally the runs go to the C++ thread pool; given
a dask.distributed.Client they go to the cluster as tasks of `batch_size` consecutive runs, each
task rebuilding the plan from the sweep file's text once per worker process.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from . import _cranelab


@dataclass
class SweepResult:
    """The outcome of cranelab.sweep().

    plan: the SweepPlan. runs: one entry per run, in run order, as numpy arrays: run, sample,
    controller (names), one array per factor (by factor name), status, final_time, one array per
    metric, reason. summary: per controller and metric statistics ("summary"), paired differences
    against the reference with bootstrap intervals ("paired_differences") and "status_counts", as
    in summary.json. complete: False if not every run has a row. resumed: rows taken from an
    earlier, interrupted call. wall_time_s: of the runs made in this call.
    """

    plan: object
    runs: dict
    summary: dict
    complete: bool
    resumed: int = 0
    wall_time_s: float = 0.0
    directory: str | None = None
    batches: int = field(default=0)

    def __repr__(self):
        n = len(self.runs["run"])
        return (f"<cranelab.SweepResult {self.plan.name}: {n}/{self.plan.runs} runs, "
                f"complete={self.complete}>")


def _load_plan(sweep, base_dir):
    """A SweepPlan, and the spec a Dask worker rebuilds it from: (kind, source, base_dir,
    fingerprint) with kind "text" (source: TOML text, name) or "dict" (source: the document)."""
    if isinstance(sweep, Mapping):
        document = copy.deepcopy(dict(sweep))
        base = os.path.abspath(base_dir or ".")
        plan = _cranelab._sweep_from_dict(document, "<dict>", base)
        return plan, ("dict", (document, "<dict>"), base, plan.fingerprint)
    if isinstance(sweep, _cranelab.SweepPlan):
        path = sweep.source
        if not os.path.isfile(path):
            raise ValueError(f"{path}: a SweepPlan given to sweep() must come from a file (load_sweep), "
                             "so that Dask workers can rebuild it; pass the path or the TOML text instead")
        sweep = path
    sweep = os.fspath(sweep)
    if "\n" not in sweep and os.path.exists(sweep):
        with open(sweep, encoding="utf-8") as f:
            text = f.read()
        source, base = (text, sweep), os.path.dirname(os.path.abspath(sweep))
    else:
        if "\n" not in sweep and sweep.endswith(".toml"):
            raise ValueError(f"{sweep}: cannot open the sweep file: no such file")
        source, base = (sweep, "<string>"), os.path.abspath(base_dir or ".")
    plan = _cranelab.parse_sweep(source[0], source[1], base)
    return plan, ("text", source, base, plan.fingerprint)


# Per worker process: the plans of recent sweeps, by fingerprint (which covers the base scenario's
# contents, so an edited base file is a new plan, never a stale cached one).
_plans = {}


def _worker_plan(spec):
    kind, source, base, fingerprint = spec
    plan = _plans.get(fingerprint)
    if plan is None:
        plan = (_cranelab._sweep_from_dict(*source, base) if kind == "dict"
                else _cranelab.parse_sweep(source[0], source[1], base))
        if plan.fingerprint != fingerprint:
            raise ValueError(f"sweep {plan.name}: this worker builds a different plan (fingerprint "
                             f"{plan.fingerprint}) from the client's ({fingerprint}); the base scenario "
                             f"{plan.base_path} differs between them")
        if len(_plans) >= 8:
            _plans.pop(next(iter(_plans)))
        _plans[fingerprint] = plan
    return plan


def _run_batch(spec, begin, end):
    """One Dask task: runs [begin, end) of the plan, on the worker's thread (GIL released)."""
    return begin, _cranelab.run_sweep_items(_worker_plan(spec), begin, end)


def _concat(batches, metrics):
    if not batches:
        return {"run": np.zeros(0, dtype=np.int64), "sample": np.zeros(0, dtype=np.int64),
                "controller": np.zeros(0, dtype=np.int64), "status": [], "final_time": np.zeros(0),
                "metrics": np.zeros((0, metrics)), "reason": []}
    return {
        "run": np.concatenate([b["run"] for b in batches]),
        "sample": np.concatenate([b["sample"] for b in batches]),
        "controller": np.concatenate([b["controller"] for b in batches]),
        "status": [s for b in batches for s in b["status"]],
        "final_time": np.concatenate([b["final_time"] for b in batches]),
        "metrics": np.concatenate([b["metrics"] for b in batches]),
        "reason": [s for b in batches for s in b["reason"]],
    }


def _columns(plan, batch):
    names = np.array(plan.controllers, dtype=object)
    values = plan.values
    runs = {
        "run": np.asarray(batch["run"], dtype=np.int64),
        "sample": np.asarray(batch["sample"], dtype=np.int64),
        "controller": names[np.asarray(batch["controller"], dtype=np.int64)],
    }
    for j, name in enumerate(plan.factors):
        runs[name] = values[runs["sample"], j] if len(runs["sample"]) else np.zeros(0)
    runs["status"] = np.array(batch["status"], dtype=object)
    runs["final_time"] = np.asarray(batch["final_time"])
    for m, name in enumerate(plan.metrics):
        runs[name] = np.asarray(batch["metrics"])[:, m]
    runs["reason"] = np.array(batch["reason"], dtype=object)
    return runs


def sweep(sweep, output=None, *, client=None, threads=0, batch_size=None, resume=True, progress=None,
          base_dir=None):
    """Runs a sweep; returns a SweepResult.

    sweep: a sweep file's path, its TOML text or a dict shaped like the file (then `base` is
    relative to base_dir, default the working directory), or a SweepPlan loaded from a file. output: a results directory (runs.csv,
    summary.json, summary.csv, paired.csv; resumable as `cranelab sweep -o`), or None to keep the
    results in memory only. client: a dask.distributed.Client to run on (None: this machine's C++
    thread pool with `threads` threads, 0 = every core). batch_size: runs per Dask task (default:
    about four tasks per worker thread, at most 256 runs). progress(done, total, failures): called
    as rows are committed. The results are the same with or without Dask, for any batch size and
    number of threads.
    """
    plan, spec = _load_plan(sweep, base_dir)
    total = plan.runs
    if client is None:
        out = _cranelab.run_sweep_local(plan, threads, os.fspath(output) if output else "", resume, progress)
        batch = out["batch"]
        summary = _cranelab.summarize_sweep(plan, batch)
        return SweepResult(plan, _columns(plan, batch), summary, out["complete"], out["resumed"],
                           out["wall_time_s"], os.fspath(output) if output else None)

    import time

    from dask.distributed import as_completed

    t0 = time.perf_counter()
    writer = _cranelab.SweepWriter(plan, os.fspath(output), resume) if output else None
    first = writer.done if writer else 0
    committed = [writer.records(plan)] if writer and first else []
    if batch_size is None:
        workers = sum(client.nthreads().values()) or 1
        batch_size = max(1, min(256, -(-(total - first) // (4 * workers))))
    if batch_size < 1:
        raise ValueError(f"batch_size = {batch_size}: allowed: an integer >= 1")
    starts = list(range(first, total, batch_size))
    futures = client.map(_run_batch, [spec] * len(starts), starts,
                         [min(s + batch_size, total) for s in starts], pure=False)
    pending, next_start, failures = {}, first, 0
    if committed:
        failures = sum(s != "finished" for s in committed[0]["status"])
    try:
        for fut in as_completed(futures):
            begin, batch = fut.result()
            pending[begin] = batch
            # Commit in run order, so the file is the same as a local run's.
            while next_start in pending:
                b = pending.pop(next_start)
                if writer:
                    writer.append(plan, b)
                committed.append(b)
                failures += sum(s != "finished" for s in b["status"])
                next_start += len(b["run"])
                if progress:
                    progress(next_start, total, failures)
    finally:
        for f in futures:
            f.cancel()
    batch = _concat(committed, len(plan.metrics))
    complete = len(batch["run"]) == total
    if writer and complete:
        writer.finish()
    summary = _cranelab.summarize_sweep(plan, batch)
    return SweepResult(plan, _columns(plan, batch), summary, complete, first, time.perf_counter() - t0,
                       os.fspath(output) if output else None, len(starts))

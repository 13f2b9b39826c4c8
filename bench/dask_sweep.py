#!/usr/bin/python3
"""Dask overhead of cranelab.sweep (docs/performance.md, "Sweeps"): the same sweep run locally on the
C++ thread pool and on a dask.distributed LocalCluster with as many single-threaded worker
processes, the median wall time of each over --repeats, and their ratio; the rows must be identical.

    PYTHONPATH=build/python /usr/bin/python3 bench/dask_sweep.py SWEEP.toml [--workers N] [--repeats R]
"""
import argparse
import logging
import os
import statistics
import time

import numpy as np

import cranelab


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep")
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--batch-size", type=int, default=None)
    args = ap.parse_args()

    from dask.distributed import Client, LocalCluster

    plan = cranelab.load_sweep(args.sweep)
    local_times, dask_times = [], []
    local = None
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        cranelab.sweep(args.sweep, client=client, batch_size=args.batch_size)  # warm: workers import and parse
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            local = cranelab.sweep(args.sweep, threads=args.workers)
            local_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            remote = cranelab.sweep(args.sweep, client=client, batch_size=args.batch_size)
            dask_times.append(time.perf_counter() - t0)
            for key in ("run", "final_time", plan.metrics[0]):
                np.testing.assert_array_equal(local.runs[key], remote.runs[key])
            assert local.summary == remote.summary
    simulated = float(np.sum(local.runs["final_time"]))
    tl, td = statistics.median(local_times), statistics.median(dask_times)
    print(f"| {plan.name} | {plan.runs} | {simulated:.0f} | {args.workers} | {tl:.3f} | {td:.3f} | "
          f"{remote.batches} | {td / tl:.2f} | {simulated / td / args.workers:.0f} |")


if __name__ == "__main__":
    main()

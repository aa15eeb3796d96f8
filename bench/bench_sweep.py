"""Overhead of a sweep: what the store and the executors cost per run, measured on theory runs
(a few milliseconds of work each, so the figures are the machinery's own cost).

Prints, for N runs: the execution time of the runs themselves in this process; the store's
write cost per run (``ResultsStore.save``); and the wall time, runs per second and overhead
per run of ``run_sweep`` on the local process pool and on a Dask LocalCluster of two worker
processes (pool start-up included), and a rerun that finds every run stored.

    python bench/bench_sweep.py [N]
"""

import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from deltamix import System
from deltamix.sweeps import DaskExecutor, ResultsStore, RunSpec, execute, run_sweep


def specs(count):
    alphas = np.linspace(0.3, 0.99, count)
    return [RunSpec(System([0.5, 1.0], [2.0, 1.0], [0.5, 0.5], alpha=float(a), delta=1.0), "theory") for a in alphas]


def main(count=200):
    runs = specs(count)
    execute(runs[0])  # imports
    start = time.perf_counter()
    results = [execute(spec) for spec in runs]
    execution = (time.perf_counter() - start) / count
    print(f"{count} theory runs; execution in this process: {1e3 * execution:.2f} ms per run")

    with tempfile.TemporaryDirectory() as directory:
        store = ResultsStore(Path(directory) / "store")
        start = time.perf_counter()
        for spec, result in zip(runs, results):
            store.save(spec, result)
        print(f"ResultsStore.save: {1e3 * (time.perf_counter() - start) / count:.2f} ms per run")
        start = time.perf_counter()
        table = store.table()
        print(f"ResultsStore.table: {1e3 * (time.perf_counter() - start) / count:.2f} ms per run ({len(table.columns)} columns)")

    rows = []
    with tempfile.TemporaryDirectory() as directory:
        report = run_sweep(runs, Path(directory) / "local", progress=False, workers=2)
        assert report.ok
        rows.append(("local pool, 2 processes", report.wall_seconds))
        rerun = run_sweep(runs, Path(directory) / "local", progress=False, workers=2)
        assert rerun.already_stored == count
        import distributed

        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                      silence_logs=logging.CRITICAL) as cluster, distributed.Client(cluster) as client:
            report = run_sweep(runs, Path(directory) / "dask", DaskExecutor(client), progress=False)
            assert report.ok
            rows.append(("Dask LocalCluster, 2 workers", report.wall_seconds))
    print(f"{'executor':32s} {'wall s':>8s} {'runs/s':>8s} {'ms/run overhead (2 cores)':>26s}")
    for name, wall in rows:
        overhead = 1e3 * (2 * wall / count - execution)
        print(f"{name:32s} {wall:8.2f} {count / wall:8.1f} {overhead:26.2f}")
    print(f"rerun of the local sweep, every run stored: {rerun.wall_seconds:.3f} s (no worker started)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)

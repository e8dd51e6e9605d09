"""Benchmark of `easyq simulate` scaling (issue 6): 1 vs 2 workers, local processes and Dask.

The same batch of runs (LDS, information gain, strict, pool 1000) goes to 1 and then 2 local
worker processes, and to a Dask `LocalCluster` of 1 and 2 single-threaded worker processes;
repeats are interleaved (1, 2, 1, 2, ...) so drift in the machine's load hits both alike. Local
timings include starting the worker processes (as `easyq simulate` does); Dask timings start
after a warm-up batch, as on a long-lived cluster. Every batch must return the same JSON.
"""

from __future__ import annotations

import logging
import os
import time

import numpy as np

FULL = dict(users=16, queries=10, pool=1000, repeats=3)
QUICK = dict(users=4, queries=3, pool=200, repeats=1)


def _specs(users: int, queries: int, pool: int) -> list:
    from easyq_tui import simulate

    return simulate.plan("alignment", ["lds"], ["information"], ["strict"], users, queries,
                         pool_size=pool)


def _timed(specs: list, **where) -> tuple[float, str]:
    from easyq_tui import simulate
    from easyq_tui.simulate import results

    t = time.perf_counter()
    out = simulate.execute(specs, **where)
    wall = time.perf_counter() - t
    if out.failed or len(out.runs) != len(specs):
        raise RuntimeError(f"benchmark batch failed: {out.failed[:1]}")
    return wall, results.document_text({"runs": results.to_json(out.runs)})


def _scaling(walls: dict[int, list[float]]) -> dict:
    one, two = float(np.median(walls[1])), float(np.median(walls[2]))
    return {"median_s": {"1": round(one, 3), "2": round(two, 3)},
            "all_s": {str(k): [round(w, 3) for w in v] for k, v in walls.items()},
            "speedup_2_vs_1": round(one / two, 3), "efficiency": round(one / two / 2, 3)}


def run(quick: bool = False) -> dict:
    """Local and Dask scaling from 1 to 2 workers; returns a JSON-able dict."""
    from easyq_tui import simulate

    cfg = QUICK if quick else FULL
    specs = _specs(cfg["users"], cfg["queries"], cfg["pool"])
    simulate.cached_pool("lds", cfg["pool"], 0)  # build the pool once, outside the timings
    result: dict = {"batch": f"{len(specs)} runs: LDS, information strict, {cfg['queries']} "
                             f"questions, pool {cfg['pool']}, M = 100",
                    "cores": os.cpu_count()}
    ref: str | None = None
    walls: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(cfg["repeats"]):
        for k in (1, 2):
            wall, text = _timed(specs, workers=k)
            ref = ref or text
            if text != ref:
                raise RuntimeError("local workers gave different results")
            walls[k].append(wall)
    result["local"] = _scaling(walls)
    try:
        import distributed
    except ImportError:
        result["dask"] = {"skipped": "the 'distributed' package is not installed"}
        return result
    warm = specs[:2]
    clusters = {}
    try:
        for k in (1, 2):
            clusters[k] = distributed.LocalCluster(
                n_workers=k, threads_per_worker=1, processes=True, protocol="tcp",
                host="127.0.0.1", dashboard_address=":0", silence_logs=logging.ERROR,
                env=dict(simulate.SINGLE_THREAD_ENV))
            _timed(warm, scheduler=clusters[k].scheduler_address)  # imports, numba, pool
        walls = {1: [], 2: []}
        for _ in range(cfg["repeats"]):
            for k in (1, 2):
                wall, text = _timed(specs, scheduler=clusters[k].scheduler_address)
                if text != ref:
                    raise RuntimeError("Dask gave different results from local workers")
                walls[k].append(wall)
    finally:
        for c in clusters.values():
            c.close()
    result["dask"] = _scaling(walls)
    result["identical_json"] = True
    return result

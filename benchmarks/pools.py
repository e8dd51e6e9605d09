"""Benchmark of trajectory pools (issue 3): build time per scene, cache reload, worker speed-up.

Build times are of `build_pool` (no cache), N = 1000 per scene (with `quick`, smaller pools for
the MuJoCo scenes, scaled to 1000 and marked "extrapolated"). Reload is `load_pool` reading
that same pool back from an intact cache file (checksum verified). The worker speed-up is the build time with workers=1 over workers=2 on the
same pool, interleaved repeats in this run. On a busy machine the kernel's autogroup
scheduler gives a process about one share however many threads it runs, so the ratio only
shows the scaling when the machine is quiet; the CPU milliseconds per trajectory are the
load-independent number.
"""

from __future__ import annotations

import os
import tempfile
import time
from typing import Any

import numpy as np

TARGETS_S = {"lds": 2.0, "driver": 2.0, "tosser": 15.0, "fetch": 120.0}
RELOAD_MAX_S = 0.5
FULL = 1000
QUICK_SIZES = {"lds": 1000, "driver": 1000, "tosser": 200, "fetch": 40}
SPEEDUP_SIZES = {"tosser": (300, 100), "fetch": (60, 20)}  # (full, quick)


def _build_seconds(name: str, size: int, workers: int, repeats: int) -> tuple[float, Any]:
    """Median wall seconds of `build_pool` (no cache), and the last pool built."""
    return _build_times(name, size, workers, repeats)[0::2]


def _build_times(name: str, size: int, workers: int, repeats: int) -> tuple[float, float, Any]:
    """Median wall and CPU (all threads) seconds of `build_pool`, and the last pool built."""
    from easyq_tui import scenes
    from easyq_tui.pool import build_pool

    scene = scenes.load(name)
    _ = scene.model, scene.feature_std, scene.definition_hash  # load once, outside the timing
    if name == "fetch":
        _ = scene.snapshot
    times, cpu, pool = [], [], None
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        pool = build_pool(scene, size, 0, workers=workers)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return float(np.median(times)), float(np.median(cpu)), pool


def _reload_seconds(pool: Any, repeats: int = 5) -> float:
    """Median seconds of `load_pool` reading `pool` back from an intact cache file."""
    from easyq_tui import scenes
    from easyq_tui.pool import _write, cache_path, load_pool

    scene = scenes.load(pool.scene)
    old = os.environ.get("EASYQ_CACHE_DIR")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["EASYQ_CACHE_DIR"] = tmp
        try:
            _write(cache_path(scene, pool.size, pool.seed), pool, scene)
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                again = load_pool(scene, pool.size, pool.seed)
                times.append(time.perf_counter() - t)
                assert again.from_cache and again.fingerprint == pool.fingerprint
        finally:
            if old is None:
                os.environ.pop("EASYQ_CACHE_DIR", None)
            else:
                os.environ["EASYQ_CACHE_DIR"] = old
    return float(np.median(times))


def run(quick: bool = False) -> dict:
    """Measure every scene; returns a JSON-able dict with medians, ratios and target checks."""
    from easyq_tui import scenes
    from easyq_tui.pool import psi_rank

    out: dict[str, Any] = {"n_cpus": os.cpu_count(), "quick": quick, "scenes": {}}
    for name in scenes.names():
        size = QUICK_SIZES[name] if quick else FULL
        cheap = scenes.load(name).cheap
        workers = 1 if cheap else 2
        seconds, cpu, pool = _build_times(name, size, workers, repeats=5 if cheap else 1)
        per_1000 = seconds * FULL / size
        rec: dict[str, Any] = {
            "size": size,
            "workers": workers,
            "build_s": round(seconds, 3),
            "build_1000_s": round(per_1000, 3),
            "extrapolated": size != FULL,
            "target_1000_s": TARGETS_S[name],
            "meets_target": per_1000 <= TARGETS_S[name],
            "ms_per_trajectory": round(1e3 * seconds / size, 3),
            # CPU time of all threads: what a quiet machine would take with one worker.
            "cpu_ms_per_trajectory": round(1e3 * cpu / size, 3),
            "feature_std": [round(float(s), 4) for s in pool.features.std(axis=0)],
            "psi_rank": psi_rank(pool.features, np.random.default_rng(0)),
            "d": pool.features.shape[1],
        }
        rec["reload_s"] = round(_reload_seconds(pool), 4)
        out["scenes"][name] = rec
    out["reload_max_s"] = max(s["reload_s"] for s in out["scenes"].values())
    out["reload_meets_target"] = out["reload_max_s"] <= RELOAD_MAX_S
    out["workers_speedup"] = {}
    for name, (full, small) in SPEEDUP_SIZES.items():
        size = small if quick else full
        ones, twos = [], []
        for _ in range(1 if quick else 3):  # interleaved, so a load spike hits both
            ones.append(_build_seconds(name, size, 1, 1)[0])
            twos.append(_build_seconds(name, size, 2, 1)[0])
        one, two = float(np.median(ones)), float(np.median(twos))
        out["workers_speedup"][name] = {
            "size": size,
            "workers_1_s": round(one, 3),
            "workers_2_s": round(two, 3),
            "ratio": round(one / two, 3),
        }
    return out


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))

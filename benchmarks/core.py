"""Benchmark of the learning core (issues 2, 19): best_pair, the direct Eq. 4 baseline, the posterior.

Everything is measured in one run on the same data: a pool of N = 1000 random trajectories'
features (499,500 pairs), d = 4, and M = 100 posterior samples after 30 simulated answers;
then best_pair's scaling over N = 1000, 2000, 4000, 10,000 (the same samples), and the first
call in a fresh process with an empty numba cache. Reports medians in ms, ratios against the
baselines and whether each target is met.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.timing import load_average, median_ms

TARGETS = {
    "speedup_strict_min": 250.0,      # best_pair strict vs the direct numpy Eq. 4 (issue 19)
    "weak_over_strict_max": 1.5,
    "weak_4000_ms_max": 300.0,        # N = 4000: 8 million pairs
    "weak_10000_ms_max": 2000.0,      # N = 10,000: 50 million pairs
    "cold_first_call_s_max": 3.0,     # import + best_pair (N = 1000), empty numba cache, _aot
    "posterior_ms_max": 20.0,
    "peak_extra_mb_max": 100.0,
}
SCALING_POOLS = (1000, 2000, 4000, 10000)


def _data(n: int, d: int, m: int, n_answers: int, seed: int = 0) -> dict[str, Any]:
    """A pool, 30 answers of a simulated user (delta = 1), and the posterior samples after them."""
    from easyq_tui.choice_model import log_probs_weak
    from easyq_tui.posterior import SamplerConfig, sample_posterior

    rng = np.random.default_rng(seed)
    features = rng.standard_normal((n, d))
    true_w = rng.standard_normal(d)
    true_w /= np.linalg.norm(true_w)
    pairs = rng.choice(n, size=(n_answers, 2))
    psi = features[pairs[:, 0]] - features[pairs[:, 1]]
    p = np.exp(log_probs_weak(psi @ true_w, 1.0))
    answers = np.array([rng.choice(3, p=row / row.sum()) for row in p])
    weak = np.ones(n_answers, bool)
    samples = sample_posterior(psi, answers, weak, rng, config=SamplerConfig(n_samples=m))
    return {"features": features, "psi": psi, "answers": answers, "weak": weak,
            "samples": samples, "rng": rng}


def direct_eq4_best_pair(features: np.ndarray, w: np.ndarray,
                         chunk: int | None = None) -> tuple[int, int, float]:
    """The published approach: materialise every pair's psi, then Eq. 4 in numpy (strict).

    With chunk=None the (pairs, M) arrays are materialised whole (about 400 MB each for
    499,500 pairs, several GB at peak); a chunk size processes that many pairs at a time.
    """
    n = len(features)
    ii, jj = np.triu_indices(n, k=1)
    psi = features[ii] - features[jj]
    m = len(w)
    chunk = chunk or len(psi)
    best_k, best_v = -1, -np.inf
    for k0 in range(0, len(psi), chunk):
        x = psi[k0:k0 + chunk] @ w.T
        p_a = 1.0 / (1.0 + np.exp(-x))
        ig = np.zeros(len(x))
        for p in (p_a, 1.0 - p_a):
            with np.errstate(divide="ignore", invalid="ignore"):
                term = p * np.log2(m * p / p.sum(axis=1, keepdims=True))
            ig += np.nansum(term, axis=1) / m
        k = int(np.argmax(ig))
        if ig[k] > best_v:
            best_k, best_v = k0 + k, float(ig[k])
    return int(ii[best_k]), int(jj[best_k]), best_v


def published_sampler(psi: np.ndarray, answers: np.ndarray, weak: np.ndarray,
                      rng: np.random.Generator, m: int = 100, delta: float = 1.0) -> np.ndarray:
    """The published sampler: one random-walk MH chain from w = 0, step 0.1, burn-in 1000,
    thinning 50 (spec "Posterior"), in numpy."""
    from easyq_tui.choice_model import log_likelihood

    def logp(w: np.ndarray) -> float:
        if w @ w > 1:
            return -np.inf
        return float(log_likelihood((psi @ w)[None, :], answers, weak, delta)[0])

    w = np.zeros(psi.shape[1])
    lp = logp(w)
    out = []
    for step in range(1000 + 50 * m):
        prop = w + 0.1 * rng.standard_normal(len(w))
        lq = logp(prop)
        if np.log(rng.random()) < lq - lp:
            w, lp = prop, lq
        if step >= 1000 and (step - 1000) % 50 == 49:
            out.append(w.copy())
    return np.array(out)


def _peak_extra_mb(fn: Callable[[], Any]) -> dict[str, float]:
    """Peak extra memory of one call: tracemalloc (numpy, Python) and the RSS high-water mark."""
    rss = None
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")                     # resets VmHWM to the current RSS (Linux)
        before = _status_kb("VmRSS")
    except OSError:
        before = None
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    if before is not None:
        rss = (_status_kb("VmHWM") - before) / 1024
    return {"tracemalloc_mb": peak / 2**20, "rss_hwm_mb": rss if rss is not None else float("nan")}


def _status_kb(key: str) -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return float(line.split()[1])
    raise OSError(key)


_COMPILE_SNIPPET = """
import json, time
t0 = time.perf_counter()
import numpy as np
from easyq_tui.acquisition import best_pair
from easyq_tui.posterior import sample_posterior
rng = np.random.default_rng(0)
f = rng.standard_normal((20, 4)); w = rng.standard_normal((100, 4)) * 0.4
t1 = time.perf_counter(); best_pair(f, w); best_pair(f, w, 1.0)
t2 = time.perf_counter()
sample_posterior(f[:3] - f[3:6], np.array([0, 1, 2]), np.ones(3, bool), rng)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "best_pair_s": t2 - t1, "posterior_s": t3 - t2}))
"""


_FIRST_QUESTION_SNIPPET = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from easyq_tui.acquisition import best_pair
rng = np.random.default_rng(0)
f = rng.standard_normal((1000, 4)); w = rng.standard_normal((100, 4)) * 0.4
t1 = time.perf_counter(); best_pair(f, w, float(sys.argv[1]))
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "best_pair_s": t2 - t1, "total_s": t2 - t0}))
"""


def _fresh(snippet: str, cache: str, *args: str, aot: bool = False) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, EASYQ_NO_AOT="" if aot else "1")
    proc = subprocess.run([sys.executable, "-c", snippet, *args], env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compile_seconds() -> dict[str, Any]:
    """First-call cost in a fresh process: with an empty numba cache, then with it filled.

    `cold_best_pair_{strict,weak}_s`: a fresh `python -c` that imports easyq_tui.acquisition
    and calls best_pair once on N = 1000, M = 100 (the first question's search), wall time
    from before the import, each with its own empty cache and without the kernels compiled
    at install (EASYQ_NO_AOT: numba's JIT compiles), `cached_...` the same with that cache
    filled, `aot_...` the same with an empty cache and the install's `_aot` kernels (what a
    fresh editable install's first search costs; `aot_available` says whether they exist);
    `cold_first_call_s` / `cached_first_call_s`: best_pair strict + weak + the posterior
    sampler on tiny inputs, JIT (the measure of issue 2).
    """
    from easyq_tui import _aot

    out: dict[str, Any] = {"aot_available": _aot.search_kernels() is not None}
    for kind, delta in (("strict", "0.0"), ("weak", "1.0")):
        with tempfile.TemporaryDirectory(prefix="easyq-numba-") as cache:
            out[f"cold_best_pair_{kind}_s"] = round(
                _fresh(_FIRST_QUESTION_SNIPPET, cache, delta)["total_s"], 3)
            out[f"cached_best_pair_{kind}_s"] = round(
                _fresh(_FIRST_QUESTION_SNIPPET, cache, delta)["total_s"], 3)
        with tempfile.TemporaryDirectory(prefix="easyq-numba-") as cache:
            out[f"aot_best_pair_{kind}_s"] = round(
                _fresh(_FIRST_QUESTION_SNIPPET, cache, delta, aot=True)["total_s"], 3)
    with tempfile.TemporaryDirectory(prefix="easyq-numba-") as cache:
        for label in ("cold", "cached"):
            res = _fresh(_COMPILE_SNIPPET, cache)
            out[f"{label}_first_call_s"] = round(res["best_pair_s"] + res["posterior_s"], 3)
    return out


def scaling(w: np.ndarray, pools: tuple[int, ...], quick: bool) -> dict[str, Any]:
    """best_pair strict and weak (delta = 1) over pools of N random trajectories: medians (ms),
    interleaved, 5 / 3 / 3 / 3 runs at N = 1000 / 2000 / 4000 / 10,000 (1 with `quick`).

    Also volume removal, strict and weak: it computes only the answer's probabilities of every
    (pair, sample) term (one division per term strict, two weak), no entropy, so it is a floor
    that an exact information gain scoring every pair cannot go below (`*_volume_ms`)."""
    from easyq_tui.acquisition import best_pair

    out: dict[str, Any] = {}
    rng = np.random.default_rng(1)
    for n in pools:
        f = rng.standard_normal((n, w.shape[1]))
        runs = 1 if quick else (5 if n <= 1000 else 3)
        kinds = (("strict", 0.0, "information"), ("weak", 1.0, "information"),
                 ("strict_volume", 0.0, "volume"), ("weak_volume", 1.0, "volume"))
        times: dict[str, list[float]] = {kind: [] for kind, _, _ in kinds}
        for _ in range(runs):
            for kind, delta, method in kinds:
                t = time.perf_counter()
                best_pair(f, w, delta, method=method)
                times[kind].append((time.perf_counter() - t) * 1e3)
        out[str(n)] = {"pairs": n * (n - 1) // 2, "runs": runs,
                       **{f"{k}_ms": float(np.median(v)) for k, v in times.items()},
                       "weak_over_strict": float(np.median(times["weak"]) / np.median(times["strict"])),
                       "load_average": load_average()}
    return out


def run(quick: bool = False) -> dict[str, Any]:
    """Measure the learning core; `quick` uses fewer repeats and skips the compile measurement.

    Returns:
        A JSON-able dict of medians (ms), ratios, memory (MB) and `targets_met`.
    """
    from easyq_tui.acquisition import best_pair
    from easyq_tui.posterior import sample_posterior

    n, d, m, n_answers = 1000, 4, 100, 30
    data = _data(n, d, m, n_answers)
    f, w = data["features"], data["samples"].w
    per_sample_delta = data["rng"].uniform(0.0, 2.0, m)
    best_pair(f, w)                           # compile / load the kernels first
    best_pair(f, w, 1.0)

    res: dict[str, Any] = {"pool": n, "pairs": n * (n - 1) // 2, "samples": m, "d": d}
    # Interleaved rounds, so that load from other processes hits every variant alike; the
    # baseline (seconds per run) only in some rounds.
    variants = {
        "best_pair_strict": lambda: best_pair(f, w),
        "best_pair_weak": lambda: best_pair(f, w, 1.0),
        "best_pair_weak_per_sample_delta": lambda: best_pair(f, w, per_sample_delta),
        "best_pair_volume_strict": lambda: best_pair(f, w, method="volume"),
        "direct_eq4": lambda: direct_eq4_best_pair(f, w),
    }
    rounds, baseline_every = (5, 3) if quick else (21, 4)
    wall: dict[str, list[float]] = {k: [] for k in variants}
    cpu: dict[str, list[float]] = {k: [] for k in variants}
    for rnd in range(rounds):
        for key, fn in variants.items():
            if key == "direct_eq4" and rnd % baseline_every:
                continue
            t, c = time.perf_counter(), time.process_time()
            fn()
            wall[key].append((time.perf_counter() - t) * 1e3)
            cpu[key].append((time.process_time() - c) * 1e3)
    for key in variants:
        res[f"{key}_ms"] = float(np.median(wall[key]))
        res[f"{key}_min_ms"] = float(np.min(wall[key]))
        res[f"{key}_cpu_ms"] = float(np.median(cpu[key]))
    res["runs"] = {k: len(v) for k, v in wall.items()}
    # CPU time counts both kernel threads, so this ratio is conservative (about half the wall
    # ratio on an idle 2-core machine) but hardly affected by other processes' load.
    res["speedup_strict_cpu"] = res["direct_eq4_cpu_ms"] / res["best_pair_strict_cpu_ms"]
    same = best_pair(f, w)[:2] == direct_eq4_best_pair(f, w)[:2]
    res["direct_eq4_same_pair"] = bool(same)
    res["speedup_strict"] = res["direct_eq4_ms"] / res["best_pair_strict_ms"]
    res["weak_over_strict"] = res["best_pair_weak_ms"] / res["best_pair_strict_ms"]
    mem_strict = _peak_extra_mb(lambda: best_pair(f, w))
    mem_weak = _peak_extra_mb(lambda: best_pair(f, w, per_sample_delta))
    res["peak_extra_mb"] = max(mem_strict["tracemalloc_mb"], mem_weak["tracemalloc_mb"],
                               np.nan_to_num(mem_strict["rss_hwm_mb"]),
                               np.nan_to_num(mem_weak["rss_hwm_mb"]))
    res["peak_extra_detail_mb"] = {"strict": mem_strict, "weak": mem_weak}
    res["direct_eq4_peak_mb"] = _peak_extra_mb(lambda: direct_eq4_best_pair(f, w))["tracemalloc_mb"]

    psi, answers, weak, rng = data["psi"], data["answers"], data["weak"], data["rng"]
    sample_posterior(psi, answers, weak, rng)
    res["posterior_30_answers_ms"] = median_ms(
        lambda: sample_posterior(psi, answers, weak, rng), 10 if quick else 30)
    res["posterior_30_answers_learn_delta_ms"] = median_ms(
        lambda: sample_posterior(psi, answers, weak, rng, delta="learn"), 5 if quick else 15)
    before = sample_posterior(psi[:-1], answers[:-1], weak[:-1], rng)
    res["posterior_30_answers_warm_ms"] = median_ms(
        lambda: sample_posterior(psi, answers, weak, rng, init=before), 10 if quick else 30)
    res["published_sampler_ms"] = median_ms(
        lambda: published_sampler(psi, answers, weak, rng), 1)
    res["posterior_speedup"] = res["published_sampler_ms"] / res["posterior_30_answers_ms"]
    res["scaling"] = scaling(w, SCALING_POOLS[:3] if quick else SCALING_POOLS, quick)
    res["compile"] = {"skipped": "--quick"} if quick else compile_seconds()

    res["targets"] = TARGETS
    big = res["scaling"]
    res["targets_met"] = {
        "speedup_strict": res["speedup_strict"] >= TARGETS["speedup_strict_min"],
        "weak_over_strict": res["weak_over_strict"] <= TARGETS["weak_over_strict_max"],
        "weak_4000_ms": big["4000"]["weak_ms"] <= TARGETS["weak_4000_ms_max"],
        "weak_10000_ms": ("10000" in big
                          and big["10000"]["weak_ms"] <= TARGETS["weak_10000_ms_max"]),
        # a fresh editable install's first search: the kernels compiled at install (`_aot`)
        "cold_first_call_s": (not quick and res["compile"]["aot_available"]
                              and max(res["compile"]["aot_best_pair_strict_s"],
                                      res["compile"]["aot_best_pair_weak_s"])
                              <= TARGETS["cold_first_call_s_max"]),
        "posterior_ms": res["posterior_30_answers_ms"] <= TARGETS["posterior_ms_max"],
        "peak_extra_mb": res["peak_extra_mb"] <= TARGETS["peak_extra_mb_max"],
    }
    res["load_average"] = load_average()
    return {k: _round(v) for k, v in res.items()}


def _round(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _round(x) for k, x in v.items()}
    if isinstance(v, float | np.floating):
        return round(float(v), 3)
    if isinstance(v, np.bool_):
        return bool(v)
    return v

"""Benchmark: the time of one question under every acquisition function, and of a batch.

N = 1000 random trajectories' features (499,500 pairs), d = 4, M = 100 posterior samples after
30 simulated answers (delta = 1), as `easyq bench --suite core`. In one run, repeats
interleaved (so the machine's load falls on every method alike): `acquisition.best_pair` of
each method, strict (delta = 0) and weak (delta = 1); the planner methods also when every pair
of their samples' optima has been asked (their constrained fallback); `learner.choose_batch`
of information gain for B = 5 and 10 under each batch rule. Prints JSON: medians (ms), each
single-question method's ratio to information gain's (target <= 2), and the load average.

    PYTHONPATH=. python benchmarks/acquisition.py [--repeats 15] [--out benchmarks/results/acquisition.json]

`run(quick)` follows the suites' convention (benchmarks/README.md), for `easyq bench`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

METHODS = ("information", "volume", "random", "disagreement", "max-regret", "thompson")
PLANNERS = ("disagreement", "max-regret", "thompson")
TARGET_RATIO = 2.0


def data(n: int = 1000, d: int = 4, m: int = 100, n_answers: int = 30, seed: int = 0):
    """Pool features (N, d) and posterior samples (M, d) after n_answers weak answers: the core
    suite's problem (`benchmarks.core._data`), so the two suites time the same search."""
    from benchmarks.core import _data

    problem = _data(n, d, m, n_answers, seed)
    return problem["features"], problem["samples"]


def optima_asked(features: np.ndarray, w: np.ndarray) -> list[tuple[int, int]]:
    """Every pair of the samples' optima: asking them all forces the constrained fallback."""
    best = np.unique(np.argmax(features @ w.T, axis=0)).tolist()
    return [(i, j) for k, i in enumerate(best) for j in best[k + 1:]]


def run(quick: bool = False, repeats: int = 15) -> dict:
    """The suite (`easyq bench` convention): the JSON-able results; quick: 3 repeats."""
    from easyq_tui import acquisition, learner

    repeats = 3 if quick else repeats

    load_before = os.getloadavg()
    features, samples = data()
    w = samples.w
    rng = np.random.default_rng(1)
    fallback = optima_asked(features, w)
    cases: dict[str, object] = {}
    for delta, kind in ((0.0, "strict"), (1.0, "weak")):
        for m in METHODS:
            cases[f"{m} {kind}"] = (lambda m=m, delta=delta:
                                    acquisition.best_pair(features, w, delta, m, rng=rng))
        for m in PLANNERS:
            cases[f"{m} {kind} fallback"] = (
                lambda m=m, delta=delta: acquisition.best_pair(features, w, delta, m, fallback,
                                                               rng=rng))
    config = learner.LearnerConfig()
    for size in (5, 10):
        for how in ("greedy", "medoids", "dpp"):
            cases[f"batch {size} {how} weak"] = (
                lambda size=size, how=how: learner.choose_batch(samples, features, config, (),
                                                                rng, size, how))
    for fn in cases.values():  # compile / load every kernel first
        fn()
    times: dict[str, list[float]] = {k: [] for k in cases}
    cpu: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            t, c = time.perf_counter(), time.process_time()
            fn()
            times[name].append(time.perf_counter() - t)
            cpu[name].append(time.process_time() - c)
    med = {k: round(float(np.median(v)) * 1e3, 3) for k, v in times.items()}
    med_cpu = {k: round(float(np.median(v)) * 1e3, 3) for k, v in cpu.items()}
    ratios = {}
    for name in cases:
        method, kind = name.split()[0], name.split()[1]
        if name.startswith("batch") or method == "information":
            continue
        ratios[name] = round(med[name] / med[f"information {kind}"], 4)
    out = dict(
        suite="acquisition",
        setup=dict(n=len(features), pairs=len(features) * (len(features) - 1) // 2,
                   d=features.shape[1], m=len(w), answers=30, repeats=repeats,
                   fallback_asked_pairs=len(fallback),
                   threads=acquisition.search_threads()),
        median_ms=med, median_cpu_ms=med_cpu, ratio_to_information=ratios,
        target_ratio_max=TARGET_RATIO,
        met=all(v <= TARGET_RATIO for v in ratios.values()),
        met_planner_methods=all(v <= TARGET_RATIO for k, v in ratios.items()
                                if k.split()[0] in PLANNERS),
        load_average_before=[round(x, 2) for x in load_before],
        load_average_after=[round(x, 2) for x in os.getloadavg()],
        date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--quick", action="store_true", help="3 repeats")
    parser.add_argument("--out", help="also write the JSON here")
    args = parser.parse_args(argv)
    text = json.dumps(run(args.quick, args.repeats), indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

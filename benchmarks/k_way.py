"""Best-of-K questions: how close the subset search gets to the exhaustive optimum, and its time.

`easyq bench --suite k_way` (or `python -m benchmarks.k_way [--posteriors 100]`) prints JSON:
- `ratio`: over posteriors after 0-10 simulated answers on a pool of N = 60 (LDS and Driver),
  the mean and the minimum of IG(found) / IG(exhaustive best) for K = 3 (N = 60; target >= 0.98)
  and K = 4 (N = 40);
- `seconds`: the search's median time at N = 1000, M = 100, K = 3 and 4 (target <= 0.2 s for
  K = 3), with the best pair's own time (`best_pair`, strict) measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from easyq_tui import acquisition, k_way, learner, users
from easyq_tui.pool import load_pool
from easyq_tui.vocab import Known, QueryType


def _posteriors(features: np.ndarray, count: int, rng: np.random.Generator):
    d = features.shape[1]
    config = learner.LearnerConfig(query_type=QueryType.STRICT, delta=Known(0.0))
    for _ in range(count):
        user = users.make_user(d, rng)
        history = learner.History.empty(d)
        for _ in range(int(rng.integers(0, 11))):
            i, j = rng.choice(len(features), 2, replace=False)
            psi = features[i] - features[j]
            history = history.with_answer(psi, users.answer(user, psi, False, rng), False)
        yield learner.update(history, config, rng).w


def run(quick: bool = False, posteriors: int = 100, repeats: int = 15) -> dict:
    """The suite's numbers (`quick`: 10 posteriors, 3 repeats)."""
    if quick:
        posteriors, repeats = 10, 3
    rng = np.random.default_rng(0)
    out: dict = {"load_average": os.getloadavg(), "ratio": {}, "seconds": {}}
    for k, n in ((3, 60), (4, 40)):  # C(60, 4) = 487,635 subsets: K = 4 on 40 (91,390)
        ratios = []
        for scene in ("lds", "driver"):
            f = load_pool(scene, n, 0).features
            for w in _posteriors(f, posteriors // 2, rng):
                v = k_way.best_subset(f, w, k)[1]
                ratios.append(v / k_way.best_subset_exhaustive(f, w, k)[1])
        out["ratio"][f"K={k}"] = {"mean": float(np.mean(ratios)), "min": float(np.min(ratios)),
                                  "posteriors": len(ratios), "N": n, "target_mean": 0.98}
    f = load_pool("driver", 1000, 0).features
    ws = list(_posteriors(f, 5, rng))
    times: dict[str, list[float]] = {"best_pair": [], "K=3": [], "K=4": []}
    k_way.best_subset(f, ws[0], 3)  # compile
    for r in range(repeats):
        w = ws[r % len(ws)]
        t = time.perf_counter()
        acquisition.best_pair(f, w, 0.0)
        times["best_pair"].append(time.perf_counter() - t)
        for k in (3, 4):
            t = time.perf_counter()
            k_way.best_subset(f, w, k)
            times[f"K={k}"].append(time.perf_counter() - t)
    out["seconds"] = {k: float(np.median(v)) for k, v in times.items()}
    out["seconds"].update(N=1000, M=int(ws[0].shape[0]), target_K3=0.2)
    out["load_average_end"] = os.getloadavg()
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--posteriors", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    print(json.dumps(run(posteriors=args.posteriors, repeats=args.repeats), indent=2))


if __name__ == "__main__":
    main()

"""The continuous experiment's question (paper appendix): no query-space discretisation.

Each question's two control vectors are optimised over the scene's control box, from the best
pair of a few fresh random trajectories, by L-BFGS-B with forward-difference gradients.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from easyq_tui.scenes.base import Scene

CONTINUOUS_BUDGET = {"lds": dict(n_candidates=60, restarts=2, maxiter=15),
                     "driver": dict(n_candidates=60, restarts=2, maxiter=15),
                     "tosser": dict(n_candidates=40, restarts=1, maxiter=5)}
"""Optimiser budget per question. A Tosser rollout is a 1000-step MuJoCo simulation (~8 ms) and
its contact dynamics make finite differences rough: fewer iterations."""


def continuous_query(scene: Scene, samples_w: np.ndarray, delta: float | np.ndarray, method: str,
                     rng: np.random.Generator, *, n_candidates: int = 60, restarts: int = 2,
                     maxiter: int = 15) -> tuple[np.ndarray, np.ndarray, float]:
    """Optimise the two control vectors of a query over the scene's continuous control box.

    Starts from the best pair of a small fresh random set of trajectories and `restarts - 1`
    random pairs; each start is refined by L-BFGS-B with forward-difference gradients, all
    perturbed rollouts of one gradient evaluated in one batched `scene.features` call.

    Args:
        scene: the scene (`features`, `lower`, `upper`, `z`, `sample_controls`).
        samples_w: (M, d) posterior samples of w.
        delta: the learner's delta (scalar or (M,)).
        method: "information" or "volume" (the paper's appendix compares these two).
        rng: the random source of the starts.
        n_candidates: random trajectories whose best pair is the first start.
        restarts: number of starts.
        maxiter: L-BFGS-B iterations per start.

    Returns:
        (u_a (z,), u_b (z,), the objective value of the best query found).
    """
    from scipy.optimize import minimize

    from easyq_tui import acquisition

    score = acquisition.OBJECTIVES[method]
    lo, hi, z = np.asarray(scene.lower, float), np.asarray(scene.upper, float), scene.z
    h = 1e-4 * (hi - lo)

    def objective(psi: np.ndarray) -> np.ndarray:
        return np.asarray(score(psi, samples_w, delta), dtype=float)

    def fun_jac(x: np.ndarray) -> tuple[float, np.ndarray]:
        ua, ub = x[:z], x[z:]
        # step inward at the upper bound so every probe stays inside the box
        sa = np.where(ua + h > hi, -h, h)
        sb = np.where(ub + h > hi, -h, h)
        probes = np.concatenate([ua[None], ub[None], ua + np.diag(sa), ub + np.diag(sb)])
        f = scene.features(probes)
        fa, fb, fa_k, fb_k = f[0], f[1], f[2:2 + z], f[2 + z:]
        psi = np.concatenate([(fa - fb)[None], fa_k - fb, fa - fb_k])
        v = -objective(psi)
        grad = np.concatenate([(v[1:1 + z] - v[0]) / sa, (v[1 + z:] - v[0]) / sb])
        return float(v[0]), grad

    cand = scene.sample_controls(n_candidates, rng)
    feats = scene.features(cand)
    i, j, _ = acquisition.best_pair(feats, samples_w, delta, method=method, rng=rng)
    starts = [np.concatenate([cand[i], cand[j]])]
    starts += [np.concatenate(scene.sample_controls(2, rng)) for _ in range(restarts - 1)]
    bounds = list(zip(np.tile(lo, 2), np.tile(hi, 2), strict=True))
    best_x, best_v = starts[0], -np.inf
    for x0 in starts:
        res = minimize(fun_jac, x0, jac=True, method="L-BFGS-B", bounds=bounds,
                       options={"maxiter": maxiter, "maxfun": 2 * maxiter})
        x = np.clip(res.x, np.tile(lo, 2), np.tile(hi, 2))
        v = float(objective(scene.features(x[:z][None]) - scene.features(x[z:][None]))[0])
        if v > best_v:
            best_x, best_v = x, v
    return best_x[:z], best_x[z:], best_v

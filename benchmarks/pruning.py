"""How many of a pool's pairs a branch-and-bound search could skip: a study, not a suite.

`best_pair` scores every pair. A search that scores fewer would group the trajectories into
leaves of similar rewards (a k-d split of the (N, M) rewards), bound the information gain of
every pair of two leaves from each sample's reward interval, and score only the pairs of leaf
pairs whose bound reaches the best value. This measures the fraction of pairs such a search
would still score (the best case: the best value known from the start), on the core bench's
posterior (`core._data`: 30 answers, M = 100) and on Driver's pool with a simulated person's
posterior after 0 to 30 answers. `python -m benchmarks.pruning [--quick]` prints JSON.

The bound, for a leaf pair (I, J) and each sample m, from x_m = R_im - R_jm in [lo_m, hi_m]:
the answer's entropy H(mean_m P_m) is at most its largest value over the box of the P_m, and
the person's mean_m H(P_m) at least the mean of each sample's smallest H over its interval
(H of the strict answer is unimodal in x with its top at 0; the weak one's H(x) has its
smallest value on an interval at an end or, if the interval holds 0, at 0).
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

LEAVES = (8, 16, 32)


def _xlogx(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-300, 1.0)
    out: np.ndarray = -p * np.log(p)
    return out


def _sigmoid(x: np.ndarray) -> np.ndarray:
    out: np.ndarray = 1.0 / (1.0 + np.exp(-x))
    return out


def _weak_probs(x: np.ndarray, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pa, pb = _sigmoid(x - delta), _sigmoid(-x - delta)
    return pa, pb, np.clip(1.0 - pa - pb, 0.0, 1.0)


def leaves(r: np.ndarray, size: int) -> list[np.ndarray]:
    """Trajectory indices in leaves of at most `size`: halve along the widest sample."""
    out: list[np.ndarray] = []

    def split(ix: np.ndarray) -> None:
        if len(ix) <= size:
            out.append(ix)
            return
        sub = r[ix]
        k = int(np.argmax(sub.max(axis=0) - sub.min(axis=0)))
        ordered = ix[np.argsort(sub[:, k], kind="stable")]
        half = len(ordered) // 2
        split(ordered[:half])
        split(ordered[half:])

    split(np.arange(len(r)))
    return out


def answer_entropy(x: np.ndarray, delta: float) -> np.ndarray:
    """H (nats) of the person's answer at reward difference x: strict if delta is 0, else weak."""
    if delta == 0.0:
        p = _sigmoid(x)
        strict: np.ndarray = _xlogx(p) + _xlogx(1 - p)
        return strict
    pa, pb, pe = _weak_probs(x, delta)
    weak: np.ndarray = _xlogx(pa) + _xlogx(pb) + _xlogx(pe)
    return weak


def person_floor(lo: np.ndarray, hi: np.ndarray, delta: float) -> np.ndarray:
    """The smallest answer entropy over x in [lo, hi], elementwise: at an end, or at 0 if the
    interval holds it (the weak H can dip there; the strict H peaks there, so it changes
    nothing)."""
    ends = np.minimum(answer_entropy(lo, delta), answer_entropy(hi, delta))
    at_zero = float(answer_entropy(np.zeros(1), delta)[0])
    floor: np.ndarray = np.where((lo <= 0) & (hi >= 0), np.minimum(ends, at_zero), ends)
    return floor


def upper_bounds(r: np.ndarray, groups: list[np.ndarray], delta: float) -> np.ndarray:
    """(L, L) bounds (nats) on the information gain of any pair of leaves (a, b)."""
    rmin = np.array([r[g].min(axis=0) for g in groups])
    rmax = np.array([r[g].max(axis=0) for g in groups])
    lo = rmin[:, None, :] - rmax[None, :, :]
    hi = rmax[:, None, :] - rmin[None, :, :]
    person = person_floor(lo, hi, delta).mean(axis=-1)
    if delta == 0.0:
        m_lo, m_hi = _sigmoid(lo).mean(axis=-1), _sigmoid(hi).mean(axis=-1)
        answer = np.where((m_lo <= 0.5) & (m_hi >= 0.5), np.log(2.0),
                          np.maximum(_xlogx(m_lo) + _xlogx(1 - m_lo),
                                     _xlogx(m_hi) + _xlogx(1 - m_hi)))
    else:
        at_lo, at_hi = _weak_probs(lo, delta), _weak_probs(hi, delta)
        # P_A rises with x, P_B falls; P_E's range from theirs: each term's largest -p log p
        pa = (at_lo[0].mean(-1), at_hi[0].mean(-1))
        pb = (at_hi[1].mean(-1), at_lo[1].mean(-1))
        pe = (np.clip(1 - pa[1] - pb[1], 0, 1), np.clip(1 - pa[0] - pb[0], 0, 1))

        def top(lo_p: np.ndarray, hi_p: np.ndarray) -> np.ndarray:
            return _xlogx(np.clip(np.exp(-1.0), lo_p, hi_p))

        answer = np.minimum(top(*pa) + top(*pb) + top(*pe), np.log(3.0))
    bound: np.ndarray = answer - person
    return bound


def scored_fraction(features: np.ndarray, w: np.ndarray, delta: float, size: int) -> float:
    """The fraction of pairs in leaf pairs whose bound reaches the best pair's value."""
    from easyq_tui.acquisition import best_pair

    best_nats = best_pair(features, w, delta)[2] * np.log(2.0)
    r = features @ w.T
    groups = leaves(r, size)
    bound = upper_bounds(r, groups, delta)
    sizes = np.array([len(g) for g in groups], dtype=float)
    a, b = np.triu_indices(len(groups))
    pairs = np.where(a == b, sizes[a] * (sizes[a] - 1) / 2, sizes[a] * sizes[b])
    keep = bound[a, b] >= best_nats - 1e-9
    return float(pairs[keep].sum() / pairs.sum())


def _driver_posteriors(features: np.ndarray, stages: tuple[int, ...]) -> dict[int, np.ndarray]:
    """The strict learner's samples on `features` after each stage's simulated answers."""
    import easyq_tui as eq

    rng = np.random.default_rng(1)
    true_w = rng.standard_normal(features.shape[1])
    true_w = true_w / float(np.linalg.norm(true_w))
    learner = eq.Learner(features, query_type="strict", feature_std=np.ones(features.shape[1]),
                         seed=3)
    out = {}
    for k in range(max(stages) + 1):
        question = learner.next_question()
        if k in stages:
            out[k] = learner.samples
        x = (features[question.a] - features[question.b]) @ true_w
        learner.answer(question, "A" if 5 * x + rng.logistic() > 0 else "B")
    return out


def run(quick: bool = False) -> dict[str, Any]:
    from benchmarks.core import _data
    from easyq_tui.pool import load_pool

    pools = (1000,) if quick else (1000, 4000)
    data = _data(1000, 4, 100, 30)
    w = data["samples"].w
    rng = np.random.default_rng(1)
    out: dict[str, Any] = {"core_posterior": {}, "driver": {}}
    for n in pools:
        features = data["features"] if n == 1000 else rng.standard_normal((n, 4))
        out["core_posterior"][str(n)] = {
            kind: {str(s): scored_fraction(features, w, delta, s) for s in LEAVES}
            for kind, delta in (("strict", 0.0), ("weak", 1.0))}
    stages = (0, 10) if quick else (0, 3, 10, 20, 30)
    for n in pools:
        features = load_pool("driver", n, 0).features
        posteriors = _driver_posteriors(features, stages)
        out["driver"][str(n)] = {str(k): {str(s): scored_fraction(features, w_k, 0.0, s)
                                          for s in LEAVES}
                                 for k, w_k in posteriors.items()}
    return out


if __name__ == "__main__":
    print(json.dumps(run("--quick" in sys.argv), indent=1))

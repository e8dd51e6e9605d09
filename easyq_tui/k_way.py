"""Questions of K options: "which is best?" (best of K) and "put them in order" (a ranking).

The person's answer model is the strict K-way softmax of paper Eq. 5, P(k) = softmax(beta R)_k
with R_k = w . Phi(option k); a full ranking o_1 > o_2 > ... > o_K is Plackett-Luce, the product
of successive softmaxes: P = prod_t softmax over {o_t, ..., o_K} of beta R, at o_t.

- `log_likelihood_ranking`: the Plackett-Luce log-likelihood (best of K is a ranking of length 1).
- `choice_sets` / `pack`: an answer as the sampler's choice-set terms (`posterior.sample_posterior`
  `sets=`): one term per stage, the differences Phi(other) - Phi(chosen).
- `best_subset`: the K options of a pool maximising the information gain of a best-of-K question
  (Eq. 4 with K answers). There are C(N, K) subsets (1.7e8 for N = 1000, K = 3), so it grows the
  best pair one option at a time, then swaps members for pool trajectories while that improves
  (a local search, tested against `best_subset_exhaustive` on small pools).
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Sequence

import numpy as np

from easyq_tui import acquisition
from easyq_tui.choice_model import log_probs_strict
from easyq_tui.errors import EasyqError

K_MAX = 4
LN2 = float(np.log(2.0))


def log_likelihood_ranking(rewards: np.ndarray, order: Sequence[int],
                           beta: float | np.ndarray = 1.0) -> np.ndarray:
    """Plackett-Luce log P(order | rewards): sum over stages t of log softmax(beta R)[o_t] among
    the options not yet placed.

    Args:
        rewards: (S, K) rewards of the K options under S parameter samples.
        order: the options from most to least preferred; a prefix (e.g. only the best) is the
            likelihood of that prefix (best of K: `order = [chosen]`).
        beta: scalar or (S,).

    Returns:
        (S,) log-likelihoods.
    """
    r = np.asarray(rewards, dtype=float)
    order = [int(o) for o in order]
    if len(set(order)) != len(order) or not all(0 <= o < r.shape[1] for o in order):
        raise EasyqError(f"a ranking lists distinct options 0..{r.shape[1] - 1}, not {order}")
    left = list(range(r.shape[1]))
    total = np.zeros(r.shape[0])
    for o in order[: r.shape[1] - 1]:  # the last stage has one option: probability 1
        logp = log_probs_strict(r[:, left], np.asarray(beta, dtype=float))
        total += logp[:, left.index(o)]
        left.remove(o)
    return total


def choice_sets(features: np.ndarray, order: Sequence[int]) -> list[np.ndarray]:
    """The sampler's terms of one answer: for each stage, Phi(others left) - Phi(chosen).

    Args:
        features: (K, d) the options' features.
        order: as in `log_likelihood_ranking`.

    Returns:
        One (k - 1, d) array per stage (stages with a single option left are dropped).
    """
    f = np.asarray(features, dtype=float)
    left = list(range(len(f)))
    out = []
    for o in order:
        left.remove(int(o))
        if not left:
            break
        out.append(f[left] - f[int(o)])
    return out


def pack(terms: Sequence[np.ndarray], d: int) -> tuple[np.ndarray, np.ndarray]:
    """Stack choice-set terms for `posterior.sample_posterior(..., sets=...)`.

    Returns:
        (T, K_MAX - 1, d) differences (zero-padded) and (T,) the rows used in each.
    """
    diffs = np.zeros((len(terms), K_MAX - 1, d))
    sizes = np.zeros(len(terms), dtype=np.int64)
    for t, term in enumerate(terms):
        term = np.asarray(term, dtype=float).reshape(-1, d)
        if not 1 <= len(term) <= K_MAX - 1:
            raise EasyqError(f"a question has 2 to {K_MAX} options")
        diffs[t, : len(term)] = term
        sizes[t] = len(term)
    return diffs, sizes


def _information(rewards: np.ndarray, beta: float | np.ndarray) -> np.ndarray:
    """Information gain (bits) of best-of-K questions from (Q, M, K) rewards."""
    logp = log_probs_strict(rewards, np.asarray(beta, dtype=float))
    p = np.exp(logp)
    human = -(p * logp).sum(axis=-1).mean(axis=-1)
    pbar = p.mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        robot = -np.where(pbar > 0, pbar * np.log(pbar), 0.0).sum(axis=-1)
    out: np.ndarray = np.clip((robot - human) / LN2, 0.0, np.log2(rewards.shape[-1]))
    return out


def information_gain(features: np.ndarray, subsets: np.ndarray, samples: np.ndarray,
                     beta: float | np.ndarray = 1.0) -> np.ndarray:
    """Information gain (bits) of best-of-K questions given as index subsets of a pool.

    Args:
        features: (N, d) pool features.
        subsets: (Q, K) pool indices of each question's options.
        samples: (M, d) posterior samples of w.

    Returns:
        (Q,) values in [0, log2 K].
    """
    r = np.asarray(features, dtype=float) @ np.asarray(samples, dtype=float).T  # (N, M)
    return _information(np.transpose(r[np.asarray(subsets)], (0, 2, 1)), beta)


def _key(subset: Sequence[int]) -> tuple[int, ...]:
    return tuple(sorted(int(i) for i in subset))


def best_subset(features: np.ndarray, samples: np.ndarray, k: int,
                exclude: Collection[Sequence[int]] = (), *, beta: float | np.ndarray = 1.0,
                max_sweeps: int = 10) -> tuple[tuple[int, ...], float]:
    """A K-subset of the pool with (near-)maximal best-of-K information gain.

    Grows the best pair (`acquisition.best_pair`, strict) one option at a time, adding the
    trajectory that most increases the information gain; then sweeps over the members, swapping
    each for the pool trajectory that most increases it, until a sweep changes nothing or
    `max_sweeps` sweeps. Each step scores all N candidates at once: O(N M K) per step.

    Args:
        features: (N, d) pool features.
        samples: (M, d) posterior samples of w.
        k: options per question, 2 to K_MAX.
        exclude: subsets already asked (any order), never returned.
        beta: scalar or (M,) rationality.
        max_sweeps: limit of improvement sweeps.

    Returns:
        (sorted pool indices, information gain in bits).

    Raises:
        EasyqError: k out of range, or no unasked subset is found.
    """
    f = np.asarray(features, dtype=float)
    w = np.asarray(samples, dtype=float)
    n = len(f)
    if not 2 <= k <= min(K_MAX, n):
        raise EasyqError(f"a question has 2 to {min(K_MAX, n)} options, not {k}")
    asked = {_key(s) for s in exclude}
    r = f @ w.T  # (N, M)
    pairs = [s for s in asked if len(s) == 2] if k == 2 else []
    i, j, _ = acquisition.best_pair(f, w, 0.0, method="information", exclude=pairs, beta=beta)
    current = [i, j]
    # e^(beta R - c) once per search: every step below scores the pool from it
    shifted = r * np.asarray(beta, dtype=float)
    shifted -= shifted.max(axis=0)
    a = np.exp(shifted)
    a_shifted = a * shifted
    while len(current) < k:
        current.append(_best_member(r, a, a_shifted, current, None, asked, k, beta)[0])
    value = float(_information(r[current].T[None], beta)[0])
    for _ in range(max_sweeps):
        changed = False
        for slot in range(k):
            cand, v = _best_member(r, a, a_shifted, current, slot, asked, k, beta)
            if v > value + 1e-12 and cand != current[slot]:
                current[slot], changed = cand, True
                value = float(_information(r[current].T[None], beta)[0])
        if not changed:
            break
    key = _key(current)
    if key in asked or len(set(key)) < k:
        raise EasyqError("no unasked question of this size was found")
    return key, value


def _best_member(r: np.ndarray, a: np.ndarray, a_shifted: np.ndarray, current: list[int],
                 slot: int | None, asked: set[tuple[int, ...]], k: int,
                 beta: float | np.ndarray) -> tuple[int, float]:
    """The pool index that, put in `slot` (or appended), maximises the information gain.

    With a = e^(beta R - c) ((N, M), with `a_shifted` = a (beta R - c)) and S the sum of a over
    the options, log p_k = beta R_k - c - log S,
    so the person's entropy is log S - sum_k a_k (beta R_k - c) / S: every candidate is scored
    from running sums over the other options, without forming the (N, M, K) softmax.
    """
    others = [c for s, c in enumerate(current) if s != slot]
    s = a[others].sum(axis=0) + a
    if not np.all(s > 0):  # exp underflow (rewards hundreds apart): the plain formula
        n = r.shape[0]
        rewards = np.empty((n, r.shape[1], len(others) + 1))
        rewards[:, :, :-1] = r[others].T[None]
        rewards[:, :, -1] = r
        values = _information(rewards, beta)
    else:
        inv = 1.0 / s
        human = (np.log(s) - (a_shifted[others].sum(axis=0) + a_shifted) * inv).mean(axis=1)
        pbar = [(a * inv).mean(axis=1)] + [(a[o] * inv).mean(axis=1) for o in others]
        with np.errstate(divide="ignore", invalid="ignore"):
            robot = -sum(np.where(p > 0, p * np.log(p), 0.0) for p in pbar)
        values = (robot - human) / LN2
    values[others] = -np.inf  # a member cannot be its own rival
    if len(others) + 1 == k and asked:
        for cand in range(len(values)):
            if _key(others + [cand]) in asked:
                values[cand] = -np.inf
    best = int(np.argmax(values))
    return best, float(values[best])


def best_subset_exhaustive(features: np.ndarray, samples: np.ndarray, k: int,
                           beta: float | np.ndarray = 1.0, chunk: int = 4096
                           ) -> tuple[tuple[int, ...], float]:
    """The exact best K-subset by scoring all C(N, K) of them (small pools only: the reference)."""
    f = np.asarray(features, dtype=float)
    r = f @ np.asarray(samples, dtype=float).T
    best, best_v = None, -np.inf
    combos = itertools.combinations(range(len(f)), k)
    while True:
        block = np.array(list(itertools.islice(combos, chunk)))
        if not len(block):
            break
        v = _information(np.transpose(r[block], (0, 2, 1)), beta)
        t = int(np.argmax(v))
        if v[t] > best_v:
            best, best_v = tuple(int(x) for x in block[t]), float(v[t])
    assert best is not None
    return best, best_v

"""Query objectives (score only) and `best_pair`, the search over a pool's pairs.

Scores, over pair differences psi (Q, d) = Phi(A) - Phi(B) and posterior samples (M, d):
- `information_gain`: paper Eq. 4, in bits, = H(q | Q) - E_w H(q | w, Q) (Eq. 6), in
  [0, log2 K] (K = 2 strict, 3 weak);
- `volume_removal`: paper Eq. 1/2, E_q E_w [1 - P(q | Q, w)] = 1 - sum_q (mean_w P(q | Q, w))^2;
- `random_score`: iid uniform scores (its argmax is a uniformly random pair);
- `information_gain_strict`, `volume_removal_strict`: strict queries of K >= 2 trajectories.

delta is a scalar or an (M,) array (one threshold per sample, for a learned delta); delta = 0
(everywhere) means strict questions (two answers). beta likewise (scalar or (M,)).

`best_pair` scores all N (N - 1) / 2 unordered pairs with a compiled kernel
(`easyq_tui._kernels.best_pairs`) that never holds more than the (N, M) exponentiated rewards;
`best_pair_reference` is the plain numpy version it is tested against.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from typing import Any

import numpy as np

from easyq_tui import numerics
from easyq_tui.choice_model import log_probs_strict, log_probs_weak
from easyq_tui.errors import EasyqError

LN2 = float(np.log(2.0))


def _w(samples: np.ndarray) -> np.ndarray:
    w = np.asarray(samples, dtype=float)
    if w.ndim != 2:
        raise EasyqError(f"samples must be (M, d), got shape {w.shape}")
    return w


def _is_strict(delta: float | np.ndarray) -> bool:
    return not np.any(np.asarray(delta, dtype=float) != 0.0)


def pair_log_probs(psi: np.ndarray, samples: np.ndarray, delta: float | np.ndarray = 0.0,
                   beta: float | np.ndarray = 1.0) -> np.ndarray:
    """log P(q | Q, w) of pairwise queries for every sample.

    Args:
        psi: (Q, d) feature differences Phi(A) - Phi(B).
        samples: (M, d) posterior samples of w.
        delta: scalar or (M,); 0 everywhere gives strict queries.
        beta: scalar or (M,).

    Returns:
        (Q, M, K) log-probabilities of [A, B] (K = 2, strict) or [A, B, equal] (K = 3).
    """
    x = np.asarray(psi, dtype=float) @ _w(samples).T
    if _is_strict(delta):
        x = x * np.asarray(beta, dtype=float)
        return log_probs_strict(np.stack([x, np.zeros_like(x)], axis=-1))
    return log_probs_weak(x, delta, beta)


def _entropies(logp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(robot, human) entropies in nats of (Q, M, K) log-probabilities: H(mean P), mean H(P)."""
    p = np.exp(logp)
    with np.errstate(invalid="ignore"):
        human = -np.where(p > 0, p * logp, 0.0).sum(axis=-1).mean(axis=-1)
    pbar = p.mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        robot = -np.where(pbar > 0, pbar * np.log(pbar), 0.0).sum(axis=-1)
    return robot, human


def _information(logp: np.ndarray) -> np.ndarray:
    robot, human = _entropies(logp)
    k = logp.shape[-1]
    return np.clip((robot - human) / LN2, 0.0, np.log2(k))


def _volume(logp: np.ndarray) -> np.ndarray:
    pbar = np.exp(logp).mean(axis=1)
    return 1.0 - (pbar**2).sum(axis=-1)


def information_gain(psi: np.ndarray, samples: np.ndarray, delta: float | np.ndarray = 0.0,
                     beta: float | np.ndarray = 1.0) -> np.ndarray:
    """Expected information gain of pairwise queries, paper Eq. 4, in bits.

    Args:
        psi: (Q, d) feature differences Phi(A) - Phi(B).
        samples: (M, d) posterior samples of w.
        delta: scalar or (M,) About-Equal threshold; 0 means strict queries.
        beta: scalar or (M,) rationality.

    Returns:
        (Q,) information gain in [0, 1] (strict) or [0, log2 3] (weak).
    """
    return _information(pair_log_probs(psi, samples, delta, beta))


def volume_removal(psi: np.ndarray, samples: np.ndarray, delta: float | np.ndarray = 0.0,
                   beta: float | np.ndarray = 1.0) -> np.ndarray:
    """Volume removal of pairwise queries, paper Eq. 1/2: 1 - sum_q (mean_w P(q | Q, w))^2.

    Args:
        psi: (Q, d) feature differences.
        samples: (M, d) posterior samples of w.
        delta: scalar or (M,); 0 means strict queries.
        beta: scalar or (M,).

    Returns:
        (Q,) values in [0, 1 - 1/K]; the trivial query psi = 0 attains the maximum (Theorem 1).
    """
    return _volume(pair_log_probs(psi, samples, delta, beta))


def random_score(psi: np.ndarray, samples: np.ndarray, delta: float | np.ndarray = 0.0,
                 beta: float | np.ndarray = 1.0, *, rng: np.random.Generator) -> np.ndarray:
    """iid uniform scores: the argmax is a uniformly random query.

    Returns:
        (Q,) values in [0, 1).
    """
    return rng.random(len(psi))


def _strict_log_probs(features: np.ndarray, samples: np.ndarray,
                      beta: float | np.ndarray) -> np.ndarray:
    f = np.asarray(features, dtype=float)
    if f.ndim != 3:
        raise EasyqError(f"features must be (Q, K, d), got shape {f.shape}")
    rewards = np.einsum("qkd,md->qmk", f, _w(samples))
    return log_probs_strict(rewards, np.asarray(beta, dtype=float))


def information_gain_strict(features: np.ndarray, samples: np.ndarray,
                            beta: float | np.ndarray = 1.0) -> np.ndarray:
    """Information gain (bits, Eq. 4) of strict queries of K trajectories.

    Args:
        features: (Q, K, d) features of the K options of each query.
        samples: (M, d) posterior samples.
        beta: scalar or (M,).

    Returns:
        (Q,) values in [0, log2 K].
    """
    return _information(_strict_log_probs(features, samples, beta))


def volume_removal_strict(features: np.ndarray, samples: np.ndarray,
                          beta: float | np.ndarray = 1.0) -> np.ndarray:
    """Volume removal (Eq. 1/2) of strict queries of K trajectories.

    Args:
        features: (Q, K, d).
        samples: (M, d).
        beta: scalar or (M,).

    Returns:
        (Q,) values in [0, 1 - 1/K].
    """
    return _volume(_strict_log_probs(features, samples, beta))


OBJECTIVES: dict[str, Callable[..., np.ndarray]] = {
    "information": information_gain,
    "volume": volume_removal,
    "random": random_score,
}


def objective(name: str) -> Callable[..., np.ndarray]:
    """The scoring function of a method name.

    Raises:
        EasyqError: unknown name (the message lists the valid ones).
    """
    try:
        return OBJECTIVES[name]
    except (KeyError, TypeError):
        raise EasyqError(
            f"unknown method {name!r} (choose from {', '.join(OBJECTIVES)})"
        ) from None


# ---- best_pair ------------------------------------------------------------------------------

CostFn = Callable[[np.ndarray], np.ndarray]


def _excluded(exclude: Collection[tuple[int, int]], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Excluded pairs as CSR (ptr (N+1,), sorted j > i per row i); either order accepted."""
    if not len(exclude):
        return np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    pairs = np.asarray([tuple(p) for p in exclude], dtype=np.int64).reshape(-1, 2)
    lo, hi = pairs.min(axis=1), pairs.max(axis=1)
    if lo.min() < 0 or hi.max() >= n:
        raise EasyqError(f"an excluded pair is outside the pool of {n}")
    keep = lo != hi
    codes = np.unique(lo[keep] * n + hi[keep])
    rows, cols = codes // n, codes % n
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr), cols.astype(np.int64)


def _cost_args(cost: CostFn | None, features: np.ndarray,
               chunk_rows: int = 64) -> tuple[int, float, np.ndarray]:
    """(mode, epsilon, condensed costs) for the kernel: see `_kernels._pair_cost`."""
    if cost is None:
        return 0, 0.0, np.zeros(0)
    kind = getattr(cost, "kind", None)
    eps = getattr(cost, "epsilon", None)
    if kind == "constant" and eps is not None:
        return 1, float(eps), np.zeros(0)
    if kind == "interpretability" and eps is not None:
        return 2, float(eps), np.zeros(0)
    # Any callable: evaluate it once on every pair, a block of rows at a time.
    n = len(features)
    out = np.empty(n * (n - 1) // 2)
    pos = 0
    for i0 in range(0, n - 1, chunk_rows):
        ii, jj = _pairs_of_rows(i0, min(i0 + chunk_rows, n - 1), n)
        out[pos:pos + len(ii)] = np.asarray(cost(features[ii] - features[jj]), dtype=float)
        pos += len(ii)
    return 3, 0.0, out


def _pairs_of_rows(i0: int, i1: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """All pairs (i, j), i0 <= i < i1, j > i, in row-major (condensed) order."""
    rows = np.arange(i0, i1)
    counts = n - 1 - rows
    ii = np.repeat(rows, counts)
    starts = np.cumsum(counts) - counts
    jj = np.arange(len(ii)) - np.repeat(starts, counts) + np.repeat(rows + 1, counts)
    return ii, jj


def _shifted_rewards(features: np.ndarray, w: np.ndarray,
                     beta: float | np.ndarray) -> tuple[np.ndarray, float]:
    """(N, M) R - c, with c each sample's mid-range, and the largest half-range."""
    r = (features @ w.T) * np.asarray(beta, dtype=float)
    hi, lo = r.max(axis=0), r.min(axis=0)
    r -= (hi + lo) / 2
    return np.ascontiguousarray(r), float(((hi - lo) / 2).max())


def _check_pool(features: np.ndarray, w: np.ndarray) -> np.ndarray:
    f = np.ascontiguousarray(features, dtype=np.float64)
    if f.ndim != 2 or len(f) < 2:
        raise EasyqError(f"the pool needs at least 2 trajectories (N, d), got shape {f.shape}")
    if f.shape[1] != w.shape[1]:
        raise EasyqError(f"pool has d = {f.shape[1]} features, samples have d = {w.shape[1]}")
    return f


def best_pair(
    features: np.ndarray,
    samples: np.ndarray,
    delta: float | np.ndarray = 0.0,
    method: str = "information",
    exclude: Collection[tuple[int, int]] = (),
    *,
    cost: CostFn | None = None,
    rng: np.random.Generator | None = None,
    beta: float | np.ndarray = 1.0,
) -> tuple[int, int, float]:
    """The best unordered pair of a pool under a method's objective.

    Args:
        features: (N, d) pool features.
        samples: (M, d) posterior samples of w.
        delta: scalar or (M,) per-sample About-Equal threshold (pass Samples.delta as is when
            delta is learned); 0 means strict questions.
        method: "information", "volume" or "random".
        exclude: pairs (i, j) not to ask (either order), e.g. the ones already asked.
        cost: c(Q), a stopping.Cost or any callable psi (Q, d) -> (Q,); subtracted from the
            objective.
        rng: the generator for "random".
        beta: scalar or (M,) rationality.

    Returns:
        (i, j, value) with i < j (A = features[i], B = features[j]); value is the objective minus
        cost (for "random": the information gain of the drawn pair, minus its cost).

    Raises:
        EasyqError: unknown method, a pool of fewer than 2, or every pair excluded.
    """
    numerics.check_inputs(features, samples, delta, beta)  # NaN in, j = -1 out, otherwise
    objective(method)
    w = _w(samples)
    f = _check_pool(features, w)
    n = len(f)
    ptr, idx = _excluded(exclude, n)
    if len(idx) >= n * (n - 1) // 2:
        raise EasyqError("every pair of the pool has been asked")
    if method == "random":
        return _random_pair(f, w, delta, beta, ptr, idx, cost, rng)
    from easyq_tui import _kernels

    mode, eps, cost_vec = _cost_args(cost, f)
    r, half = _shifted_rewards(f, w, beta)
    if half > 300.0:
        # exp(R - c) would leave double range: fall back to the log-space reference.
        return best_pair_reference(f, w, delta, method, exclude, cost=cost, beta=beta)
    m = w.shape[0]
    weak = not _is_strict(delta)
    dl = np.broadcast_to(np.asarray(delta, dtype=float), (m,)).astype(float)
    if np.any(dl < 0):
        raise EasyqError("delta must be >= 0")
    e1 = np.expm1(2 * dl)
    with np.errstate(divide="ignore"):
        le = np.where(dl > 0, np.log(np.where(dl > 0, e1, 1.0)), 0.0)
    # A chunk's product of (a_i + a_j) stays within e^(+-600).
    chunk = int(max(1, min(m, 600.0 // (half + LN2))))
    # float32 doubles the SIMD lanes (measured 3x faster). It only ranks the pairs; the winner's
    # value is recomputed in float64 below. Wide rewards keep float64 (range).
    ftype = np.float32 if half <= 15.0 and dl.max() <= 10.0 else np.float64
    a, r, dd, dl, e1, le = (np.ascontiguousarray(x, dtype=ftype)
                            for x in (np.exp(r), r, np.exp(dl), dl, e1, le))
    out_val = np.empty(n)
    out_j = np.empty(n, dtype=np.int64)
    _kernels.best_pairs(a, r, weak, dd, dl, e1, le, _kernels.weak_constants(ftype), chunk,
                        0 if method == "information" else 1, mode, eps, f, cost_vec, ptr, idx,
                        out_val, out_j)
    out_val[out_j < 0] = -np.inf
    i = int(np.argmax(out_val))
    j = int(out_j[i])
    psi = (f[i] - f[j])[None, :]
    value = float(OBJECTIVES[method](psi, w, delta, beta)[0])
    if cost is not None:
        value -= float(np.asarray(cost(psi), dtype=float)[0])
    return i, j, value


def _random_pair(f: np.ndarray, w: np.ndarray, delta: float | np.ndarray,
                 beta: float | np.ndarray, ptr: np.ndarray, idx: np.ndarray,
                 cost: CostFn | None, rng: np.random.Generator | None) -> tuple[int, int, float]:
    if rng is None:
        raise EasyqError("method 'random' needs a random generator (rng)")
    n = len(f)
    total = n * (n - 1) // 2
    asked = {(int(i), int(j)) for i in range(n) for j in idx[ptr[i]:ptr[i + 1]]}
    # Rejection is fast while few pairs are asked; enumerate when most are.
    if len(asked) < total // 2:
        while True:
            i, j = sorted(int(v) for v in rng.choice(n, size=2, replace=False))
            if (i, j) not in asked:
                break
    else:
        free = [(i, j) for i in range(n) for j in range(i + 1, n) if (i, j) not in asked]
        i, j = free[int(rng.integers(len(free)))]
    psi = (f[i] - f[j])[None, :]
    value = float(information_gain(psi, w, delta, beta)[0])
    if cost is not None:
        value -= float(np.asarray(cost(psi), dtype=float)[0])
    return i, j, value


def best_pair_reference(
    features: np.ndarray,
    samples: np.ndarray,
    delta: float | np.ndarray = 0.0,
    method: str = "information",
    exclude: Collection[tuple[int, int]] = (),
    *,
    cost: CostFn | None = None,
    beta: float | np.ndarray = 1.0,
    block_pairs: int = 20000,
) -> tuple[int, int, float]:
    """`best_pair` in plain numpy over blocks of pairs (the kernel's reference; log space).

    Args: as `best_pair` ("information" or "volume"); block_pairs bounds the memory.

    Returns:
        (i, j, value), ties broken by the first pair in row-major order.
    """
    score: Any = objective(method)
    if method == "random":
        raise EasyqError("the reference has no 'random'")
    w = _w(samples)
    f = _check_pool(features, w)
    n = len(f)
    ptr, idx = _excluded(exclude, n)
    banned = np.repeat(np.arange(n), np.diff(ptr)) * n + idx
    best = (-1, -1, -np.inf)
    rows = max(1, block_pairs // n)
    for i0 in range(0, n - 1, rows):
        ii, jj = _pairs_of_rows(i0, min(i0 + rows, n - 1), n)
        psi = f[ii] - f[jj]
        v = score(psi, w, delta, beta)
        if cost is not None:
            v = v - np.asarray(cost(psi), dtype=float)
        v = np.where(np.isin(ii * n + jj, banned), -np.inf, v)
        k = int(np.argmax(v))
        if v[k] > best[2]:
            best = (int(ii[k]), int(jj[k]), float(v[k]))
    if best[0] < 0:
        raise EasyqError("every pair of the pool has been asked")
    return best

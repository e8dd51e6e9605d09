"""Query objectives (score only) and `best_pair`, the search over a pool's pairs.

Scores, over pair differences psi (Q, d) = Phi(A) - Phi(B) and posterior samples (M, d):
- `information_gain`: paper Eq. 4, in bits, = H(q | Q) - E_w H(q | w, Q) (Eq. 6), in
  [0, log2 K] (K = 2 strict, 3 weak);
- `volume_removal`: paper Eq. 1/2, E_q E_w [1 - P(q | Q, w)] = 1 - sum_q (mean_w P(q | Q, w))^2;
- `random_score`: iid uniform scores (its argmax is a uniformly random pair);
- `information_gain_strict`, `volume_removal_strict`: strict queries of K >= 2 trajectories.

delta is a scalar or an (M,) array (one threshold per sample, for a learned delta); delta = 0
(everywhere) means strict questions (two answers). beta likewise (scalar or (M,)).

`best_pair` scores all N (N - 1) / 2 unordered pairs with compiled float32 kernels
(`easyq_tui._kernels.strict_rows`, `weak_rows`) that never hold more than the (M, N)
exponentiated rewards, on blocks of rows over threads (optional progress callback), and
rescores every pair within float32's error of the best in float64, so the answer is the float64
best pair; `best_pair_reference` is the plain numpy version it is tested against. `warm_up`
compiles the first question's kernels ahead of time (call it in a background thread).

Planner methods (`PLANNER_METHODS`), which ask the best pool trajectories of two posterior
samples: `disagreement` (Katz et al. 2019), `max_regret` (Wilde et al. 2020), `thompson` (Tucker
et al. 2020), over the candidate sample pairs of `planner_candidates`; `best_pair` dispatches
them to `best_planner_pair`. `top_pairs` lists the best C pairs of any method (a batch's
candidates). Over 400 lines: one search over a pool's pairs, its kernels' inputs, references and
the methods it serves belong together.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
from collections.abc import Callable, Collection
from typing import Any

import numpy as np

from easyq_tui import _kernel_numbers, numerics
from easyq_tui.choice_model import answer_log_probs, log_probs_strict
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
    return answer_log_probs(x, not _is_strict(delta), delta, beta)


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
    bits: np.ndarray = np.clip((robot - human) / LN2, 0.0, np.log2(k))
    return bits


def _volume(logp: np.ndarray) -> np.ndarray:
    pbar = np.exp(logp).mean(axis=1)
    removed: np.ndarray = 1.0 - (pbar**2).sum(axis=-1)
    return removed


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
            f"unknown method {name!r} (choose from {', '.join((*OBJECTIVES, *PLANNER_METHODS))})"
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


# Pairs per block of rows: a block is the unit of work of a thread and of the progress callback
# (about 1 ms of float32 work at M = 100), capped so that N = 10,000 still reports ~256 times.
BLOCK_PAIRS = 16384
MAX_BLOCKS = 256
# float32 ranks the pairs only if the rewards (plus delta) stay within e^+-40 (range), and the
# compiled kernels run in float64 up to e^+-300; wider goes to the numpy reference.
FLOAT32_RANGE = 40.0
FLOAT64_RANGE = 300.0
# Near-ties within the float32 tolerance are rescored with the numpy objective while their rows
# hold at most this many pairs (and they number at most a tenth of it); beyond, their rows are
# scored again by the float64 kernel.
RESCORE_PAIRS = 200_000

Progress = Callable[[int, int], None]


def rank_tolerance(ftype: type, method: str, weak: bool) -> float:
    """How far (bits, or volume units) a kernel value may be from its float64 value.

    Every pair within twice this of the kernel's best is rescored in float64 with the numpy
    objective, so `best_pair` returns the float64 best pair. float32: the weak kernel's
    -log polynomial errs by at most NEGLOG_MAX_ERROR (1.6e-6 nats) per term, and the float32
    sums, reciprocals and logs by a few 1e-7 (measured max over the tests' pools, including
    reward ranges up to e^+-40 and per-sample delta: 3.4e-6 bits); the tolerance keeps a
    factor of about 10 above that. Volume removal: 3.7e-7 measured, 3e-6 allowed.
    """
    if ftype is np.float64:
        return 1e-9
    if method == "volume":
        return 3e-6  # measured max error 3.7e-7: no logs, only sums of probabilities
    bound = 3e-5
    if weak:
        bound += 2 * _kernel_numbers.NEGLOG_MAX_ERROR / LN2
    return bound


def _blocks(n: int, rows: np.ndarray | None = None) -> list[tuple[np.ndarray, int]]:
    """Contiguous row ranges of about equal pair counts: [(rows, pairs)]."""
    if rows is None:
        rows = np.arange(n - 1)
    counts = n - 1 - rows
    total = int(counts.sum())
    nb = max(1, min(MAX_BLOCKS, total // BLOCK_PAIRS, len(rows)))
    edges = np.searchsorted(np.cumsum(counts), np.linspace(0, total, nb + 1)[1:-1], side="right")
    starts = np.concatenate([[0], edges])
    return [(part, int(counts[s0:s0 + len(part)].sum()))
            for s0, part in zip(starts, np.split(rows, edges), strict=True) if len(part)]


_EXECUTOR: list[Any] = []  # the helper threads, made on first use, shared by all calls
_EXECUTOR_LOCK = threading.Lock()


def search_threads() -> int:
    """Threads `best_pair` uses: numba's thread count (NUMBA_NUM_THREADS, or numba.set_num_threads
    on the calling thread, as `easyq simulate` workers set 1), at most the CPUs."""
    import numba

    return max(1, min(int(numba.get_num_threads()), os.cpu_count() or 1))


def _run_blocks(fn: Callable[[np.ndarray], Any], blocks: list[tuple[np.ndarray, int]],
                progress: Progress | None, threads: int | None = None) -> list[Any]:
    """fn(rows) of every block, on the calling thread and `threads` (default search_threads())
    - 1 helpers (the JIT kernels release the GIL); blocks are handed out one at a time, so a
    thread that a busy machine slows down does less of the work. progress(done, total) in
    pairs is called on the calling thread after each of its blocks and at the end."""
    total = sum(w for _, w in blocks)
    results: list[Any] = [None] * len(blocks)
    nthreads = min(search_threads() if threads is None else threads, len(blocks))
    if nthreads <= 1:
        done = 0
        for b, (rows, weight) in enumerate(blocks):
            results[b] = fn(rows)
            done += weight
            if progress is not None:
                progress(done, total)
        return results
    from concurrent.futures import ThreadPoolExecutor

    counter = itertools.count()
    lock = threading.Lock()
    state = {"done": 0, "stop": False}

    def work() -> bool:
        ran = False
        while not state["stop"]:
            b = next(counter)
            if b >= len(blocks):
                break
            results[b] = fn(blocks[b][0])
            ran = True
            with lock:
                state["done"] += blocks[b][1]
        return ran

    with _EXECUTOR_LOCK:
        if not _EXECUTOR or _EXECUTOR[0]._max_workers < nthreads - 1:
            if _EXECUTOR:
                _EXECUTOR.pop().shutdown(wait=False)
            _EXECUTOR.append(ThreadPoolExecutor(max_workers=nthreads - 1,
                                                thread_name_prefix="easyq-best-pair"))
        helpers = [_EXECUTOR[0].submit(work) for _ in range(nthreads - 1)]
    try:
        while True:
            b = next(counter)
            if b >= len(blocks):
                break
            results[b] = fn(blocks[b][0])
            with lock:
                state["done"] += blocks[b][1]
                done = state["done"]
            if progress is not None:
                progress(done, total)
    finally:
        state["stop"] = True  # a failing callback stops the helpers after their block
        for h in helpers:
            h.result()
    if progress is not None:
        progress(total, total)
    return results


def kernel_inputs(r: np.ndarray, delta: np.ndarray | None,
                  ftype: type) -> tuple[np.ndarray, np.ndarray, tuple[Any, ...]]:
    """The kernels' arrays from the shifted rewards r (N, M) (see `_shifted_rewards`).

    Args:
        r: (N, M) R - c.
        delta: (M,) per-sample delta for weak queries, None for strict.
        ftype: np.float32 or np.float64.

    Returns:
        ar (2, M', N) exp(r) and r sample-major (strict: M' = M padded to a multiple of 4 with
        neutral samples a = 1, R = 0); cst (4, M) e^delta, delta, e^{2 delta} - 1 and
        log(e^{2 delta} - 1) (0 where delta = 0; empty for strict); the kernel constants.
    """
    n, m = r.shape
    pad = 0 if delta is not None else -m % 4
    ar = np.zeros((2, m + pad, n), dtype=ftype)
    ar[1, :m] = r.T
    ar[0] = np.exp(ar[1].astype(float))
    if delta is None:
        return ar, np.zeros((4, 0), dtype=ftype), _kernel_numbers.kernel_constants(ftype, m, pad)
    e1 = np.expm1(2 * delta)
    with np.errstate(divide="ignore"):
        le = np.where(delta > 0, np.log(np.where(delta > 0, e1, 1.0)), 0.0)
    cst: np.ndarray = np.ascontiguousarray(np.stack([np.exp(delta), delta, e1, le]), dtype=ftype)
    return ar, cst, _kernel_numbers.kernel_constants(ftype, m)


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
    progress: Progress | None = None,
) -> tuple[int, int, float]:
    """The best unordered pair of a pool under a method's objective.

    Args:
        features: (N, d) pool features.
        samples: (M, d) posterior samples of w.
        delta: scalar or (M,) per-sample About-Equal threshold (pass Samples.delta as is when
            delta is learned); 0 means strict questions.
        method: "information", "volume", "random", or a planner method ("disagreement",
            "max-regret", "thompson": see `best_planner_pair`).
        exclude: pairs (i, j) not to ask (either order), e.g. the ones already asked.
        cost: c(Q), a stopping.Cost or any callable psi (Q, d) -> (Q,); subtracted from the
            objective.
        rng: the generator for "random".
        beta: scalar or (M,) rationality.
        progress: called as progress(done, total), in pairs scored, on the calling thread after
            each block of rows (about 1/256 of the pool's pairs or 16,384 pairs, whichever is
            more) and once at the end; an exception it raises stops the search and propagates.

    Returns:
        (i, j, value) with i < j (A = features[i], B = features[j]); value is the objective minus
        cost (for "random": the information gain of the drawn pair, minus its cost). Ties go to
        the first pair in row-major order, as in `best_pair_reference`.

    Raises:
        EasyqError: unknown method, a pool of fewer than 2, or every pair excluded.
    """
    numerics.check_inputs(features, samples, delta, beta)  # NaN in, j = -1 out, otherwise
    if method in PLANNER_METHODS:
        pair = best_planner_pair(features, samples, method, exclude, delta=delta, beta=beta,
                                 cost=cost, rng=rng)
        if progress is not None:
            total = len(features) * (len(features) - 1) // 2
            progress(total, total)
        return pair
    objective(method)
    w = _w(samples)
    f = _check_pool(features, w)
    n = len(f)
    ptr, idx = _excluded(exclude, n)
    if len(idx) >= n * (n - 1) // 2:
        raise EasyqError("every pair of the pool has been asked")
    if method == "random":
        pair = _random_pair(f, w, delta, beta, ptr, idx, cost, rng)
        if progress is not None:
            progress(n * (n - 1) // 2, n * (n - 1) // 2)
        return pair

    m = w.shape[0]
    weak = not _is_strict(delta)
    dl = np.broadcast_to(np.asarray(delta, dtype=float), (m,)).astype(float)
    if np.any(dl < 0):
        raise EasyqError("delta must be >= 0")
    r, half = _shifted_rewards(f, w, beta)
    reach = half + (float(dl.max()) if weak else 0.0)
    if reach > FLOAT64_RANGE or (weak and dl.max() > FLOAT64_RANGE / 2):
        # exp(R - c) would leave double range: the log-space reference.
        result = best_pair_reference(f, w, delta, method, exclude, cost=cost, beta=beta)
        if progress is not None:
            progress(n * (n - 1) // 2, n * (n - 1) // 2)
        return result
    ftype = np.float32 if reach <= FLOAT32_RANGE else np.float64
    mode, eps, cost_vec = _cost_args(cost, f)
    volume = method == "volume"

    def make_kernel(ft: type) -> tuple[Callable[..., int], np.ndarray, np.ndarray, int | None]:
        ar, cst, c = kernel_inputs(r, dl if weak else None, ft)
        vals = np.full(n, -np.inf)
        js = np.full(n, -1, dtype=np.int64)
        chunk = 120 if ft is np.float32 else 1000  # q >= 1/2: 2^-chunk stays normal
        rows_fn, threads = row_kernel(weak, ft)

        def kernel(rows: np.ndarray, thresh: float, cand: tuple[np.ndarray, ...]) -> int:
            if weak:
                return int(rows_fn(ar, cst, c, volume, mode, eps, f, cost_vec, ptr, idx, rows,
                                   thresh, vals, js, *cand))
            return int(rows_fn(ar, c, chunk, volume, mode, eps, f, cost_vec, ptr, idx, rows,
                               thresh, vals, js, *cand))
        return kernel, vals, js, threads

    kernel, out_val, out_j, threads = make_kernel(ftype)
    none = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    _run_blocks(lambda rows: kernel(rows, np.inf, none), _blocks(n), progress, threads)
    # Every pair whose kernel value is within 2 tol of the best (the true best among them) is
    # rescored in float64: listed (their rows scored again) and rescored with the numpy
    # objective when they are few; when many rows hold them (near-ties by the thousand, as
    # volume removal's at the prior: Theorem 1), those rows are scored again in float64.
    thresh = float(out_val.max()) - 2 * rank_tolerance(ftype, method, weak)
    if ftype is np.float32 and volume and not weak and cost is None:
        thresh = _volume_threshold(float(out_val.max()), ar_samples(m))
    rows = np.flatnonzero(out_val >= thresh)
    if ftype is np.float32 and int((n - 1 - rows).sum()) <= RESCORE_PAIRS:
        ci, cj = _candidates(kernel, n, rows, thresh, threads)
        if len(ci) <= RESCORE_PAIRS // 10:
            vals = _scores(method, f[ci] - f[cj], w, delta, beta, cost)
            k = int(np.argmax(vals))  # candidates are in row-major order: ties go to the first
            return int(ci[k]), int(cj[k]), float(vals[k])
    if ftype is np.float32:
        kernel, out_val, out_j, threads = make_kernel(np.float64)
        _run_blocks(lambda rows: kernel(rows, np.inf, none), _blocks(n, rows), None, threads)
    i = int(rows[np.argmax(out_val[rows])])
    j = int(out_j[i])
    return i, j, float(_scores(method, (f[i] - f[j])[None, :], w, delta, beta, cost)[0])


def ar_samples(m: int) -> int:
    """M', the strict kernel's samples: M padded to a multiple of 4 (`kernel_inputs`)."""
    return -(-m // 4) * 4


def _volume_threshold(best: float, m_padded: int) -> float:
    """The lowest strict volume-removal kernel value that may still be the float64 best.

    v = 2 P̄ (1 - P̄) = 1/2 - 2 (P̄ - 1/2)^2 falls with |P̄ - 1/2|, and the kernel knows P̄ to
    e = `_kernel_numbers.volume_p_error`: a pair can beat the kernel's best (deviation d_b)
    only if its kernel deviation is at most d_b + 2 e. A flat tolerance on v would be far looser near
    the maximum, where v is flat in P̄: 2 e in P̄ is only ~1e-10 of v there (and a flat 6e-6
    of v let thousands of near-ties through, so their rows were scored again in float64).
    """
    d_best = math.sqrt(max(0.5 - best, 0.0) / 2)
    reach = d_best + 2 * _kernel_numbers.volume_p_error(m_padded)
    return 0.5 - 2 * reach * reach


def _candidates(kernel: Callable[..., int], n: int, rows: np.ndarray,
                thresh: float, threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) of the pairs in `rows` with kernel value >= thresh, in row-major order."""

    def collect(block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cap = 256
        while True:
            cand = (np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap))
            found = kernel(block, thresh, cand)
            if found <= cap:
                return cand[0][:found], cand[1][:found]
            cap = found

    parts = _run_blocks(collect, _blocks(n, rows), None, threads)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _scores(method: str, psi: np.ndarray, w: np.ndarray, delta: float | np.ndarray,
            beta: float | np.ndarray, cost: CostFn | None, block: int = 20000) -> np.ndarray:
    """The numpy objective minus cost of each psi (Q, d), in blocks."""
    out = np.empty(len(psi))
    for k0 in range(0, len(psi), block):
        part = psi[k0:k0 + block]
        v = OBJECTIVES[method](part, w, delta, beta)
        if cost is not None:
            v = v - np.asarray(cost(part), dtype=float)
        out[k0:k0 + block] = v
    return out


_JIT_LOADING: set[bool] = set()  # weak or not: loading in the background
_JIT_LOCK = threading.Lock()
_JIT_READY: set[bool] = set()  # loaded by `warm_up`


def row_kernel(weak: bool, ftype: type) -> tuple[Callable[..., int], int | None]:
    """`best_pair`'s row kernel and its thread count (None: `search_threads()`).

    numba's JIT kernel, or, for float32 while this process has not loaded it yet, the one
    compiled ahead of time at install (`_aot`: same values, holds the GIL, so one thread),
    and then the JIT kernel loads in a daemon thread 1 s later (after a first question has
    been drawn) for the searches after it.
    """
    from easyq_tui import _aot

    name = "weak_rows" if weak else "strict_rows"
    # Not `_kernels.<name>.overloads`: importing `_kernels` imports numba (0.6 s), and another
    # thread (the sampler's warm-up) may be half-way through importing it.
    if ftype is np.float32 and weak not in _JIT_READY:
        aot = _aot.search_kernels()
        if aot is not None:
            with _JIT_LOCK:
                start = weak not in _JIT_LOADING
                _JIT_LOADING.add(weak)
            if start:
                timer = threading.Timer(1.0, warm_up, args=(weak,), kwargs={"sampler": False})
                timer.daemon = True
                timer.start()
            return aot[name], 1
    from easyq_tui import _kernels

    jit: Callable[..., int] = getattr(_kernels, name)  # a numba dispatcher
    return jit, None


def search_compiled(weak: bool) -> bool | None:
    """Whether `best_pair`'s kernels of this kind are compiled, in this process or in numba's
    on-disk cache for the current source (a fresh install's first search compiles them: 6-9 s
    on a 2-core machine). None: numba's cache could not be read (its private API changed).
    """
    from easyq_tui import _aot

    if _aot.search_kernels() is not None:
        return True  # compiled at install: no need to import numba (0.6 s) to ask it
    from easyq_tui import _kernels

    kernel: Any = _kernels.weak_rows if weak else _kernels.strict_rows  # a numba dispatcher
    try:
        # The cached code holds its callees too. An index with entries holds them for this
        # source file's stamp (numba drops an index of another).
        return bool(kernel.overloads) or bool(kernel._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - a private API: any change means "can't tell"
        return None


def warm_up(weak: bool | None = None, sampler: bool = True) -> None:
    """Compile (or load from numba's on-disk cache) the kernels of the first question: the
    posterior sampler (unless `sampler` is False) and `best_pair`'s float32 JIT kernel
    (strict, weak or, with None, both).

    A fresh install otherwise pays the compilation inside its first question. Call it early
    and off the main thread, e.g. while the pool loads:
    `threading.Thread(target=acquisition.warm_up, args=(weak,), daemon=True).start()`;
    numba's compiler lock makes a concurrent first `best_pair` wait for it, not compile twice.
    """
    from easyq_tui import _aot, _kernels, posterior

    for kind in ([False, True] if weak is None else [weak]):
        name = "weak_rows" if kind else "strict_rows"
        getattr(_kernels, name).compile(_aot.SIGNATURES[name])  # the JIT's, not `_aot`'s
        _JIT_READY.add(kind)
    if sampler:
        posterior.warm_up()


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


# ---- planner methods: questions between the best trajectories of two posterior samples -------
#
# Disagreement, max regret and Thompson sampling (as in APReL) do not score a pair's answer
# distribution. They pick two posterior samples (a, b) and ask the pair of pool trajectories
# (o_a, o_b) that each one's reward ranks first, o_m = argmax_xi w_m . Phi(xi) (each sample's
# "planner" is an exhaustive search of the pool). They ignore delta and beta: the answer model
# only enters through the posterior. easyq's samples are MCMC draws, all of weight 1/M (the
# densities APReL multiplies in are unnormalised and unknown here), and weight vectors are
# compared as directions w / |w| (the reward's scale does not change a planner's choice).

DISAGREEMENT_LAMBDA = 0.01
"""lambda of Katz et al.'s disagreement p_a p_b + lambda |w_a - w_b| (APReL's default)."""
PLANNER_METHODS = ("disagreement", "max-regret", "thompson")


def _unit(w: np.ndarray) -> np.ndarray:
    unit: np.ndarray = w / np.maximum(np.linalg.norm(w, axis=1, keepdims=True), 1e-12)
    return unit


def _sample_weights(weights: np.ndarray | None, m: int) -> np.ndarray:
    return np.full(m, 1.0 / m) if weights is None else np.asarray(weights, dtype=float)


def sample_optima(features: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """Each sample's best pool trajectory o_m = argmax_xi w_m . Phi(xi) (ties: lowest index).

    Args:
        features: (N, d) pool features.
        samples: (M, d) posterior samples.

    Returns:
        (M,) pool indices.
    """
    best: np.ndarray = np.argmax(np.asarray(features, dtype=float) @ _w(samples).T, axis=0)
    return best


def disagreement(samples: np.ndarray, a: np.ndarray, b: np.ndarray, *,
                 weights: np.ndarray | None = None,
                 lam: float = DISAGREEMENT_LAMBDA) -> np.ndarray:
    """Disagreement of sample pairs (Katz et al. 2019, "Learning an urban air mobility encounter
    model from expert preferences", DASC; arXiv:1907.05575): p_a p_b + lam |u_a - u_b|.

    u = w / |w|; p the samples' posterior weights (default 1/M each, MCMC draws), so by default
    the pair of directions farthest apart wins. The question asked is (o_a, o_b).

    Args:
        samples: (M, d) posterior samples.
        a, b: (P,) sample indices of the pairs.
        weights: (M,) posterior weight of each sample, or None for 1/M.
        lam: the trade-off lambda.

    Returns:
        (P,) values >= 0.
    """
    u = _unit(_w(samples))
    p = _sample_weights(weights, len(u))
    value: np.ndarray = p[a] * p[b] + lam * np.linalg.norm(u[a] - u[b], axis=1)
    return value


def max_regret(samples: np.ndarray, a: np.ndarray, b: np.ndarray, psi: np.ndarray, *,
               weights: np.ndarray | None = None) -> np.ndarray:
    """Regret of sample pairs (Wilde, Kulic and Smith 2020, "Active preference learning using
    maximum regret", IROS; arXiv:2005.04067): p_a p_b [(u_a - u_b) . psi].

    psi = Phi(i) - Phi(j) for the question (i, j) planned for (a, b), normally (o_a, o_b); then
    u_a . psi = R_a(o_a) - R_a(o_b) >= 0 is what following b's best trajectory costs under a's
    reward, and u_b . (-psi) the converse: the sum is the pair's symmetric regret. Wilde et al.
    use the ratio 1 - R_a(o_b) / R_a(o_a), which needs positive rewards; pool rewards here have
    either sign, so the difference of unit-direction rewards is used (scale-free all the same).

    Args:
        samples: (M, d) posterior samples.
        a, b: (P,) sample indices of the pairs.
        psi: (P, d) Phi(i) - Phi(j) of each pair's question, i planned for a, j for b.
        weights: (M,) posterior weight of each sample, or None for 1/M.

    Returns:
        (P,) values (>= 0 for the planners' own optima).
    """
    u = _unit(_w(samples))
    p = _sample_weights(weights, len(u))
    value: np.ndarray = p[a] * p[b] * np.einsum("pd,pd->p", u[a] - u[b], np.asarray(psi, dtype=float))
    return value


def thompson(a: np.ndarray, *, rng: np.random.Generator) -> np.ndarray:
    """Thompson sampling of a question (Tucker et al. 2020, "Preference-based learning for
    exoskeleton gait optimization", ICRA; arXiv:1909.12316): iid uniform scores of the sample
    pairs, so the argmax is a uniformly random pair of posterior draws (a, b), and the question
    (o_a, o_b) asks each draw's best trajectory. Over the candidate pairs (those whose optima make
    a new question, see `planner_candidates`) pool pair {i, j} is asked with probability
    proportional to m_i m_j, m_k the samples whose best trajectory is k.

    Args:
        a: (P,) sample pairs (only the count is used).
        rng: the generator.

    Returns:
        (P,) values in [0, 1).
    """
    return rng.random(len(a))


def _is_excluded(lo: np.ndarray, hi: np.ndarray, ptr: np.ndarray, idx: np.ndarray,
                 n: int) -> np.ndarray:
    banned = np.repeat(np.arange(n), np.diff(ptr)) * n + idx
    return np.isin(lo * n + hi, banned)


def planner_candidates(features: np.ndarray, samples: np.ndarray,
                       exclude: Collection[tuple[int, int]] = ()
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The sample pairs a planner method chooses among, and the question each would ask.

    The candidates are the sample pairs a < b whose optima (o_a, o_b) differ and are not yet
    asked (either order). When there is none (the samples agree on one best trajectory, or every
    such pair is asked), every sample pair a < b is a candidate and asks the best new question
    for its two planners: argmax over unasked (i, j), i != j, of R_a(i) + R_b(j), R_m = w_m . Phi
    (ties: a's rank first, then b's; see `_kernels_more.constrained_pairs`).

    Args:
        features: (N, d) pool features.
        samples: (M, d) posterior samples, M >= 2.
        exclude: pairs already asked (either order).

    Returns:
        (a, b, i, j), each (P,) int64 in row-major order of (a, b); question (i, j) has i
        planned for a and j for b (not sorted).

    Raises:
        EasyqError: M < 2, or every pair of the pool is excluded.
    """
    w = _w(samples)
    f = _check_pool(features, w)
    n, m = len(f), len(w)
    if m < 2:
        raise EasyqError("a planner method needs at least 2 posterior samples")
    ptr, idx = _excluded(exclude, n)
    if len(idx) >= n * (n - 1) // 2:
        raise EasyqError("every pair of the pool has been asked")
    rewards = f @ w.T
    o = np.argmax(rewards, axis=0)
    a, b = np.triu_indices(m, 1)
    i, j = o[a], o[b]
    ok = (i != j) & ~_is_excluded(np.minimum(i, j), np.maximum(i, j), ptr, idx, n)
    if ok.any():
        return a[ok], b[ok], i[ok], j[ok]
    from easyq_tui import _kernels_more

    k = min(n, len(idx) + 2)  # i in a's top k and j in b's top k suffice (k - 1 > asked pairs)
    top = np.argsort(-rewards, axis=0, kind="stable")[:k].T.astype(np.int64)
    qi, qj = _kernels_more.constrained_pairs(top, np.ascontiguousarray(rewards), ptr, idx,
                                             a.astype(np.int64), b.astype(np.int64))
    return a, b, qi, qj


def planner_scores(method: str, features: np.ndarray, samples: np.ndarray, a: np.ndarray,
                   b: np.ndarray, i: np.ndarray, j: np.ndarray,
                   rng: np.random.Generator | None = None) -> np.ndarray:
    """A planner method's objective of candidate sample pairs (see `planner_candidates`).

    Returns:
        (P,) values: `disagreement`, `max_regret` or `thompson`'s.
    """
    if method == "disagreement":
        return disagreement(samples, a, b)
    if method == "max-regret":
        f = np.asarray(features, dtype=float)
        return max_regret(samples, a, b, f[i] - f[j])
    if method == "thompson":
        if rng is None:
            raise EasyqError("method 'thompson' needs a random generator (rng)")
        return thompson(a, rng=rng)
    raise EasyqError(f"{method!r} is not a planner method ({', '.join(PLANNER_METHODS)})")


def best_planner_pair(features: np.ndarray, samples: np.ndarray, method: str,
                      exclude: Collection[tuple[int, int]] = (), *,
                      delta: float | np.ndarray = 0.0, beta: float | np.ndarray = 1.0,
                      cost: CostFn | None = None,
                      rng: np.random.Generator | None = None) -> tuple[int, int, float]:
    """`best_pair` of a planner method: the best candidate sample pair's question.

    Returns:
        (i, j, value), i < j; value is the method's objective minus cost (for "thompson", as
        for "random", the information gain of the question minus its cost). Ties go to the
        first sample pair in row-major order.
    """
    a, b, qi, qj = planner_candidates(features, samples, exclude)
    f = np.asarray(features, dtype=float)
    v = planner_scores(method, f, samples, a, b, qi, qj, rng)
    if method == "thompson":
        k = int(np.argmax(v))
        i, j = sorted((int(qi[k]), int(qj[k])))
        psi = (f[i] - f[j])[None, :]
        value = float(information_gain(psi, samples, delta, beta)[0])
        return i, j, value - (0.0 if cost is None else float(np.asarray(cost(psi))[0]))
    if cost is not None:
        v = v - np.asarray(cost(f[qi] - f[qj]), dtype=float)
    k = int(np.argmax(v))
    i, j = sorted((int(qi[k]), int(qj[k])))
    return i, j, float(v[k])


# ---- top_pairs: the candidates of a batch ---------------------------------------------------

# Below this many unasked pairs `top_pairs` scores every pair with the numpy objective.
TOP_BRUTE_PAIRS = 20_000


def top_pairs(features: np.ndarray, samples: np.ndarray, delta: float | np.ndarray = 0.0,
              method: str = "information", exclude: Collection[tuple[int, int]] = (),
              count: int = 100, *, rng: np.random.Generator | None = None,
              beta: float | np.ndarray = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The `count` best distinct unasked pairs of a pool under a method's objective.

    information / volume: every pair is scored by `best_pair`'s compiled kernel; t, the count-th
    largest of the rows' best values, bounds the top count from below (those rows hold at least
    count pairs >= t), so only pairs >= t - 2 tol are listed and rescored in float64 (ranked by
    the kernel's value when more than TOP_BRUTE_PAIRS). Planner methods: the candidate sample
    pairs' questions, each pool pair at its best sample pair's value. random: count uniformly
    random unasked pairs. random and thompson rank by their uniform scores (`random_score`,
    `thompson`), so their top pairs are a uniformly random draw.

    Args:
        features, samples, delta, method, exclude, rng, beta: as `best_pair`.
        count: how many pairs (fewer when fewer exist).

    Returns:
        (i, j, value), each (C,), best first, i < j; value: the objective (without cost).
    """
    numerics.check_inputs(features, samples, delta, beta)
    w = _w(samples)
    f = _check_pool(features, w)
    n = len(f)
    ptr, idx = _excluded(exclude, n)
    free = n * (n - 1) // 2 - len(idx)
    if free <= 0:
        raise EasyqError("every pair of the pool has been asked")
    count = max(1, min(int(count), free))
    if method in PLANNER_METHODS:
        a, b, qi, qj = planner_candidates(f, w, exclude)
        v = planner_scores(method, f, w, a, b, qi, qj, rng)
        lo, hi = np.minimum(qi, qj), np.maximum(qi, qj)
        order = np.argsort(-v, kind="stable")
        _, first = np.unique((lo * n + hi)[order], return_index=True)
        keep = order[np.sort(first)][:count]
        return lo[keep], hi[keep], v[keep]
    objective(method)
    if method == "random":
        if rng is None:
            raise EasyqError("method 'random' needs a random generator (rng)")
        codes: list[int] = []
        banned = set((np.repeat(np.arange(n), np.diff(ptr)) * n + idx).tolist())
        while len(codes) < count:  # rejection while free pairs are many; enumeration below
            if len(banned) > n * (n - 1) // 4:
                allc = [c for c in _all_codes(n) if c not in banned]
                codes += [allc[k] for k in rng.permutation(len(allc))[:count - len(codes)]]
                break
            i, j = sorted(int(x) for x in rng.choice(n, size=2, replace=False))
            if i * n + j not in banned:
                banned.add(i * n + j)
                codes.append(i * n + j)
        c = np.asarray(codes, dtype=np.int64)
        return c // n, c % n, np.sort(random_score(c, w, rng=rng))[::-1]
    if free <= TOP_BRUTE_PAIRS:
        ii, jj = _pairs_of_rows(0, n - 1, n)
        keep = ~_is_excluded(ii, jj, ptr, idx, n)
        ci, cj = ii[keep], jj[keep]
        v = _scores(method, f[ci] - f[cj], w, delta, beta, None)
    else:
        ci, cj, v = _kernel_candidates(f, w, delta, beta, method, ptr, idx, count)
    order = np.argsort(-v, kind="stable")[:count]
    return ci[order], cj[order], v[order]


def _all_codes(n: int) -> list[int]:
    ii, jj = _pairs_of_rows(0, n - 1, n)
    codes: list[int] = (ii * n + jj).tolist()
    return codes


def _kernel_candidates(f: np.ndarray, w: np.ndarray, delta: float | np.ndarray,
                       beta: float | np.ndarray, method: str, ptr: np.ndarray, idx: np.ndarray,
                       count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pair within float32 tolerance of the top `count` (see `top_pairs`), with values."""
    from easyq_tui import _kernels

    n, m = len(f), len(w)
    weak = not _is_strict(delta)
    dl = np.broadcast_to(np.asarray(delta, dtype=float), (m,)).astype(float)
    r, half = _shifted_rewards(f, w, beta)
    reach = half + (float(dl.max()) if weak else 0.0)
    if reach > FLOAT32_RANGE:  # wide rewards: all pairs in float64 numpy, in blocks
        ii, jj = _pairs_of_rows(0, n - 1, n)
        keep = ~_is_excluded(ii, jj, ptr, idx, n)
        return ii[keep], jj[keep], _scores(method, f[ii[keep]] - f[jj[keep]], w, delta, beta,
                                           None)
    ft = np.float32
    ar, cst, c = kernel_inputs(r, dl if weak else None, ft)
    vals = np.full(n, -np.inf)
    js = np.full(n, -1, dtype=np.int64)
    volume = method == "volume"
    no_cost = np.zeros(0)

    def kernel(rows: np.ndarray, thresh: float, cand: tuple[np.ndarray, ...]) -> int:
        if weak:
            return int(_kernels.weak_rows(ar, cst, c, volume, 0, 0.0, f, no_cost, ptr, idx, rows,
                                          thresh, vals, js, *cand))
        return int(_kernels.strict_rows(ar, c, 120, volume, 0, 0.0, f, no_cost, ptr, idx, rows,
                                        thresh, vals, js, *cand))

    none = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    _run_blocks(lambda rows: kernel(rows, np.inf, none), _blocks(n), None)
    finite = np.sort(vals[np.isfinite(vals)])[::-1]
    if count > len(finite):  # fewer rows than pairs wanted: list every pair
        thresh = -1e300  # above -inf, the excluded pairs' value
    else:
        thresh = float(finite[count - 1]) - 2 * rank_tolerance(ft, method, weak)
    rows = np.flatnonzero(vals >= thresh)

    def collect(block: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cap = 1024
        while True:
            cand = (np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap))
            found = kernel(block, thresh, cand)
            if found <= cap:
                return cand[0][:found], cand[1][:found], cand[2][:found]
            cap = found

    parts = _run_blocks(collect, _blocks(n, rows), None)
    ci, cj, cv = (np.concatenate([p[k] for p in parts]) for k in range(3))
    if len(ci) <= TOP_BRUTE_PAIRS:
        cv = _scores(method, f[ci] - f[cj], w, delta, beta, None)
    return ci, cj, cv

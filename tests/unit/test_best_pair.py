"""best_pair: the compiled kernel against the numpy reference and brute force."""

from __future__ import annotations

import itertools
import os

import numpy as np
import pytest

from easyq_tui.acquisition import (
    FLOAT32_RANGE,
    best_pair,
    best_pair_reference,
    information_gain,
    volume_removal,
)
from easyq_tui.errors import EasyqError
from easyq_tui.posterior import uniform_ball
from easyq_tui.stopping import Cost


def brute_force(f, w, delta=0.0, method="information", exclude=(), cost=None, beta=1.0):  # noqa: ANN001, ANN201
    score = information_gain if method == "information" else volume_removal
    banned = {tuple(sorted(p)) for p in exclude}
    best = (-1, -1, -np.inf)
    for i, j in itertools.combinations(range(len(f)), 2):
        if (i, j) in banned:
            continue
        psi = (f[i] - f[j])[None, :]
        v = score(psi, w, delta, beta)[0] - (0.0 if cost is None else cost(psi)[0])
        if v > best[2]:
            best = (i, j, v)
    return best


@pytest.fixture
def pool() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(11)
    return rng.normal(size=(25, 4)), uniform_ball(100, 4, rng)


CASES = [
    ("information", 0.0, 1.0),
    ("information", 1.0, 1.0),
    ("information", "per-sample", "per-sample"),
    ("volume", 0.0, 1.0),
    ("volume", 1.0, 1.0),
    ("volume", "per-sample", 1.0),
]


def _params(delta, beta, m):  # noqa: ANN001, ANN202
    rng = np.random.default_rng(12)
    d = rng.uniform(0.0, 2.5, m) if delta == "per-sample" else delta
    b = rng.uniform(0.3, 3.0, m) if beta == "per-sample" else beta
    return d, b


@pytest.mark.parametrize("rescore", ["numpy", "float64 rows"])
@pytest.mark.parametrize(("method", "delta", "beta"), CASES)
def test_agrees_with_brute_force(pool, method, delta, beta, rescore, monkeypatch) -> None:  # noqa: ANN001
    """Both ways of settling the float32 near-ties: the numpy objective on the listed
    candidates, and (many near-ties) the float64 kernel on their rows."""
    from easyq_tui import acquisition

    if rescore != "numpy":
        monkeypatch.setattr(acquisition, "RESCORE_PAIRS", 0)
    f, w = pool
    d, b = _params(delta, beta, len(w))
    i, j, v = best_pair(f, w, d, method=method, beta=b)
    bi, bj, bv = brute_force(f, w, d, method, beta=b)
    assert (i, j) == (bi, bj)
    assert v == pytest.approx(bv, abs=1e-9)


@pytest.mark.parametrize(("method", "delta", "beta"), CASES)
def test_kernel_agrees_with_numpy_reference(method, delta, beta) -> None:  # noqa: ANN001
    rng = np.random.default_rng(13)
    f = rng.normal(size=(120, 3)) * 1.5
    w = uniform_ball(60, 3, rng)
    d, b = _params(delta, beta, len(w))
    exclude = [(3, 7), (50, 2)]
    fast = best_pair(f, w, d, method=method, exclude=exclude, beta=b)
    ref = best_pair_reference(f, w, d, method=method, exclude=exclude, beta=b)
    assert fast[:2] == ref[:2]
    assert fast[2] == pytest.approx(ref[2], abs=1e-9)


@pytest.mark.parametrize("scale", [8.0, 40.0, 200.0])
def test_wide_reward_ranges(scale) -> None:  # noqa: ANN001
    """Large rewards: the chunked products (scale 8, 40) and the log-space fallback (200)."""
    rng = np.random.default_rng(14)
    f = rng.normal(size=(40, 3)) * scale
    w = uniform_ball(100, 3, rng)
    for delta in (0.0, 1.0):
        fast = best_pair(f, w, delta)
        ref = best_pair_reference(f, w, delta)
        assert fast[:2] == ref[:2]
        assert fast[2] == pytest.approx(ref[2], abs=1e-8)
        assert np.isfinite(fast[2])


def test_exclude_either_order(pool) -> None:  # noqa: ANN001
    f, w = pool
    i, j, _ = best_pair(f, w)
    i2, j2, v2 = best_pair(f, w, exclude=[(j, i)])
    assert (i2, j2) != (i, j)
    assert (i2, j2, pytest.approx(v2, abs=1e-9)) == brute_force(f, w, exclude=[(i, j)])
    every_other = [p for p in itertools.combinations(range(len(f)), 2) if p != (4, 9)]
    assert best_pair(f, w, 1.0, exclude=every_other)[:2] == (4, 9)
    with pytest.raises(EasyqError):
        best_pair(f, w, exclude=every_other + [(9, 4)])


@pytest.mark.parametrize("cost", [Cost(0.3), Cost(0.1, "interpretability"),
                                  lambda psi: 0.05 * np.abs(psi).sum(axis=1)])
def test_cost_is_subtracted(pool, cost) -> None:  # noqa: ANN001
    f, w = pool
    for delta in (0.0, 1.0):
        i, j, v = best_pair(f, w, delta, cost=cost)
        bi, bj, bv = brute_force(f, w, delta, cost=cost)
        assert (i, j) == (bi, bj)
        assert v == pytest.approx(bv, abs=1e-9)


def test_value_is_the_slow_information_gain(pool) -> None:  # noqa: ANN001
    f, w = pool
    i, j, v = best_pair(f, w, 1.0)
    assert v == pytest.approx(information_gain((f[i] - f[j])[None, :], w, 1.0)[0], abs=1e-9)


def test_random_method(pool) -> None:  # noqa: ANN001
    f, w = pool
    f = f[:5]
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(200):
        i, j, v = best_pair(f, w, method="random", exclude=[(0, 1)], rng=rng)
        assert i < j and (i, j) != (0, 1)
        assert v == pytest.approx(information_gain((f[i] - f[j])[None, :], w)[0])
        seen.add((i, j))
    assert len(seen) == 9
    a = best_pair(f, w, method="random", rng=np.random.default_rng(5))
    assert a == best_pair(f, w, method="random", rng=np.random.default_rng(5))
    with pytest.raises(EasyqError):
        best_pair(f, w, method="random")


def test_bad_input() -> None:
    w = uniform_ball(10, 2, np.random.default_rng(0))
    with pytest.raises(EasyqError, match="information, volume, random"):
        best_pair(np.zeros((3, 2)), w, method="greedy")
    with pytest.raises(EasyqError):
        best_pair(np.zeros((1, 2)), w)
    with pytest.raises(EasyqError):
        best_pair(np.zeros((3, 3)), w)


def _kernel_values(f, w, delta, beta, ftype, volume=False):  # noqa: ANN001, ANN202
    """Every pair's kernel value (condensed order), straight from the row functions."""
    from easyq_tui import _kernels
    from easyq_tui.acquisition import _shifted_rewards, kernel_inputs

    m, n = len(w), len(f)
    r, _ = _shifted_rewards(f, w, beta)
    dl = np.broadcast_to(np.asarray(delta, float), (m,)).astype(float)
    weak = np.any(dl > 0)
    ar, cst, c = kernel_inputs(r, dl if weak else None, ftype)
    acc, vals, out = np.empty((3, n), ftype), np.empty(n), []
    for i in range(n - 1):
        if weak:
            _kernels._weak_row(ar, cst, i, c, volume, acc, vals)
        else:
            _kernels._strict_row(ar, i, c, 120 if ftype is np.float32 else 1000, volume, acc, vals)
        out.append(vals[:n - 1 - i].copy())
    return np.concatenate(out)


@pytest.mark.parametrize(("delta", "scale", "m"), [
    (0.0, 1.0, 100), (1.0, 1.0, 100), ("per-sample", 1.0, 37), (0.0, 12.0, 250), (2.0, 12.0, 3),
    ("per-sample", 0.1, 1),
])
def test_float32_values_within_rank_tolerance(delta, scale, m) -> None:  # noqa: ANN001
    """float32 only ranks: every pair's value is within rank_tolerance of float64 (the window
    `best_pair` rescores), and the float64 kernel matches the numpy objective to 1e-10."""
    from easyq_tui.acquisition import rank_tolerance

    rng = np.random.default_rng(15)
    n = 90
    f = rng.normal(size=(n, 4)) * scale
    w = uniform_ball(m, 4, rng)
    d, b = _params(delta, "per-sample" if scale <= 1 else 1.0, m)
    weak = np.any(np.asarray(d) > 0)
    r = (f @ w.T) * b
    assert (r.max(0) - r.min(0)).max() / 2 + np.max(d) <= FLOAT32_RANGE  # the float32 path
    ii, jj = np.triu_indices(n, 1)
    for method, volume in (("information", False), ("volume", True)):
        exact = (volume_removal if volume else information_gain)(f[ii] - f[jj], w, d, b)
        v32 = _kernel_values(f, w, d, b, np.float32, volume)
        v64 = _kernel_values(f, w, d, b, np.float64, volume)
        assert np.abs(v32 - exact).max() < rank_tolerance(np.float32, method, weak) / 5
        np.testing.assert_allclose(v64, exact, atol=1e-10)


def _near_ties(weak: bool, seed: int):  # noqa: ANN202
    """A pool whose best pairs are hundreds of near-copies of one pair, their values spread over
    ~3e-7 bits: float32 cannot order them (its error is up to ~3e-6), float64 can."""
    rng = np.random.default_rng(seed)
    f = rng.normal(size=(60, 4))
    w = uniform_ball(100, 4, rng)
    delta = 1.0 if weak else 0.0
    i, j, _ = best_pair_reference(f, w, delta)
    copies = [f[i] + rng.normal(size=(25, 4)) * 1e-6, f[j] + rng.normal(size=(25, 4)) * 1e-6]
    return np.concatenate([f, *copies]), w, delta


@pytest.mark.parametrize("weak", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_near_ties_pick_the_float64_best(weak, seed) -> None:  # noqa: ANN001
    f, w, delta = _near_ties(weak, seed)
    ii, jj = np.triu_indices(len(f), 1)
    exact = information_gain(f[ii] - f[jj], w, delta)
    top = np.sort(exact)[::-1]
    assert top[0] - top[100] < 1e-6  # a hundred pairs within float32's error of the best
    i, j, v = best_pair(f, w, delta)
    k = int(np.argmax(exact))
    assert (i, j) == (ii[k], jj[k])
    assert v == pytest.approx(exact[k], abs=1e-12)


def test_progress_callback() -> None:
    """progress(done, total) in pairs, from the calling thread, rising to (total, total)."""
    import threading

    rng = np.random.default_rng(16)
    f = rng.normal(size=(700, 4))
    w = uniform_ball(50, 4, rng)
    total = 700 * 699 // 2
    calls: list = []

    def record(done: int, total: int) -> None:
        calls.append((done, total, threading.get_ident()))

    for delta in (0.0, 1.0):
        calls.clear()
        result = best_pair(f, w, delta, progress=record)
        assert result == best_pair(f, w, delta)
        assert len(calls) > 2
        assert calls[-1][:2] == (total, total)
        assert all(t == total and c == threading.get_ident() for _, t, c in calls)
        done = [d for d, _, _ in calls]
        assert done == sorted(done) and 0 < done[0] < total

    class Stop(Exception):
        pass

    def stop(done: int, total: int) -> None:
        raise Stop

    with pytest.raises(Stop):
        best_pair(f, w, progress=stop)
    calls.clear()
    assert best_pair(f, w, method="random", rng=np.random.default_rng(0), progress=record)
    assert calls[-1][:2] == (total, total)


def test_one_thread_gives_the_same_pair() -> None:
    import numba

    rng = np.random.default_rng(17)
    f = rng.normal(size=(600, 4))
    w = uniform_ball(100, 4, rng)
    d = rng.uniform(0.0, 2.0, 100)
    exclude = [(0, 5), (7, 3)]
    many = [best_pair(f, w, delta, exclude=exclude) for delta in (0.0, d)]
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = [best_pair(f, w, delta, exclude=exclude) for delta in (0.0, d)]
    finally:
        numba.set_num_threads(before)
    assert one == many


@pytest.mark.parametrize("m", [1, 3, 37, 250])
def test_sample_counts(m) -> None:  # noqa: ANN001
    """M not a multiple of 4 (the unrolled loop's remainder) and M > 120 (several products)."""
    rng = np.random.default_rng(18)
    f = rng.normal(size=(30, 3))
    w = uniform_ball(m, 3, rng)
    for delta in (0.0, 1.0):
        i, j, v = best_pair(f, w, delta)
        bi, bj, bv = brute_force(f, w, delta)
        assert (i, j) == (bi, bj)
        assert v == pytest.approx(bv, abs=1e-9)


def test_warm_up() -> None:
    from easyq_tui.acquisition import warm_up

    warm_up()
    warm_up(weak=True)


@pytest.mark.parametrize("delta", [0.0, 1.0])
def test_pools_wider_than_a_tile(delta) -> None:  # noqa: ANN001
    """N > TILE: the first rows are swept in several tiles of pairs."""
    from easyq_tui._kernels import TILE

    rng = np.random.default_rng(19)
    n = TILE + 150
    f = rng.normal(size=(n, 2))
    w = uniform_ball(6, 2, rng)
    fast = best_pair(f, w, delta, exclude=[(0, TILE + 3)])
    ref = best_pair_reference(f, w, delta, exclude=[(0, TILE + 3)])
    assert fast[:2] == ref[:2]
    assert fast[2] == pytest.approx(ref[2], abs=1e-9)
    row0 = _kernel_values(f[:TILE + 40], w, delta, 1.0, np.float32)[:TILE + 39]
    exact = information_gain(f[0] - f[1:TILE + 40], w, delta)
    assert np.abs(row0 - exact).max() < 1e-4


@pytest.mark.parametrize(("scale", "m"), [(1.0, 100), (12.0, 250), (1.0, 3), (0.1, 1)])
def test_strict_volume_kernel_knows_pbar_within_its_bound(scale, m) -> None:  # noqa: ANN001
    """The strict volume kernel's value 1/2 - 2 dev^2 gives |P̄ - 1/2| within
    `_kernel_numbers.volume_p_error` of float64 (the bound `best_pair`'s tie threshold uses)."""
    from easyq_tui import _kernel_numbers
    from easyq_tui.acquisition import ar_samples

    rng = np.random.default_rng(17)
    n = 90
    f = rng.normal(size=(n, 4)) * scale
    w = uniform_ball(m, 4, rng)
    ii, jj = np.triu_indices(n, 1)
    pbar = (1 / (1 + np.exp(-(f[ii] - f[jj]) @ w.T))).mean(axis=1)
    dev32 = np.sqrt(np.maximum(0.5 - _kernel_values(f, w, 0.0, 1.0, np.float32, True), 0) / 2)
    err = np.abs(dev32 - np.abs(pbar - 0.5))
    assert err.max() <= _kernel_numbers.volume_p_error(ar_samples(m))
    assert err.max() > 0  # float32 does err: the bound is not vacuous here


def _volume_near_ties(seed: int):  # noqa: ANN202
    """A pool where strict volume removal's best pairs are near-copies of the pair whose P̄ is
    nearest 1/2, their |P̄ - 1/2| spread over ~1e-7 (below float32's error), plus exact ties:
    trajectories repeated (psi = 0, P̄ = 1/2 exactly, as at Theorem 1's trivial question)."""
    rng = np.random.default_rng(seed)
    f = rng.normal(size=(50, 4))
    w = uniform_ball(100, 4, rng) * 3
    ii, jj = np.triu_indices(len(f), 1)
    dev = np.abs((1 / (1 + np.exp(-(f[ii] - f[jj]) @ w.T))).mean(axis=1) - 0.5)
    k = int(np.argmin(dev))
    copies = [f[ii[k]] + rng.normal(size=(20, 4)) * 1e-6, f[jj[k]] + rng.normal(size=(20, 4)) * 1e-6]
    return np.concatenate([f, *copies]), w


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("repeated", [False, True])
def test_strict_volume_near_ties_pick_the_brute_force_pair(seed, repeated) -> None:  # noqa: ANN001
    f, w = _volume_near_ties(seed)
    if repeated:
        f = np.concatenate([f, f[[3, 7, 3]]])  # pairs (3, 7 copies) at exactly 1/2
    ii, jj = np.triu_indices(len(f), 1)
    exact = volume_removal(f[ii] - f[jj], w, 0.0)
    top = np.sort(exact)[::-1]
    assert top[0] - top[50] < 1e-9  # fifty pairs far inside float32's reach of the best
    i, j, v = best_pair(f, w, 0.0, method="volume")
    bi, bj, bv = brute_force(f, w, 0.0, "volume")
    assert (i, j) == (bi, bj)
    assert v == pytest.approx(bv, abs=1e-12)


def test_search_compiled_says_whether_a_first_search_compiles(tmp_path) -> None:
    import subprocess
    import sys

    from easyq_tui import acquisition

    # A fresh wheel install: numba's cache is empty, nothing compiled in the process, and no
    # kernels compiled ahead of time (an editable install has them: then the search is ready).
    script = "from easyq_tui import acquisition as a; print(a.search_compiled(False))"
    for aot, said in (("1", "False"), ("", "True")):
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty"), "EASYQ_NO_AOT": aot}
        out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                             text=True, timeout=120)
        assert out.stdout.split() == [said], out.stderr[-2000:]
    acquisition.best_pair(np.eye(3), np.ones((4, 3)) / 2, 0.0)
    assert acquisition.search_compiled(False) is True

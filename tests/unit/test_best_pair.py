"""best_pair: the compiled kernel against the numpy reference and brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from easyq_tui.acquisition import (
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


@pytest.mark.parametrize(("method", "delta", "beta"), CASES)
def test_agrees_with_brute_force(pool, method, delta, beta) -> None:  # noqa: ANN001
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


@pytest.mark.parametrize("weak", [False, True])
def test_float32_kernel_ranks_like_float64(weak) -> None:  # noqa: ANN001
    """The kernel ranks in float32; every row's best value matches float64 within 1e-5."""
    from easyq_tui import _kernels

    rng = np.random.default_rng(15)
    n, m = 150, 100
    f = rng.normal(size=(n, 4))
    w = uniform_ball(m, 4, rng)
    r = f @ w.T
    r -= (r.max(0) + r.min(0)) / 2
    dl = rng.uniform(0.0, 2.0, m) if weak else np.zeros(m)
    e1 = np.expm1(2 * dl)
    le = np.log(np.where(dl > 0, e1, 1.0))
    out = {}
    for ftype in (np.float32, np.float64):
        arrs = [np.ascontiguousarray(x, dtype=ftype) for x in (np.exp(r), r, np.exp(dl), dl, e1, le)]
        vals, js = np.empty(n), np.empty(n, dtype=np.int64)
        _kernels.best_pairs(arrs[0], arrs[1], weak, *arrs[2:], _kernels.weak_constants(ftype), m,
                            0, 0, 0.0, f, np.zeros(0), np.zeros(n + 1, dtype=np.int64),
                            np.zeros(0, dtype=np.int64), vals, js)
        out[ftype] = vals[:-1]
    np.testing.assert_allclose(out[np.float32], out[np.float64], atol=1e-5)
    ii, jj = np.triu_indices(n, 1)
    exact = information_gain(f[ii] - f[jj], w, dl if weak else 0.0)
    assert out[np.float64].max() == pytest.approx(exact.max(), abs=1e-10)

"""Objectives: bounds, Theorem 1, the paper's Example 1, agreement with a direct Eq. 4."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.acquisition import (
    OBJECTIVES,
    information_gain,
    information_gain_strict,
    objective,
    volume_removal,
    volume_removal_strict,
)
from easyq_tui.errors import EasyqError
from easyq_tui.posterior import uniform_ball


def slow_probs(psi: np.ndarray, w: np.ndarray, delta: float, beta: float) -> list[float]:
    """P(q | Q, w) straight from the paper's formulas (Eq. 5 and 7), for one query and sample."""
    x = beta * float(np.dot(w, psi))
    if delta == 0:
        pa = 1 / (1 + np.exp(-x))
        return [pa, 1 - pa]
    pa = 1 / (1 + np.exp(delta - x))
    pb = 1 / (1 + np.exp(delta + x))
    return [pa, pb, (np.exp(2 * delta) - 1) * pa * pb]


def slow_eq4(psi: np.ndarray, w: np.ndarray, delta: np.ndarray, beta: np.ndarray) -> float:
    """Eq. 4 term by term: (1/M) sum_q sum_w P log2(M P / sum_w' P)."""
    m = len(w)
    probs = [slow_probs(psi, w[k], delta[k], beta[k]) for k in range(m)]
    total = 0.0
    for q in range(len(probs[0])):
        denom = sum(p[q] for p in probs)
        for k in range(m):
            if probs[k][q] > 0:
                total += probs[k][q] * np.log2(m * probs[k][q] / denom)
    return total / m


def slow_eq1(psi: np.ndarray, w: np.ndarray, delta: float) -> float:
    """Eq. 1: E_q E_w [1 - P(q | Q, w)], with q distributed as the mean prediction."""
    probs = np.array([slow_probs(psi, wk, delta, 1.0) for wk in w])
    pbar = probs.mean(axis=0)
    return float(sum(pbar[q] * (1 - probs[:, q]).mean() for q in range(probs.shape[1])))


@pytest.fixture
def setup() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    return rng.normal(size=(12, 3)) * 2, uniform_ball(40, 3, rng)


@pytest.mark.parametrize("delta", [0.0, 1.0, "per-sample"])
def test_information_gain_agrees_with_slow_eq4(setup, delta) -> None:  # noqa: ANN001
    psi, w = setup
    rng = np.random.default_rng(1)
    d = rng.uniform(0.2, 2.0, len(w)) if delta == "per-sample" else np.full(len(w), delta)
    beta = rng.uniform(0.5, 2.0, len(w))
    fast = information_gain(psi, w, d if delta == "per-sample" else delta, beta)
    slow = [slow_eq4(p, w, d, beta) for p in psi]
    np.testing.assert_allclose(fast, slow, atol=1e-10)


@pytest.mark.parametrize("delta", [0.0, 1.0])
def test_volume_removal_agrees_with_eq1(setup, delta) -> None:  # noqa: ANN001
    psi, w = setup
    np.testing.assert_allclose(volume_removal(psi, w, delta),
                               [slow_eq1(p, w, delta) for p in psi], atol=1e-12)


def test_bounds(setup) -> None:  # noqa: ANN001
    psi, w = setup
    rng = np.random.default_rng(2)
    psi = np.concatenate([psi, psi * 50, np.zeros((1, 3))])
    for delta, k in [(0.0, 2), (1.0, 3), (rng.uniform(0, 3, len(w)), 3)]:
        ig = information_gain(psi, w, delta)
        vr = volume_removal(psi, w, delta)
        assert (ig >= 0).all() and (ig <= np.log2(k) + 1e-12).all()
        assert (vr >= 0).all() and (vr <= 1 - 1 / k + 1e-12).all()
    for k in (2, 3, 4):
        feats = rng.normal(size=(30, k, 3)) * 3
        ig = information_gain_strict(feats, w)
        assert (ig >= 0).all() and (ig <= np.log2(k) + 1e-12).all()
        assert (volume_removal_strict(feats, w) <= 1 - 1 / k + 1e-12).all()


@pytest.mark.parametrize("k", [2, 3, 4])
def test_trivial_query_theorem_1(setup, k) -> None:  # noqa: ANN001
    """The trivial query {A, A, ...}: IG = 0 (its global minimum), VR = 1 - 1/K (its maximum)."""
    psi, w = setup
    rng = np.random.default_rng(k)
    xi = rng.normal(size=3)
    trivial = np.repeat(xi[None, None, :], k, axis=1)
    assert information_gain_strict(trivial, w)[0] == pytest.approx(0.0, abs=1e-12)
    assert volume_removal_strict(trivial, w)[0] == pytest.approx(1 - 1 / k, abs=1e-12)
    others = rng.normal(size=(200, k, 3)) * 2
    assert volume_removal_strict(others, w).max() < 1 - 1 / k
    assert information_gain_strict(others, w).min() > 0
    if k == 2:
        assert information_gain(np.zeros((1, 3)), w)[0] == pytest.approx(0.0, abs=1e-12)
        assert information_gain(np.zeros((1, 3)), w, 1.0)[0] == pytest.approx(0.0, abs=1e-12)
        assert volume_removal(np.zeros((1, 3)), w)[0] == pytest.approx(0.5, abs=1e-12)


def test_example_1_information_gain_prefers_easy_question() -> None:
    """Paper Example 1: Q_A (P = 1/2 for every sample) vs Q_B (near-certain, half each way)."""
    e1 = np.array([1.0, 0.0, 0.0])
    rng = np.random.default_rng(5)
    base = uniform_ball(50, 3, rng) * 0.4
    base[:, 0] = 0.5
    w = np.concatenate([base, -base])             # Omega(1): w . e1 > 0, Omega(2): < 0, equal sizes
    q_a = np.array([[0.0, 0.0, 0.0]])            # both options equally likely under every sample
    q_b = 100 * e1[None, :]                       # near-certain answer, A for Omega(1), B for Omega(2)
    ig_a, ig_b = information_gain(q_a, w)[0], information_gain(q_b, w)[0]
    vr_a, vr_b = volume_removal(q_a, w)[0], volume_removal(q_b, w)[0]
    assert vr_a == pytest.approx(vr_b, abs=1e-12)      # volume removal ties them
    assert ig_a == pytest.approx(0.0, abs=1e-12)
    assert ig_b == pytest.approx(1.0, abs=1e-9)        # the robot's uncertainty, all of it usable
    assert ig_b > ig_a


def test_k_way_with_two_equals_pairwise(setup) -> None:  # noqa: ANN001
    psi, w = setup
    rng = np.random.default_rng(7)
    b = rng.normal(size=psi.shape)
    feats = np.stack([b + psi, b], axis=1)
    np.testing.assert_allclose(information_gain_strict(feats, w), information_gain(psi, w))
    np.testing.assert_allclose(volume_removal_strict(feats, w), volume_removal(psi, w))


def test_no_nan_on_extreme_inputs() -> None:
    rng = np.random.default_rng(8)
    w = uniform_ball(30, 4, rng)
    w[0] = [1.0, 0, 0, 0]
    psi = np.concatenate([rng.normal(size=(5, 4)) * 1e4, [[1e4, 0, 0, 0], [-1e4, 0, 0, 0]]])
    for delta in (0.0, 1.0, rng.uniform(0, 3, 30)):
        for beta in (1.0, 10.0):
            for fn in (information_gain, volume_removal):
                v = fn(psi, w, delta, beta)
                assert np.isfinite(v).all()


def test_registry_and_unknown_method() -> None:
    assert set(OBJECTIVES) == {"information", "volume", "random"}
    assert objective("volume") is volume_removal
    with pytest.raises(EasyqError, match="information, volume, random"):
        objective("entropy")

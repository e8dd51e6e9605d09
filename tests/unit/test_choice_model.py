"""Choice models: probabilities sum to 1, weak equals strict at delta = 0, stable in log space."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.choice_model import log_likelihood, log_probs_strict, log_probs_weak

X = np.array([-1e4, -800.0, -30.0, -2.0, -1e-9, 0.0, 0.3, 5.0, 700.0, 1e4])


@pytest.mark.parametrize("delta", [0.0, 1e-8, 0.5, 1.0, 3.0, 50.0])
def test_weak_sums_to_one_and_is_finite(delta: float) -> None:
    logp = log_probs_weak(X, delta)
    assert logp.shape == (len(X), 3)
    assert not np.isnan(logp).any()
    # The only -inf: P(equal) at delta = 0, which is exactly 0.
    assert np.isfinite(logp[:, :2]).all()
    if delta > 0:
        assert np.isfinite(logp).all()
    np.testing.assert_allclose(np.exp(logp).sum(axis=1), 1.0, atol=1e-12)


def test_weak_matches_the_paper_formula() -> None:
    x = np.linspace(-4, 4, 17)
    delta = 1.0
    pa = 1 / (1 + np.exp(delta - x))
    pb = 1 / (1 + np.exp(delta + x))
    pe = (np.exp(2 * delta) - 1) * pa * pb
    np.testing.assert_allclose(np.exp(log_probs_weak(x, delta)), np.stack([pa, pb, pe], 1),
                               rtol=1e-12)


def test_weak_equals_strict_at_delta_zero() -> None:
    weak = np.exp(log_probs_weak(X, 0.0, beta=0.7))
    strict = np.exp(log_probs_strict(np.stack([X, np.zeros_like(X)], 1), beta=0.7))
    np.testing.assert_allclose(weak[:, :2], strict, rtol=1e-12, atol=1e-300)
    assert (weak[:, 2] == 0).all()


def test_per_sample_delta_broadcasts() -> None:
    x = np.array([[0.5, -0.5, 2.0]])          # (1, 3)
    delta = np.array([[0.0], [1.0]])          # (2, 1)
    logp = log_probs_weak(x, delta)
    assert logp.shape == (2, 3, 3)
    np.testing.assert_allclose(logp[1], log_probs_weak(x[0], 1.0))
    np.testing.assert_allclose(logp[0, :, :2], log_probs_weak(x[0], 0.0)[:, :2])


@pytest.mark.parametrize("k", [2, 3, 5])
def test_strict_k_way_softmax(k: int) -> None:
    rng = np.random.default_rng(k)
    r = rng.normal(size=(50, k)) * 3
    p = np.exp(log_probs_strict(r, beta=2.0))
    expected = np.exp(2 * r) / np.exp(2 * r).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(p, expected, rtol=1e-12)
    extreme = log_probs_strict(np.array([[1e4, -1e4, 0.0], [-1e4, -1e4, -1e4]]))
    assert np.isfinite(extreme).all()
    np.testing.assert_allclose(np.exp(extreme).sum(axis=1), 1.0)


def test_strict_per_sample_beta() -> None:
    r = np.array([[1.0, 0.0], [1.0, 0.0]])
    logp = log_probs_strict(r, beta=np.array([1.0, 0.0]))
    np.testing.assert_allclose(np.exp(logp[1]), [0.5, 0.5])
    np.testing.assert_allclose(np.exp(logp[0, 0]), 1 / (1 + np.exp(-1.0)))


def test_log_likelihood_picks_the_answers() -> None:
    x = np.array([[0.4, -1.2, 3.0, 0.1]])
    answers = np.array([0, 1, 2, 0])
    weak = np.array([True, True, True, False])
    ll = log_likelihood(x, answers, weak, delta=1.0)
    manual = (log_probs_weak(0.4, 1.0)[0] + log_probs_weak(-1.2, 1.0)[1]
              + log_probs_weak(3.0, 1.0)[2] + log_probs_weak(0.1, 0.0)[0])
    np.testing.assert_allclose(ll, [manual])
    # An "equal" answer to a strict question is impossible.
    assert log_likelihood(x[:, :1], np.array([2]), np.array([False]))[0] == -np.inf

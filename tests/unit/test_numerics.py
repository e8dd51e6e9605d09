"""The learning core refuses numbers it cannot use, with a clear error instead of NaN (issue 14.11)."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.acquisition import best_pair
from easyq_tui.errors import EasyqError
from easyq_tui.posterior import SamplerConfig, sample_posterior


def _problem(seed: int = 0):
    rng = np.random.default_rng(seed)
    features = rng.standard_normal((12, 3))
    samples = rng.standard_normal((20, 3)) * 0.4
    return rng, features, samples


def test_an_equal_answer_at_delta_zero_is_refused() -> None:
    rng, features, _ = _problem()
    psi = features[:1] - features[1:2]
    with pytest.raises(EasyqError, match="'equal' answer has probability 0 at delta = 0"):
        sample_posterior(psi, np.array([2]), np.array([True]), rng, delta=0.0,
                         config=SamplerConfig(n_samples=10))
    # the same answer with delta > 0 is fine
    out = sample_posterior(psi, np.array([2]), np.array([True]), rng, delta=0.5,
                           config=SamplerConfig(n_samples=10))
    assert np.all(np.isfinite(out.w))


@pytest.mark.parametrize("delta", [9e307, 1e308, float("nan"), float("inf"), -0.5, 101.0])
def test_best_pair_refuses_an_unusable_delta(delta: float) -> None:
    _, features, samples = _problem()
    with pytest.raises(EasyqError, match=r"delta must be a finite number in \[0, 100\]"):
        best_pair(features, samples, delta)
    with pytest.raises(EasyqError, match="delta must be a finite number"):
        best_pair(features, samples, np.full(len(samples), delta))


@pytest.mark.parametrize("delta", [9e307, float("nan"), float("inf"), -1.0])
def test_sample_posterior_refuses_an_unusable_delta(delta: float) -> None:
    rng, features, _ = _problem()
    with pytest.raises(EasyqError, match="delta must be a finite number"):
        sample_posterior(features[:1] - features[1:2], np.array([0]), np.array([True]), rng,
                         delta=delta, config=SamplerConfig(n_samples=10))


def test_non_finite_inputs_are_refused() -> None:
    rng, features, samples = _problem()
    bad = features.copy()
    bad[3, 1] = np.nan
    with pytest.raises(EasyqError, match="pool features holds a NaN"):
        best_pair(bad, samples, 1.0)
    with pytest.raises(EasyqError, match="posterior samples holds a NaN"):
        best_pair(features, np.full_like(samples, np.inf), 1.0)
    with pytest.raises(EasyqError, match="psi holds a NaN"):
        sample_posterior(bad[3:4], np.array([0]), np.array([True]), rng, delta=1.0)
    with pytest.raises(EasyqError, match="beta must be a finite number"):
        best_pair(features, samples, 1.0, beta=float("inf"))


def test_usable_extremes_still_work() -> None:
    _, features, samples = _problem()
    for delta in (0.0, 1e-9, 100.0):
        i, j, value = best_pair(features, samples, delta)
        assert 0 <= i < j < len(features) and np.isfinite(value)

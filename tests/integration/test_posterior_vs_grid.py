"""The sampler samples the right posterior: d = 2 against a numerical integral on a grid.

Mean and covariance of pooled samples (repeated runs of the default sampler, M = 100 each) must
match the grid's within tolerances that deliberately broken samplers fail (emcee's negative
control): one that ignores the likelihood, one with the answers' sign flipped, and one whose
likelihood is squared (right mean direction, too narrow).
"""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.choice_model import log_likelihood, log_probs_weak
from easyq_tui.posterior import SamplerConfig, prior_samples, sample_posterior

pytestmark = pytest.mark.slow

MEAN_TOL = 0.03
COV_TOL = 0.012
RUNS = 20


def _data(n: int = 12, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    true_w = np.array([0.6, 0.5])
    psi = rng.normal(size=(n, 2)) * 1.5
    p = np.exp(log_probs_weak(psi @ true_w, 1.0))
    answers = np.array([rng.choice(3, p=row / row.sum()) for row in p])
    weak = np.ones(n, bool)
    weak[::4] = False
    answers[~weak & (answers == 2)] = 1
    return psi, answers, weak


def _grid_moments(psi, answers, weak, delta=1.0, beta=1.0, n=401):  # noqa: ANN001, ANN202
    g = np.linspace(-1, 1, n)
    w = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    w = w[(w**2).sum(1) <= 1]
    lp = log_likelihood(w @ psi.T, answers, weak, delta, beta)
    p = np.exp(lp - lp.max())
    p /= p.sum()
    mean = p @ w
    cov = (w - mean).T @ ((w - mean) * p[:, None])
    return mean, cov


def _pooled(psi, answers, weak, seed=1, **kw):  # noqa: ANN001, ANN202
    rng = np.random.default_rng(seed)
    return np.concatenate([sample_posterior(psi, answers, weak, rng, **kw).w for _ in range(RUNS)])


def _agrees(samples: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> bool:
    return bool(np.abs(samples.mean(0) - mean).max() < MEAN_TOL
                and np.abs(np.cov(samples, rowvar=False) - cov).max() < COV_TOL)


def test_sampler_matches_grid_and_broken_samplers_do_not() -> None:
    psi, answers, weak = _data()
    mean, cov = _grid_moments(psi, answers, weak)
    assert np.linalg.norm(mean) > 0.3            # an informative posterior, not the prior
    good = _pooled(psi, answers, weak)
    assert _agrees(good, mean, cov), (good.mean(0), mean, np.cov(good, rowvar=False), cov)
    # Negative controls: the same check must reject a wrong target.
    rng = np.random.default_rng(2)
    prior = np.concatenate([prior_samples(2, rng).w for _ in range(RUNS)])
    flipped = np.where(answers == 2, 2, 1 - answers)
    assert not _agrees(prior, mean, cov)
    assert not _agrees(_pooled(psi, flipped, weak), mean, cov)
    assert not _agrees(_pooled(psi, answers, weak, beta=2.0), mean, cov)
    # ... while each broken target agrees with its own grid (the check is not just strict).
    assert _agrees(_pooled(psi, answers, weak, beta=2.0),
                   *_grid_moments(psi, answers, weak, beta=2.0))


def test_warm_start_matches_grid() -> None:
    psi, answers, weak = _data(seed=3)
    mean, cov = _grid_moments(psi, answers, weak)
    rng = np.random.default_rng(4)
    runs = []
    for _ in range(RUNS):
        before = sample_posterior(psi[:-1], answers[:-1], weak[:-1], rng)
        runs.append(sample_posterior(psi, answers, weak, rng, init=before).w)
    assert _agrees(np.concatenate(runs), mean, cov)


def test_learned_delta_matches_grid() -> None:
    """Joint (w, delta), delta ~ U[0, 3]: marginal moments against a 3-d grid."""
    psi, answers, weak = _data(n=16, seed=5)
    g = np.linspace(-1, 1, 121)
    dgrid = np.linspace(0, 3, 61)
    w = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    w = w[(w**2).sum(1) <= 1]
    lps = np.stack([log_likelihood(w @ psi.T, answers, weak, dv) for dv in dgrid], 1)
    p = np.exp(lps - lps.max())
    p /= p.sum()
    w_mean = p.sum(1) @ w
    d_mean = p.sum(0) @ dgrid
    d_std = np.sqrt(p.sum(0) @ (dgrid - d_mean) ** 2)
    rng = np.random.default_rng(6)
    runs = [sample_posterior(psi, answers, weak, rng, delta="learn") for _ in range(RUNS)]
    ws = np.concatenate([r.w for r in runs])
    ds = np.concatenate([r.delta for r in runs])
    assert np.abs(ws.mean(0) - w_mean).max() < MEAN_TOL
    assert abs(ds.mean() - d_mean) < 0.1
    assert abs(ds.std() - d_std) < 0.1
    assert SamplerConfig().delta_max == 3.0

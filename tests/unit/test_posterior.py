"""Posterior sampler: prior, support, shapes, learned delta/beta, the kernel vs numpy."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui import _kernels
from easyq_tui.choice_model import log_likelihood, log_probs_weak
from easyq_tui.errors import EasyqError
from easyq_tui.metrics import alignment
from easyq_tui.posterior import SamplerConfig, prior_samples, sample_posterior, uniform_ball


def simulate(true_w, n, rng, delta=1.0):  # noqa: ANN001, ANN201
    psi = rng.normal(size=(n, len(true_w))) * 1.5
    p = np.exp(log_probs_weak(psi @ true_w, delta))
    answers = np.array([rng.choice(3, p=row / row.sum()) for row in p])
    return psi, answers, np.full(n, delta > 0)


def test_prior_is_uniform_in_the_ball() -> None:
    rng = np.random.default_rng(0)
    for d in (2, 4):
        w = uniform_ball(40000, d, rng)
        r = np.linalg.norm(w, axis=1)
        assert r.max() <= 1.0
        # P(|w| < 0.5) = 0.5^d and the mean is 0 for a uniform ball.
        assert (r < 0.5).mean() == pytest.approx(0.5**d, abs=0.01)
        assert np.abs(w.mean(axis=0)).max() < 0.02
    s = prior_samples(3, rng, learn_delta=True)
    assert s.w.shape == (100, 3) and s.delta.shape == (100,) and s.beta is None
    assert (0 <= s.delta).all() and (s.delta <= 3).all()


def test_no_answers_gives_the_prior() -> None:
    s = sample_posterior(np.zeros((0, 4)), np.zeros(0, int), np.zeros(0, bool),
                         np.random.default_rng(1), delta="learn")
    assert s.w.shape == (100, 4) and s.delta.shape == (100,)


def test_kernel_log_posterior_matches_numpy() -> None:
    rng = np.random.default_rng(2)
    psi, answers, weak = simulate(np.array([0.6, -0.8, 0.0]), 20, rng)
    weak[::3] = False
    answers[~weak & (answers == 2)] = 0
    theta = np.concatenate([uniform_ball(50, 3, rng), rng.uniform(0, 3, (50, 1)),
                            rng.uniform(-2, 2, (50, 1))], axis=1)
    theta[0, :3] = [0.9, 0.9, 0.0]                # outside the ball
    lp = _kernels.log_posterior(theta, psi, answers, weak, np.array([3, 1, 1]),
                                np.array([0.0, 1.0]), np.array([3.0, np.log(0.1), np.log(10.0)]),
                                np.zeros((0, 1, 3)), np.zeros(0, np.int64))
    ref = log_likelihood(theta[:, :3] @ psi.T, answers, weak, theta[:, 3], np.exp(theta[:, 4]))
    assert lp[0] == -np.inf
    np.testing.assert_allclose(lp[1:], ref[1:], rtol=1e-10)


def test_shapes_support_and_determinism() -> None:
    rng = np.random.default_rng(3)
    psi, answers, weak = simulate(np.array([0.0, 0.6, 0.8, 0.0]), 15, rng)
    a = sample_posterior(psi, answers, weak, np.random.default_rng(9), delta="learn", beta="learn")
    b = sample_posterior(psi, answers, weak, np.random.default_rng(9), delta="learn", beta="learn")
    np.testing.assert_array_equal(a.w, b.w)
    assert a.w.shape == (100, 4) and a.delta.shape == (100,) and a.beta.shape == (100,)
    assert (np.linalg.norm(a.w, axis=1) <= 1).all()
    assert (a.delta >= 0).all() and (a.delta <= 3).all()
    assert (a.beta >= 0.1).all() and (a.beta <= 10).all()
    assert 0.05 < a.acceptance < 0.9


def test_learns_the_direction() -> None:
    rng = np.random.default_rng(4)
    true_w = np.array([0.5, -0.5, 0.5, 0.5])
    psi, answers, weak = simulate(true_w, 40, rng)
    s = sample_posterior(psi, answers, weak, rng, delta=1.0)
    assert alignment(true_w, s.w) > 0.8
    assert alignment(true_w, sample_posterior(psi, 1 - np.minimum(answers, 1), weak, rng).w) < 0


def test_learned_delta_follows_the_equal_answers() -> None:
    rng = np.random.default_rng(5)
    psi = rng.normal(size=(30, 2))
    weak = np.ones(30, bool)
    many_equal = sample_posterior(psi, np.full(30, 2), weak, rng, delta="learn")
    no_equal = sample_posterior(psi, (psi[:, 0] < 0).astype(int), weak, rng, delta="learn")
    assert many_equal.delta.mean() > no_equal.delta.mean() + 0.5


def test_warm_start() -> None:
    rng = np.random.default_rng(6)
    true_w = np.array([0.8, 0.6])
    psi, answers, weak = simulate(true_w, 20, rng)
    before = sample_posterior(psi[:-1], answers[:-1], weak[:-1], rng)
    after = sample_posterior(psi, answers, weak, rng, init=before)
    assert after.w.shape == (100, 2)
    assert alignment(true_w, after.w) > 0.7
    with pytest.raises(EasyqError):
        sample_posterior(psi, answers, weak, rng, init=prior_samples(3, rng))


def test_bad_input() -> None:
    rng = np.random.default_rng(7)
    psi = np.ones((2, 2))
    with pytest.raises(EasyqError):
        sample_posterior(psi, np.array([0]), np.array([True]), rng)
    with pytest.raises(EasyqError):
        sample_posterior(psi, np.array([0, 2]), np.array([True, False]), rng)
    with pytest.raises(EasyqError):
        sample_posterior(psi, np.array([0, 5]), np.array([True, True]), rng)
    with pytest.raises(EasyqError):
        sample_posterior(psi, np.array([0, 1]), np.array([True, True]), rng, delta="guess")
    with pytest.raises(EasyqError):
        sample_posterior(psi, np.array([0, 1]), np.array([True, True]), rng, beta=0.0)
    assert SamplerConfig().n_samples == 100

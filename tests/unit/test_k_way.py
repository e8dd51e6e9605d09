"""Best-of-K and ranking questions: Plackett-Luce, the sampler's choice sets, the subset search."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from easyq_tui import k_way
from easyq_tui._kernels import log_posterior
from easyq_tui.choice_model import log_likelihood
from easyq_tui.posterior import sample_posterior, uniform_ball


def test_plackett_luce_is_the_product_of_successive_softmaxes() -> None:
    rng = np.random.default_rng(0)
    r = rng.normal(size=(5, 4))
    order = [2, 0, 3, 1]
    by_hand = np.zeros(5)
    left = [0, 1, 2, 3]
    for o in order[:-1]:
        e = np.exp(r[:, left])
        by_hand += np.log(e[:, left.index(o)] / e.sum(axis=1))
        left.remove(o)
    np.testing.assert_allclose(k_way.log_likelihood_ranking(r, order), by_hand, rtol=1e-12)
    # the probabilities of all 24 orders sum to one
    total = sum(np.exp(k_way.log_likelihood_ranking(r, p)) for p in itertools.permutations(range(4)))
    np.testing.assert_allclose(total, 1.0, rtol=1e-12)
    with pytest.raises(Exception, match="distinct"):
        k_way.log_likelihood_ranking(r, [1, 1])


def test_the_sampler_terms_are_the_plackett_luce_likelihood() -> None:
    rng = np.random.default_rng(1)
    d = 3
    theta = uniform_ball(40, d, rng)
    rankings = []
    terms = []
    for _ in range(5):
        f = rng.normal(size=(rng.integers(2, 5), d))
        order = list(rng.permutation(len(f)))[: rng.integers(1, len(f) + 1)]
        rankings.append((f, order))
        terms += k_way.choice_sets(f, order)
    diffs, sizes = k_way.pack(terms, d)
    empty = np.zeros((0, d))
    lp = log_posterior(theta, empty, np.zeros(0, np.int64), np.zeros(0, bool),
                       np.array([d, 0, 0]), np.array([0.0, 1.5]),
                       np.array([3.0, np.log(0.1), np.log(10.0)]), diffs, sizes)
    ref = sum(k_way.log_likelihood_ranking(theta @ f.T, order, 1.5) for f, order in rankings)
    np.testing.assert_allclose(lp, ref, rtol=1e-10)
    # a pair is the strict pairwise model: choosing A over B is the term of psi = A - B
    f = rng.normal(size=(2, d))
    diffs, sizes = k_way.pack(k_way.choice_sets(f, [0]), d)
    lp = log_posterior(theta, empty, np.zeros(0, np.int64), np.zeros(0, bool),
                       np.array([d, 0, 0]), np.array([0.0, 1.0]),
                       np.array([3.0, np.log(0.1), np.log(10.0)]), diffs, sizes)
    pair = log_likelihood(theta @ (f[0] - f[1])[:, None], np.array([0]), np.array([False]))
    np.testing.assert_allclose(lp, pair, rtol=1e-10)


def _grid(terms_fn, n=301):
    g = np.linspace(-1, 1, n)
    w = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    w = w[(w**2).sum(1) <= 1]
    lp = terms_fn(w)
    p = np.exp(lp - lp.max())
    p /= p.sum()
    mean = p @ w
    return mean, (w - mean).T @ ((w - mean) * p[:, None])


@pytest.mark.slow
def test_rankings_posterior_matches_a_grid_in_two_dimensions() -> None:
    """The sampler's posterior from Plackett-Luce rankings against a numerical integral (d = 2);
    the same check rejects the posterior of the reversed rankings."""
    rng = np.random.default_rng(5)
    true_w = np.array([0.7, -0.5])
    rankings = []
    for _ in range(6):
        f = rng.normal(size=(3, 2)) * 1.5
        u = f @ true_w + rng.gumbel(size=3)  # Gumbel noise: a Plackett-Luce draw
        rankings.append((f, list(np.argsort(-u))))
    terms = [t for f, o in rankings for t in k_way.choice_sets(f, o)]
    sets = k_way.pack(terms, 2)
    mean, cov = _grid(lambda w: sum(k_way.log_likelihood_ranking(w @ f.T, o) for f, o in rankings))
    assert np.linalg.norm(mean) > 0.3
    pooled = np.concatenate([sample_posterior(np.zeros((0, 2)), np.zeros(0, np.int64),
                                              np.zeros(0, bool), rng, sets=sets).w
                             for _ in range(20)])
    assert np.abs(pooled.mean(0) - mean).max() < 0.03
    assert np.abs(np.cov(pooled, rowvar=False) - cov).max() < 0.012
    reversed_sets = k_way.pack([t for f, o in rankings for t in k_way.choice_sets(f, o[::-1])], 2)
    wrong = np.concatenate([sample_posterior(np.zeros((0, 2)), np.zeros(0, np.int64),
                                             np.zeros(0, bool), rng, sets=reversed_sets).w
                            for _ in range(20)])
    assert np.abs(wrong.mean(0) - mean).max() > 0.1


@pytest.mark.parametrize("k", [2, 3, 4])
def test_the_subset_search_nearly_reaches_the_exhaustive_best(k) -> None:
    rng = np.random.default_rng(k)
    ratios = []
    for _ in range(6):
        f = rng.normal(size=(18, 3))
        w = uniform_ball(50, 3, rng) * 0.8 + rng.normal(size=3) * 0.3
        found, v = k_way.best_subset(f, w, k)
        best, v_opt = k_way.best_subset_exhaustive(f, w, k)
        assert len(found) == k and len(set(found)) == k
        assert v == pytest.approx(float(k_way.information_gain(f, np.array([found]), w)[0]))
        assert v <= v_opt + 1e-9
        ratios.append(v / v_opt)
        if k == 2:
            assert found == best  # a pair is the exact best_pair
    assert np.mean(ratios) > 0.97


def test_an_asked_subset_is_not_asked_again() -> None:
    rng = np.random.default_rng(9)
    f = rng.normal(size=(12, 3))
    w = uniform_ball(40, 3, rng)
    first, _ = k_way.best_subset(f, w, 3)
    second, _ = k_way.best_subset(f, w, 3, exclude=[first[::-1]])
    assert second != first and len(set(second)) == 3

"""learner.choose / predict / update against brute force written from the paper's formulas."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from easyq_tui import learner
from easyq_tui.posterior import Samples, uniform_ball
from easyq_tui.vocab import Answer, CostKind, Known, Learned, Method, QueryType

DELTA = 0.7


def _probs(x: np.ndarray, weak: bool, delta: float = DELTA) -> np.ndarray:
    """(M, K) answer probabilities of Eq. 5 (strict pairs) / Eq. 7 (weak), straight from the paper."""
    if not weak:
        pa = 1.0 / (1.0 + np.exp(-x))
        return np.stack([pa, 1.0 - pa], axis=-1)
    pa = 1.0 / (1.0 + np.exp(delta - x))
    pb = 1.0 / (1.0 + np.exp(delta + x))
    return np.stack([pa, pb, 1.0 - pa - pb], axis=-1)


def _entropy(p: np.ndarray) -> np.ndarray:
    return -(np.where(p > 0, p * np.log2(np.where(p > 0, p, 1.0)), 0.0)).sum(axis=-1)


def _brute(features, w, weak, kind, eps):
    """{(i, j): (IG, VR, cost)} over every pair i < j."""
    out = {}
    for i, j in itertools.combinations(range(len(features)), 2):
        psi = features[i] - features[j]
        p = _probs(w @ psi, weak)
        ig = _entropy(p.mean(axis=0)) - _entropy(p).mean()
        vr = 1.0 - (p.mean(axis=0) ** 2).sum()
        if kind == "constant":
            c = eps
        else:
            mags = np.sort(np.abs(psi))
            c = eps - mags[-1] + mags[-2]
        out[(i, j)] = (ig, vr, c)
    return out


@pytest.fixture(scope="module")
def problem():
    rng = np.random.default_rng(11)
    features = rng.normal(size=(14, 3)) * np.array([1.0, 0.6, 1.4])
    w = uniform_ball(40, 3, rng) + np.array([0.4, -0.2, 0.1])
    return features, Samples(w=w, delta=None, beta=None, acceptance=float("nan"))


def _config(method, weak, kind, eps=0.05):
    return learner.LearnerConfig(method=Method(method),
                                 query_type=QueryType.WEAK if weak else QueryType.STRICT,
                                 delta=Known(DELTA), cost=eps, cost_kind=CostKind(kind),
                                 n_samples=40)


@pytest.mark.parametrize("weak", [False, True], ids=["strict", "weak"])
@pytest.mark.parametrize("kind", ["constant", "interpretability"])
@pytest.mark.parametrize("method", ["information", "volume"])
def test_choose_is_the_brute_force_best_unasked_pair(problem, method, kind, weak) -> None:
    features, samples = problem
    table = _brute(features, samples.w, weak, kind, 0.05)
    asked, done = set(), set()
    for _ in range(3):  # each time the best pair is asked, the next one is the best of the rest
        rest = {k: v for k, v in table.items() if k not in done}
        if method == "information":
            best = max(rest, key=lambda k: rest[k][0] - rest[k][2])
        else:
            best = max(rest, key=lambda k: rest[k][1])
        r_star = max(v[0] - v[2] for v in rest.values())
        q = learner.choose(samples, features, _config(method, weak, kind), asked,
                           np.random.default_rng(0))
        assert (q.i, q.j) == best
        ig, vr, c = table[best]
        assert q.info_gain == pytest.approx(ig, abs=1e-9)
        assert q.value == pytest.approx(ig if method == "information" else vr, abs=1e-9)
        assert q.cost == pytest.approx(c, abs=1e-12)
        assert q.stop_value == pytest.approx(r_star, abs=1e-9)
        assert q.worth_asking == (r_star >= 0)
        np.testing.assert_allclose(q.psi, features[best[0]] - features[best[1]])
        asked.add(best if len(asked) % 2 else best[::-1])  # either order excludes the pair
        done.add(best)


def test_the_interpretability_cost_changes_the_question(problem) -> None:
    """On this pool argmax IG and argmax IG - c differ, so the cost must be in the choice."""
    features, samples = problem
    table = _brute(features, samples.w, True, "interpretability", 0.05)
    by_ig = max(table, key=lambda k: table[k][0])
    by_reward = max(table, key=lambda k: table[k][0] - table[k][2])
    assert by_ig != by_reward
    q = learner.choose(samples, features, _config("information", True, "interpretability"), (),
                       np.random.default_rng(0))
    assert (q.i, q.j) == by_reward


def test_random_asks_any_unasked_pair_with_its_true_information(problem) -> None:
    features, samples = problem
    table = _brute(features, samples.w, True, "constant", 0.05)
    rng = np.random.default_rng(4)
    seen = set()
    for _ in range(40):
        q = learner.choose(samples, features, _config("random", True, "constant"), [(0, 1)], rng)
        assert (q.i, q.j) != (0, 1)
        assert q.info_gain == pytest.approx(table[(q.i, q.j)][0], abs=1e-9)
        assert q.stop_value == pytest.approx(max(v[0] - v[2] for k, v in table.items()
                                                 if k != (0, 1)), abs=1e-9)
        seen.add((q.i, q.j))
    assert len(seen) > 20


@pytest.mark.parametrize("weak", [False, True], ids=["strict", "weak"])
def test_predict_is_the_posterior_mean_of_the_answer_model(problem, weak) -> None:
    features, samples = problem
    config = _config("information", weak, "constant")
    psi = features[2] - features[5]
    p = learner.predict(samples, psi, config)
    assert p.shape == ((3,) if weak else (2,))
    np.testing.assert_allclose(p, _probs(samples.w @ psi, weak).mean(axis=0), atol=1e-12)
    # A is the option the samples' mean prefers: the larger the reward of A, the likelier "A"
    mean = samples.w.mean(axis=0)
    toward = mean / np.linalg.norm(mean) * 2.0
    pa = learner.predict(samples, toward, config)
    assert pa[Answer.A] > pa[Answer.B]
    q = learner.choose(samples, features, config, (), np.random.default_rng(0))
    np.testing.assert_allclose(q.probs, learner.predict(samples, q.psi, config))
    assert q.answers == ((Answer.A, Answer.B, Answer.EQUAL) if weak else (Answer.A, Answer.B))


def test_a_learned_delta_is_sampled_and_used(problem) -> None:
    features, _ = problem
    config = learner.LearnerConfig(delta=Learned(2.0), n_samples=60)
    rng = np.random.default_rng(3)
    prior = learner.prior(3, config, rng)
    assert prior.delta is not None and 0 <= prior.delta.min() and prior.delta.max() <= 2.0
    psi = features[0] - features[1]
    history = learner.History.empty(3)
    for _ in range(6):
        history = history.with_answer(psi * 0.01, Answer.EQUAL, True)
    post = learner.update(history, config, rng)
    assert post.delta is not None and len(post.delta) == 60
    # six "about equal" answers to a near-zero difference move delta up from the prior's mean 1
    assert post.delta.mean() > prior.delta.mean()


def test_update_learns_the_direction_of_the_answers() -> None:
    rng = np.random.default_rng(8)
    true_w = np.array([0.8, -0.6])
    psis = rng.normal(size=(25, 2))
    answers = [Answer.A if true_w @ p > 0 else Answer.B for p in psis]
    config = learner.LearnerConfig(query_type=QueryType.STRICT, delta=Known(0.0), n_samples=80)
    post = learner.update(learner.History.of(psis, answers, [False] * 25, 2), config, rng)
    mean = post.w.mean(axis=0)
    assert mean @ true_w / np.linalg.norm(mean) > 0.9

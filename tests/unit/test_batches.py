"""Batches of questions: no repeats, diversity, and the batch rules against their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui import batches, learner
from easyq_tui.errors import EasyqError


@pytest.fixture(scope="module")
def problem():
    """A pool of 60 and a posterior after 6 answers (a fixed, non-trivial posterior)."""
    rng = np.random.default_rng(11)
    f = rng.standard_normal((60, 4)) * 0.5
    config = learner.LearnerConfig()
    true_w = np.array([0.7, -0.5, 0.3, 0.4])
    psi = f[:6] - f[6:12]
    answers = (psi @ true_w < 0).astype(int)
    samples = learner.update(learner.History.of(list(psi), answers, [True] * 6, 4), config, rng)
    return f, samples


@pytest.mark.parametrize("method", ["information", "volume", "random", "disagreement",
                                    "max-regret", "thompson"])
@pytest.mark.parametrize("how", ["greedy", "medoids", "dpp"])
def test_a_batch_has_no_repeated_or_asked_pair(problem, method, how):
    f, samples = problem
    rng = np.random.default_rng(12)
    asked = [(0, 1), (3, 2), (5, 9)]
    config = learner.LearnerConfig(method=method)
    qs = learner.choose_batch(samples, f, config, asked, rng, 8, how)
    pairs = [(q.i, q.j) for q in qs]
    assert len(qs) == 8 and len(set(pairs)) == 8
    assert all(i < j for i, j in pairs)
    assert not {(0, 1), (2, 3), (5, 9)} & set(pairs)
    for q in qs:
        np.testing.assert_allclose(q.psi, f[q.i] - f[q.j])
        assert q.probs.sum() == pytest.approx(1.0) and q.stop_value is None


def test_a_batch_ends_when_the_pool_does(problem):
    f, samples = problem
    rng = np.random.default_rng(13)
    small = f[:4]  # 6 pairs, 4 asked: a batch of 5 holds the 2 left
    asked = [(0, 1), (0, 2), (0, 3), (1, 2)]
    qs = learner.choose_batch(samples, small, learner.LearnerConfig(), asked, rng, 5, "dpp")
    assert sorted((q.i, q.j) for q in qs) == [(1, 3), (2, 3)]
    with pytest.raises(EasyqError, match="every pair"):
        learner.choose_batch(samples, small, learner.LearnerConfig(), asked + [(1, 3), (2, 3)],
                             rng, 2, "greedy")
    with pytest.raises(EasyqError, match="batch rule"):
        learner.choose_batch(samples, small, learner.LearnerConfig(), (), rng, 2, "kmeans")


def test_greedy_starts_with_the_single_best_question(problem):
    f, samples = problem
    rng = np.random.default_rng(14)
    config = learner.LearnerConfig()
    q = learner.choose(samples, f, config, [(0, 1)], rng, stop_value=False)
    qs = learner.choose_batch(samples, f, config, [(0, 1)], rng, 5, "greedy")
    assert (qs[0].i, qs[0].j) == (q.i, q.j)
    assert [x.value for x in qs] == sorted((x.value for x in qs), reverse=True)


def test_dpp_is_more_diverse_than_greedy(problem):
    f, samples = problem
    rng = np.random.default_rng(15)
    config = learner.LearnerConfig()
    div = {}
    for how in ("greedy", "dpp"):
        qs = learner.choose_batch(samples, f, config, (), rng, 10, how)
        div[how] = batches.diversity(np.array([q.psi for q in qs]))
    assert div["dpp"] > 1.1 * div["greedy"]


def test_dpp_is_the_greedy_mode_of_its_kernel():
    """Each added candidate maximises det L_Y over the candidates (brute force, np.linalg.det)."""
    rng = np.random.default_rng(16)
    psi, v = rng.standard_normal((25, 3)), rng.random(25)
    pick = batches.dpp(psi, v, 6).tolist()
    dist = np.sqrt(((psi[:, None] - psi[None]) ** 2).sum(-1))
    s = np.median(dist[np.triu_indices(25, 1)])
    q = np.exp((v - v.max()) / (v.max() - v.min()))
    kernel = q[:, None] * np.exp(-dist**2 / (2 * s * s)) * q[None, :]
    assert pick[0] == int(np.argmax(v))
    for t in range(1, 6):
        dets = [np.linalg.det(kernel[np.ix_(pick[:t] + [k], pick[:t] + [k])]) if k not in pick[:t]
                else -np.inf for k in range(25)]
        assert pick[t] == int(np.argmax(dets))


def test_medoids_take_one_question_from_each_cluster():
    rng = np.random.default_rng(17)
    centres = np.array([[5.0, 0, 0], [0, 5.0, 0], [0, 0, 5.0], [-5.0, 0, 0]])
    psi = np.concatenate([c + 0.2 * rng.standard_normal((10, 3)) for c in centres])
    values = rng.random(40) + np.repeat([1.0, 0.0, 0.0, 0.0], 10)  # cluster 0 holds the best
    pick = batches.medoids(psi, values, 4)
    assert sorted(pick // 10) == [0, 1, 2, 3]
    # each is its cluster's medoid: least summed distance to the cluster's members
    for k in pick:
        members = np.arange(10) + 10 * (k // 10)
        sums = [np.linalg.norm(psi[members] - psi[m], axis=1).sum() for m in members]
        assert k == members[int(np.argmin(sums))]
    assert set((batches.greedy(values, 4) // 10).tolist()) == {0}  # greedy: the best cluster


def test_batch_rules_keep_their_candidates_distinct():
    psi = np.zeros((6, 2))  # identical candidates: nothing to diversify, still 4 distinct picks
    v = np.arange(6.0)
    for how in ("greedy", "medoids", "dpp"):
        pick = batches.select(how, psi, v, 4)
        assert len(set(pick.tolist())) == 4
    with pytest.raises(ValueError):
        batches.select("greedy", psi, v, 0)


def test_the_acquisition_experiment_pairs_with_the_alignment_experiment():
    """sim_acquisition's one-question runs are `simulate.run_one`'s alignment runs (same user,
    streams and answers); a batch run updates once per B answers."""
    from easyq_tui import sim_acquisition as sa
    from easyq_tui import simulate

    spec = sa.AcqSpec("lds", "information", "weak", user=1, queries=6, pool_size=40)
    mine = sa.run(spec)
    ref = simulate.run_one(spec.run_spec())
    assert mine["alignment"] == list(ref.alignment)
    assert mine["pair"] == [list(p) for p in ref.pair]
    batch = sa.run(sa.AcqSpec("lds", "information", "weak", user=1, batch=3, how="dpp",
                              queries=6, pool_size=40))
    m = batch["alignment"]
    assert m[0] == m[1] == batch["prior_alignment"] != m[2] == m[3] == m[4] != m[5]
    assert len({tuple(p) for p in batch["pair"]}) == 6
    assert all(0 <= f <= 1 for f in batch["reward_fraction"])

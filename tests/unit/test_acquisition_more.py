"""The planner methods (disagreement, max-regret, thompson) and top_pairs against brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from easyq_tui import acquisition as acq
from easyq_tui import learner
from easyq_tui.errors import EasyqError
from easyq_tui.vocab import Method, names


def _unit(w):
    return w / np.linalg.norm(w, axis=1, keepdims=True)


def _brute_candidates(f, w, exclude):
    """The candidate sample pairs and their questions, by the definitions, loop by loop."""
    m = len(w)
    rewards = f @ w.T
    asked = {tuple(sorted(p)) for p in exclude}
    best = [int(np.argmax(rewards[:, s])) for s in range(m)]
    out = [(a, b, best[a], best[b]) for a in range(m) for b in range(a + 1, m)
           if best[a] != best[b] and tuple(sorted((best[a], best[b]))) not in asked]
    if out:
        return out
    ranks = [np.argsort(-rewards[:, s], kind="stable").tolist() for s in range(m)]
    for a, b in itertools.combinations(range(m), 2):
        top, q = -np.inf, None
        for i in ranks[a]:  # every pair, in a's rank order then b's: ties to the first
            for j in ranks[b]:
                if i != j and (min(i, j), max(i, j)) not in asked:
                    if rewards[i, a] + rewards[j, b] > top:
                        top, q = rewards[i, a] + rewards[j, b], (i, j)
        out.append((a, b) + q)
    return out


def _problem(rng, trial):
    n, m, d = int(rng.integers(3, 9)), int(rng.integers(2, 7)), 3
    f = rng.standard_normal((n, d))
    if trial % 2:  # samples that agree on the best trajectory: the constrained planners
        w = np.tile(rng.standard_normal(d), (m, 1)) + 0.01 * rng.standard_normal((m, d))
    else:
        w = rng.standard_normal((m, d))
    pairs = list(itertools.combinations(range(n), 2))
    k = int(rng.integers(0, len(pairs)))
    exclude = [pairs[x][::int(rng.choice([-1, 1]))] for x in rng.choice(len(pairs), k, False)]
    return f, w, exclude


def test_planner_candidates_match_brute_force():
    rng = np.random.default_rng(1)
    fallbacks = 0
    for trial in range(40):
        f, w, exclude = _problem(rng, trial)
        got = list(zip(*[x.tolist() for x in acq.planner_candidates(f, w, exclude)], strict=True))
        want = _brute_candidates(f, w, exclude)
        assert got == want, trial
        fallbacks += len(want) == len(w) * (len(w) - 1) // 2 and trial % 2
    assert fallbacks >= 5  # the compiled constrained search was exercised


@pytest.mark.parametrize("method", ["disagreement", "max-regret"])
def test_best_pair_matches_brute_force(method):
    rng = np.random.default_rng(2)
    for trial in range(30):
        f, w, exclude = _problem(rng, trial)
        u = _unit(w)
        m = len(w)
        best, want = -np.inf, None
        for a, b, i, j in _brute_candidates(f, w, exclude):
            if method == "disagreement":  # Katz et al.: p_a p_b + lambda |u_a - u_b|
                v = 1 / m**2 + 0.01 * np.sqrt(((u[a] - u[b]) ** 2).sum())
            else:  # regret of each sample following the other's trajectory, summed
                v = (u[a] @ f[i] - u[a] @ f[j] + u[b] @ f[j] - u[b] @ f[i]) / m**2
            if v > best:
                best, want = v, (min(i, j), max(i, j))
        i, j, value = acq.best_pair(f, w, 1.0, method=method, exclude=exclude)
        assert (i, j) == want and value == pytest.approx(best, rel=1e-12), trial
        assert tuple(sorted((i, j))) not in {tuple(sorted(p)) for p in exclude}


def test_max_regret_is_nonnegative_for_the_optima():
    rng = np.random.default_rng(3)
    f, w = rng.standard_normal((50, 4)), rng.standard_normal((30, 4))
    a, b, i, j = acq.planner_candidates(f, w)
    assert np.all(acq.max_regret(w, a, b, f[i] - f[j]) >= 0)


def test_thompson_draws_pool_pairs_in_proportion_to_their_samples():
    # P({i, j}) = m_i m_j / sum over distinct new pairs, m_k = samples whose best is k
    rng = np.random.default_rng(4)
    f = rng.standard_normal((6, 2))
    w = rng.standard_normal((12, 2))
    exclude = [(0, 1)]
    best = np.argmax(f @ w.T, axis=0)
    counts = np.bincount(best, minlength=6).astype(float)
    want = {(i, j): counts[i] * counts[j] for i, j in itertools.combinations(range(6), 2)
            if (i, j) not in exclude and counts[i] and counts[j]}
    total = sum(want.values())
    # exactly: the uniform draw is over sample pairs, each pool pair {i, j} held m_i m_j times
    a, b, qi, qj = acq.planner_candidates(f, w, exclude)
    held: dict[tuple[int, int], int] = {}
    for i, j in zip(np.minimum(qi, qj).tolist(), np.maximum(qi, qj).tolist(), strict=True):
        held[(i, j)] = held.get((i, j), 0) + 1
    assert held == {k: int(v) for k, v in want.items()} and len(want) >= 3
    # and best_pair draws them so
    draws = 400
    seen: dict[tuple[int, int], int] = {}
    for _ in range(draws):
        i, j, _v = acq.best_pair(f, w, 0.0, method="thompson", exclude=exclude, rng=rng)
        seen[(i, j)] = seen.get((i, j), 0) + 1
    assert set(seen) <= set(want)
    for pair, weight in want.items():
        p = weight / total
        assert abs(seen.get(pair, 0) / draws - p) < 4.5 * np.sqrt(p * (1 - p) / draws), pair


def test_thompson_value_is_the_information_gain():
    rng = np.random.default_rng(5)
    f, w = rng.standard_normal((20, 3)), rng.standard_normal((10, 3))
    i, j, v = acq.best_pair(f, w, 1.0, method="thompson", rng=rng)
    assert v == pytest.approx(acq.information_gain((f[i] - f[j])[None], w, 1.0)[0])
    with pytest.raises(EasyqError, match="random generator"):
        acq.best_pair(f, w, 1.0, method="thompson")


@pytest.mark.parametrize("method", ["disagreement", "max-regret", "thompson"])
def test_learner_asks_every_pair_once(method):
    """choose with a planner method never repeats a pair, down to the last pair of a pool."""
    rng = np.random.default_rng(6)
    f = rng.standard_normal((6, 3))
    config = learner.LearnerConfig(method=method)
    samples = learner.prior(3, config, rng)
    asked: list[tuple[int, int]] = []
    for _ in range(15):
        q = learner.choose(samples, f, config, asked, rng, stop_value=False)
        assert q.i < q.j and (q.i, q.j) not in asked
        asked.append((q.i, q.j))
    with pytest.raises(EasyqError, match="every pair"):
        learner.choose(samples, f, config, asked, rng)


def test_methods_are_in_the_vocabulary():
    for name in ("disagreement", "max-regret", "thompson"):
        assert name in names(Method)
    with pytest.raises(EasyqError, match="max-regret"):
        acq.best_pair(np.eye(3), np.eye(3), method="regret")


@pytest.mark.parametrize("method,delta", [("information", 1.0), ("information", 0.0),
                                          ("volume", 1.0)])
def test_top_pairs_match_brute_force(method, delta):
    # n = 240: 28,680 pairs, above TOP_BRUTE_PAIRS, so the kernel's threshold path runs
    rng = np.random.default_rng(7)
    n = 240
    f = rng.standard_normal((n, 3))
    w = rng.standard_normal((16, 3)) * 0.5
    exclude = [(0, 1), (5, 2), (10, 11)]
    ii, jj = np.triu_indices(n, 1)
    v = acq.OBJECTIVES[method](f[ii] - f[jj], w, delta)
    v[np.isin(ii * n + jj, [1, 2 * n + 5, 10 * n + 11])] = -np.inf
    order = np.argsort(-v, kind="stable")[:40]
    ci, cj, cv = acq.top_pairs(f, w, delta, method, exclude, 40)
    assert n * (n - 1) // 2 > acq.TOP_BRUTE_PAIRS
    np.testing.assert_allclose(cv, v[order], rtol=1e-9, atol=1e-12)
    if method != "volume":  # volume's near-ties (Theorem 1) may order equal values either way
        assert list(zip(ci.tolist(), cj.tolist(), strict=True)) == list(
            zip(ii[order].tolist(), jj[order].tolist(), strict=True))
    # the best of the top is best_pair's pair
    assert (int(ci[0]), int(cj[0])) == acq.best_pair(f, w, delta, method, exclude)[:2]


@pytest.mark.parametrize("method", ["random", "disagreement", "max-regret", "thompson"])
def test_top_pairs_are_distinct_and_new(method):
    rng = np.random.default_rng(8)
    f, w = rng.standard_normal((30, 3)), rng.standard_normal((20, 3))
    exclude = [(0, 1), (3, 2)]
    ci, cj, cv = acq.top_pairs(f, w, 1.0, method, exclude, 25, rng=rng)
    pairs = list(zip(ci.tolist(), cj.tolist(), strict=True))
    assert len(set(pairs)) == len(pairs) > 0
    assert all(i < j for i, j in pairs) and not {(0, 1), (2, 3)} & set(pairs)
    assert np.all(np.diff(cv) <= 0)


@pytest.mark.parametrize("method", ["disagreement", "max-regret", "thompson"])
def test_a_session_asks_by_a_planner_method_and_resumes(tmp_path, method):
    """`easyq run --method M`'s loop: answers are saved, a resumed session asks the same."""
    from easyq_tui.engine import LoopSession, SessionConfig

    path = tmp_path / "s.json"
    run = LoopSession.create(SessionConfig(scene="lds", pool_size=30, seed=3, n_samples=40,
                                           methods=(method,)), path)
    for _ in range(3):
        q = run.next_question()
        assert q.method == method and q.i != q.j
        run.answer("A", seconds=0.5)
    upcoming = run.next_question()
    resumed = LoopSession.open(path).next_question()
    assert (resumed.i, resumed.j) == (upcoming.i, upcoming.j)

"""Epsilon tuning (paper Sec. 7.2, H3) on constructed alignment sequences, and seed streams."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui import simulate


def test_converged_index_finds_first_settled_trio():
    # m_0..m_6: settles at m_3, m_4, m_5 (within 0.02), not before
    m = np.array([0.0, 0.4, 0.7, 0.80, 0.81, 0.815, 0.9])
    assert simulate.converged_index(m) == 5


def test_converged_index_window_is_inclusive_and_falls_back_to_last():
    assert simulate.converged_index(np.array([0.1, 0.12, 0.11, 0.5])) == 2
    assert simulate.converged_index(np.array([0.0, 0.3, 0.6, 0.9])) == 3  # never settles: last


def test_tune_epsilon_averages_the_stop_value_at_the_settled_query():
    alignments = np.array([[0.0, 0.4, 0.7, 0.80, 0.81, 0.815, 0.9],   # i = 5
                           [0.0, 0.5, 0.51, 0.52, 0.9, 0.95, 0.96]])  # i = 3
    stop_values = np.array([[1.5, 1.4, 1.3, 1.2, 1.1, 1.0],
                            [1.5, 1.4, 0.7, 0.6, 0.5, 0.4]])
    eps, per_user, idx = simulate.tune_epsilon(alignments, stop_values)
    assert idx.tolist() == [5, 3]
    assert per_user.tolist() == [1.1, 0.7]
    assert eps == pytest.approx(0.9)


def test_streams_are_independent_and_reproducible():
    a = simulate.stream(0, "user", "driver", 3).standard_normal(4)
    b = simulate.stream(0, "user", "driver", 3).standard_normal(4)
    c = simulate.stream(0, "user", "driver", 4).standard_normal(4)
    d = simulate.stream(1, "user", "driver", 3).standard_normal(4)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c) and not np.allclose(a, d)


def test_same_user_has_the_same_true_w_in_every_condition():
    specs = simulate.plan("alignment", ["driver"], ["information", "volume", "random"],
                          ["strict", "weak"], 3, 5)
    ws = {}
    for s in specs:
        ws.setdefault(s.user, []).append(simulate.make_user(s, 4).w)
    for group in ws.values():
        assert len(group) == 6
        assert all(np.array_equal(group[0], w) for w in group)
    assert not np.allclose(ws[0][0], ws[1][0])
    # the unknown-delta users keep the same w and get delta in [0, 2]
    ud = simulate.plan("unknown-delta", ["driver"], ["information"], ["weak"], 3, 5)
    for s in ud:
        u = simulate.make_user(s, 4)
        assert np.array_equal(u.w, ws[s.user][0]) and 0.0 <= u.delta <= 2.0


def test_users_are_uniform_on_the_whole_sphere():
    from easyq_tui.users import random_direction

    rng = np.random.default_rng(0)
    w = np.array([random_direction(4, rng) for _ in range(4000)])
    assert np.allclose(np.linalg.norm(w, axis=1), 1.0)
    # every orthant sign is used about equally, and the mean is near 0
    assert np.all(np.abs(w.mean(axis=0)) < 0.05)
    assert np.all(np.abs((w > 0).mean(axis=0) - 0.5) < 0.04)


def test_every_experiment_has_its_conditions():
    from easyq_tui.simulate import spec
    from easyq_tui.vocab import Experiment

    assert set(spec.EXPERIMENTS) == set(Experiment)
    for exp in Experiment:  # each plans at least one run on a scene it runs on
        assert simulate.plan(exp, ["lds"], ["information"], ["weak"], 1, 1)


def test_plan_counts_match_the_paper_grid():
    specs = simulate.plan("alignment", ["lds", "driver", "tosser", "fetch"],
                          ["information", "volume", "random"], ["strict", "weak"], 100, 30)
    assert len(specs) == 2400 and len({s.key for s in specs}) == 2400
    stop = simulate.plan("stopping", ["driver"], ["information"], ["weak"], 100, 30)
    assert len(stop) == 400 and max(s.user for s in stop) == 199


def test_stopping_outcome_stops_at_the_first_negative_objective():
    stop_values = np.array([[1.0, 0.8, 0.3, 0.9], [0.2, 0.9, 0.9, 0.9]])
    info_gains = np.array([[1.0, 0.8, 0.3, 0.9], [0.2, 0.9, 0.9, 0.9]])
    costs = np.zeros((2, 4))
    res = simulate.stopping_outcome(stop_values, info_gains, costs, epsilon=0.5)
    assert res["asked"].tolist() == [2, 0]  # user 2 stops before the first query
    np.testing.assert_allclose(res["reward"][0], [0, 0.5, 0.8, 0.6, 1.0])
    assert res["best"].tolist() == [4, 4]  # a non-monotone value: hindsight beats the rule

"""Costs and the stopping rule (Theorem 3, Eq. 9)."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.acquisition import best_pair, information_gain
from easyq_tui.errors import EasyqError
from easyq_tui.posterior import uniform_ball
from easyq_tui.stopping import Cost, cumulative_reward, should_stop


def test_constant_cost() -> None:
    np.testing.assert_allclose(Cost(0.2)(np.ones((3, 4))), [0.2, 0.2, 0.2])


def test_interpretability_cost_eq9() -> None:
    psi = np.array([[3.0, -1.0, 0.5], [0.0, -2.0, 2.0], [1.0, 0.0, 0.0]])
    # eps - |psi_i*| + max_{j != i*} |psi_j|
    np.testing.assert_allclose(Cost(0.1, "interpretability")(psi), [0.1 - 3 + 1, 0.1, 0.1 - 1])
    assert Cost(0.0, "interpretability")(np.array([2.0, -5.0])).shape == (1,)


def test_unknown_kind_lists_kinds() -> None:
    with pytest.raises(EasyqError, match="constant, interpretability"):
        Cost(0.1, "cheap")


def test_should_stop() -> None:
    assert should_stop(-1e-9)
    assert not should_stop(0.0)
    assert not should_stop(0.3)


def test_cumulative_reward() -> None:
    np.testing.assert_allclose(cumulative_reward([0.5, 0.3, 0.1], [0.2, 0.2, 0.2]),
                               [0.3, 0.4, 0.3])
    with pytest.raises(EasyqError):
        cumulative_reward([0.5], [0.1, 0.2])


def test_stop_value_from_best_pair() -> None:
    rng = np.random.default_rng(3)
    f = rng.normal(size=(30, 3))
    w = uniform_ball(100, 3, rng)
    i, j, r_star = best_pair(f, w, cost=Cost(0.05))
    ig_max = information_gain(f[i] - f[j][None, :], w)[0]
    assert r_star == pytest.approx(ig_max - 0.05)
    assert not should_stop(r_star)
    assert should_stop(best_pair(f, w, cost=Cost(1.01))[2])   # strict IG <= 1 bit

"""The study's pure parts: blind schedule, sides, items, the final trajectory optimisation."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from easyq_tui import scenes, study
from easyq_tui.errors import EasyqError


def test_schedule_is_half_and_half_and_saved_per_participant() -> None:
    seed = study.participant_seed("P07", "driver")
    a = study.make_schedule(30, np.random.default_rng(seed))
    b = study.make_schedule(30, np.random.default_rng(seed))
    assert a == b and Counter(a) == {"volume": 15, "information": 15}
    others = {study.make_schedule(30, np.random.default_rng(study.participant_seed(f"P{k}", "driver")))
              for k in range(20)}
    assert len(others) == 20  # interleaved in a different order for each participant
    # Not blocked: the order changes method many times on average (a shuffle: ~15 runs of 30).
    runs = [1 + sum(x != y for x, y in zip(s, s[1:], strict=False)) for s in others]
    assert 10 < np.mean(runs) < 20
    assert study.participant_seed("P07", "driver") != study.participant_seed("P07", "tosser")


@pytest.mark.parametrize("n", [0, 1, 7, -2])
def test_odd_or_empty_question_counts_are_refused(n: int) -> None:
    with pytest.raises(EasyqError, match="even"):
        study.make_schedule(n, np.random.default_rng(0))


def test_items_and_ids_are_checked() -> None:
    assert study.check_likert(7) == 7 and study.check_yes_no(False) is False
    for bad in (0, 8, 3.5, True, "4", None):
        with pytest.raises(EasyqError):
            study.check_likert(bad)
    with pytest.raises(EasyqError):
        study.check_yes_no(1)
    assert study.check_participant("  P 01 ") == "P 01"
    for bad in ("", "   ", "a/b", "x" * 65, "tab\there"):
        with pytest.raises(EasyqError):
            study.check_participant(bad)


def test_sides_are_random_and_undone() -> None:
    rng = np.random.default_rng(5)
    seen = Counter(study.assign_sides(rng)["A"] for _ in range(200))
    assert set(seen) == {"volume", "information"} and 70 < seen["information"] < 130
    for rating in range(1, 8):
        assert study.prefers_information(rating, "information") == rating
        assert study.prefers_information(rating, "volume") == 8 - rating
    assert study.prefers_information(4, "volume") == 4
    with pytest.raises(EasyqError):
        study.prefers_information(5, "random")


def test_ranking_must_be_a_permutation() -> None:
    names = ("a", "b", "c")
    assert study.ranking_order(names, [2, 0, 1]) == ["c", "a", "b"]
    with pytest.raises(EasyqError):
        study.ranking_order(names, [0, 0, 1])


@pytest.mark.parametrize("name", ["lds", "driver"])
def test_final_optimisation_beats_the_pool_within_bounds(name: str) -> None:
    from easyq_tui.pool import load_pool

    scene = scenes.load(name)
    pool = load_pool(name, 200, 0)
    assert study.final_is_tractable(scene)
    rng = np.random.default_rng(2)
    for _ in range(2):
        w = rng.normal(size=scene.d)
        w /= np.linalg.norm(w)
        best = study.optimise_trajectory(scene.features, scene.lower, scene.upper, pool.controls,
                                         pool.features, w, method="information",
                                         max_evaluations=300)
        assert best.pool_index == int(np.argmax(pool.features @ w))
        assert best.pool_reward == pytest.approx(float(np.max(pool.features @ w)))
        assert np.all(best.controls >= scene.lower) and np.all(best.controls <= scene.upper)
        # The reported reward is the reward of the returned controls, and it improved.
        assert float(scene.features(best.controls[None])[0] @ w) == pytest.approx(best.reward)
        assert best.reward > best.pool_reward + 0.05
        assert 0 < best.evaluations <= 300 + 2 * scene.z
    doc = best.to_json()
    assert len(doc["controls"]) == scene.z and doc["method"] == "information"


@pytest.mark.slow
def test_final_optimisation_in_tosser_never_loses_to_the_pool() -> None:
    """Tosser's features are piecewise flat: the refinement may stall, but never gets worse."""
    from easyq_tui.pool import load_pool

    scene = scenes.load("tosser")
    pool = load_pool("tosser", 60, 0)
    assert study.final_is_tractable(scene) and not study.final_is_tractable(_FakeFetch())
    rng = np.random.default_rng(4)
    gains = []
    for _ in range(2):
        w = rng.normal(size=scene.d)
        w /= np.linalg.norm(w)
        best = study.optimise_trajectory(scene.features, scene.lower, scene.upper, pool.controls,
                                         pool.features, w, max_evaluations=60, starts=3)
        assert np.all(best.controls >= scene.lower) and np.all(best.controls <= scene.upper)
        assert float(scene.features(best.controls[None])[0] @ w) == pytest.approx(best.reward)
        gains.append(best.reward - best.pool_reward)
    assert min(gains) >= 0 and max(gains) > 0


class _FakeFetch:
    z = 57  # Fetch's 19 three-dimensional displacements


def test_zero_budget_returns_the_pool_best() -> None:
    from easyq_tui.pool import load_pool

    scene = scenes.load("driver")
    pool = load_pool("driver", 200, 0)
    w = np.ones(scene.d) / 2
    best = study.optimise_trajectory(scene.features, scene.lower, scene.upper, pool.controls,
                                     pool.features, w, max_evaluations=0)
    assert best.evaluations == 0 and best.reward == best.pool_reward
    np.testing.assert_array_equal(best.controls, pool.controls[best.pool_index])

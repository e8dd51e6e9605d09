"""The pure wording and bar helpers of the TUI."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.posterior import uniform_ball
from easyq_tui.tui.text import (
    HARDLY_MATTERS,
    LESS_IS_BETTER,
    MORE_IS_BETTER,
    NOT_LEARNED,
    diverging_bar,
    left_bar,
    percent,
    prior_spread,
    raw_number,
    right_bar,
    weight_verdict,
    weights_in_words,
    who_has_more,
    with_unit,
)


@pytest.mark.parametrize("value", [-2.0, -1.0, -0.31, 0.0, 0.07, 0.5, 1.0, 3.0])
def test_bars_keep_their_width_and_grow_to_the_side_that_has_more(value: float) -> None:
    bar = diverging_bar(value, 1.0, 8, left_style="", right_style="").plain
    assert len(bar) == 17 and bar[8] == "│"
    left, right = bar[:8], bar[9:]
    if value > 0:
        assert right.strip() == "" and (left.strip() or value < 1 / 16)
    if value < 0:
        assert left.strip() == "" and right.strip()
    if abs(value) >= 1:
        assert (left if value > 0 else right) == "█" * 8  # clipped at full scale


def test_bar_lengths_are_proportional() -> None:
    assert right_bar(0.5, 1.0, 8) == "████    "
    assert left_bar(0.25, 1.0, 8) == "      ██"
    assert right_bar(0.0, 1.0, 4) == "    " and right_bar(1.0, 0.0, 4) == "    "


def test_percent_and_who_has_more() -> None:
    assert percent(0.414) == "41%" and percent(0.001) == "<1%" and percent(0.0) == "0%"
    assert who_has_more(1.0, 0.2) == "A" and who_has_more(0.2, 1.0) == "B"
    assert who_has_more(0.50, 0.52) == "="


def around(mean: list[float], spread: list[float], n: int = 100, seed: int = 0) -> np.ndarray:
    """(n, d) fixed posterior samples of unit weights near `mean` with per-feature `spread`."""
    rng = np.random.default_rng(seed)
    w = np.asarray(mean) + np.asarray(spread) * rng.standard_normal((n, len(mean)))
    return w / np.linalg.norm(w, axis=1, keepdims=True)


def test_the_prior_is_not_learned_in_any_dimension() -> None:
    """No answers: the prior itself must never read as "hardly matters" (the old screen did)."""
    for d in (2, 4, 6, 20, 200):
        w = uniform_ball(2000, d, np.random.default_rng(d))
        unit = w / np.linalg.norm(w, axis=1, keepdims=True)
        assert abs(unit[:, 0].std() - prior_spread(d)) < 0.05 * prior_spread(d)
        assert {weight_verdict(unit[:, k], d) for k in range(min(d, 6))} == {NOT_LEARNED}


def test_each_verdict_from_fixed_posterior_samples() -> None:
    # off the target speed: clearly negative; close to the other car: clearly negative;
    # lane: confidently near 0; heading: a small mean whose sign the samples cannot tell.
    samples = around([0.0, -0.7, 0.05, -0.7], [0.03, 0.08, 0.3, 0.08])
    verdicts = [weight_verdict(samples[:, k], 4) for k in range(4)]
    assert verdicts == [HARDLY_MATTERS, LESS_IS_BETTER, NOT_LEARNED, LESS_IS_BETTER]
    assert weight_verdict(-samples[:, 1], 4) == MORE_IS_BETTER


def test_a_small_weight_with_a_wide_spread_is_not_learned_yet() -> None:
    """The issue's "+0.02 ± 0.47 hardly matters" after 3 answers: now "not learned yet"."""
    rng = np.random.default_rng(3)
    samples = np.clip(0.02 + 0.47 * rng.standard_normal(100), -1, 1)
    assert weight_verdict(samples, 4) == NOT_LEARNED
    # and "-0.31 ± 0.31" beside a learned weight: its interval spans 0, so not learned yet.
    samples = np.clip(-0.31 + 0.31 * rng.standard_normal(100), -1, 1)
    assert weight_verdict(samples, 4) == NOT_LEARNED


def test_near_zero_needs_a_narrow_interval_and_a_spread_below_the_prior() -> None:
    narrow = np.linspace(-0.15, 0.15, 101)  # inside +-0.2, std 0.087
    assert weight_verdict(narrow, 4) == HARDLY_MATTERS
    assert weight_verdict(narrow * 2, 4) == NOT_LEARNED  # reaches +-0.3: not confidently near 0
    # A confidently tiny positive weight hardly matters; it is not "more is better".
    assert weight_verdict(np.linspace(0.05, 0.15, 101), 4) == HARDLY_MATTERS
    assert weight_verdict(np.linspace(0.25, 0.5, 101), 4) == MORE_IS_BETTER
    # In many dimensions a spread of 0.087 is more than half the prior's: not learned.
    assert weight_verdict(narrow, 200) == NOT_LEARNED


def test_weights_in_words_orders_by_importance() -> None:
    names = ("speed", "lane", "heading")
    w = 3.0 * around([0.1, -0.8, 0.4], [0.02, 0.05, 0.05])  # any length: normalised first
    words = weights_in_words(names, w)
    assert [x[0] for x in words] == ["lane", "heading", "speed"]
    assert [x[3] for x in words] == [LESS_IS_BETTER, MORE_IS_BETTER, HARDLY_MATTERS]
    unit = w / np.linalg.norm(w, axis=1, keepdims=True)
    assert words[0][1] == pytest.approx(unit[:, 1].mean())
    assert words[0][2] == pytest.approx(unit[:, 1].std())


def test_raw_numbers_and_units() -> None:
    assert [raw_number(v) for v in (273.4, 27.34, 1.054, 0.524, 0.0312, -0.98, 0.0)] == [
        "273", "27.3", "1.05", "0.52", "0.031", "-0.98", "0.000"]
    assert with_unit(0.524, "(m/s)²") == "0.52 (m/s)²" and with_unit(0.87, "") == "0.87"
    # With the feature's spread: decimals down to a tenth of it.
    assert [raw_number(0.5834, s) for s in (0.06, 0.42, 1.9, 40.0, 1e-9)] == [
        "0.583", "0.58", "0.6", "1", "0.5834"]

"""The pure wording and bar helpers of the TUI."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.tui.text import (
    diverging_bar,
    left_bar,
    percent,
    right_bar,
    weight_words,
    weights_in_words,
    who_has_more,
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


def test_weights_in_words_orders_by_importance() -> None:
    names = ("speed", "lane", "heading")
    mean = np.array([0.1, -0.8, 0.4])
    std = np.array([0.05, 0.1, 0.1])
    words = weights_in_words(names, mean, std)
    assert [w[0] for w in words] == ["lane", "heading", "speed"]
    assert words[0][3] == "less is better, strongly"
    assert words[1][3] == "more is better, somewhat"
    assert words[2][3] == "hardly matters to you"
    assert weight_words(0.3, 0.5) == "hardly matters to you"  # spread larger than the weight

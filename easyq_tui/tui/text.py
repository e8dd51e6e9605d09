"""Pure text helpers of the interactive session: bars, percentages, weights in words.

Kept apart from the widgets so the wording and the bar arithmetic are testable without a
terminal. Nothing here imports Textual; Rich `Text` is only a styled string.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rich.text import Text

COLOR_A = "bold #4ea1ff"
"""Option A's colour, everywhere (table, bars, finish screen)."""
COLOR_B = "bold #ff9f43"
"""Option B's colour."""
COLOR_W_POS = "#5fd787"
COLOR_W_NEG = "#ff6b6b"

_EIGHTHS = " ▏▎▍▌▋▊▉█"


def shorten(name: str, width: int) -> str:
    """`name` cut to `width` cells with an ellipsis when it is longer."""
    return name if len(name) <= width else name[: max(width - 1, 0)] + "…"


def _fill(cells: float, width: int) -> tuple[int, int]:
    """Full cells and remaining eighths of a bar `cells` long, clipped to `width`."""
    eighths = int(round(min(max(cells, 0.0), float(width)) * 8))
    return eighths // 8, eighths % 8


def right_bar(value: float, scale: float, width: int) -> str:
    """A bar growing rightwards, `width` cells at `value == scale`; padded to `width`."""
    full, part = _fill(width * abs(value) / scale if scale > 0 else 0.0, width)
    bar = "█" * full + (_EIGHTHS[part] if part and full < width else "")
    return bar.ljust(width)


def left_bar(value: float, scale: float, width: int) -> str:
    """A bar growing leftwards from the right edge; padded to `width` on the left.

    Partial cells use full blocks (rounded) because left-growing eighths are missing
    from most terminal fonts.
    """
    cells = int(round(width * abs(value) / scale)) if scale > 0 else 0
    return ("█" * min(cells, width)).rjust(width)


def diverging_bar(
    value: float, scale: float, half: int, *, left_style: str, right_style: str
) -> Text:
    """A bar from a centre line: left when `value > 0`, right when `value < 0`.

    Args:
        value: Signed quantity; positive grows to the left (towards option A).
        scale: The |value| that fills one half.
        half: Cells on each side of the centre line.
        left_style: Rich style of the left half.
        right_style: Rich style of the right half.

    Returns:
        `2 * half + 1` cells of styled text.
    """
    text = Text()
    left = left_bar(value, scale, half) if value > 0 else " " * half
    right = right_bar(value, scale, half) if value < 0 else " " * half
    text.append(left, style=left_style)
    text.append("│", style="dim")
    text.append(right, style=right_style)
    return text


def signed_bar(value: float, scale: float, half: int) -> Text:
    """A weight bar from a centre line: right (green) when positive, left (red) when negative."""
    return diverging_bar(-value, scale, half, left_style=COLOR_W_NEG, right_style=COLOR_W_POS)


def percent(p: float) -> str:
    """A probability as a whole percentage, `"<1%"` rather than a misleading `"0%"`."""
    if 0 < p < 0.005:
        return "<1%"
    return f"{100 * p:.0f}%"


def who_has_more(a: float, b: float, *, tol: float = 0.05) -> str:
    """`"A"`, `"B"` or `"="` (normalised features within `tol` of each other)."""
    if abs(a - b) <= tol:
        return "="
    return "A" if a > b else "B"


def weight_words(weight: float, std: float) -> str:
    """How much a normalised posterior-mean weight says the person cares, in words."""
    size = abs(weight)
    if size < max(0.15, std):
        return "hardly matters to you"
    strength = "strongly" if size >= 0.5 else "somewhat"
    direction = "more" if weight > 0 else "less"
    return f"{direction} is better, {strength}"


def weights_in_words(
    names: Sequence[str], mean: np.ndarray, std: np.ndarray
) -> list[tuple[str, float, float, str]]:
    """The features from most to least important, each with its weight and a phrase.

    Args:
        names: (d,) human-readable feature names.
        mean: (d,) normalised posterior mean of w.
        std: (d,) posterior spread of each weight.

    Returns:
        (name, weight, spread, phrase) tuples, sorted by |weight|, largest first.
    """
    order = np.argsort(-np.abs(mean), kind="stable")
    return [
        (names[k], float(mean[k]), float(std[k]), weight_words(float(mean[k]), float(std[k])))
        for k in order
    ]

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


def raw_number(value: float, std: float | None = None) -> str:
    """A raw feature value, never in e-notation.

    Args:
        value: The raw value.
        std: The feature's spread σ; given, the value gets the decimals that show a tenth of
            σ (0 to 4), so two options that differ by a visible bar never read the same.
            Without it: two or three significant digits (27.3, 1.05, 0.52, 0.031).
    """
    if std is not None and std > 0:
        decimals = int(np.clip(np.ceil(-np.log10(std / 10)), 0, 4))
        return f"{value:.{decimals}f}"
    size = abs(value)
    if size >= 100:
        return f"{value:.0f}"
    if size >= 10:
        return f"{value:.1f}"
    if size >= 0.095:
        return f"{value:.2f}"
    return f"{value:.3f}"


def normalised_number(value: float) -> str:
    """A signed normalised feature: two decimals, one from ±10 on (keeps columns narrow)."""
    return f"{value:+.1f}" if abs(value) >= 9.995 else f"{value:+.2f}"


def with_unit(value: float, unit: str) -> str:
    """`raw_number(value)` followed by its unit, if it has one ("0.52 (m/s)²", "0.87")."""
    return f"{raw_number(value)} {unit}" if unit else raw_number(value)


CREDIBLE = 0.90
"""Probability mass of the credible interval the finish screen judges a weight by."""
NEAR_ZERO = 0.2
"""|unit weight| below which a feature hardly matters (a fifth of a weight that is all on it)."""
LEARNED_SPREAD = 0.5
"""A weight counts as learned near 0 only once its spread is at most this fraction of the
prior's (in many dimensions the prior alone is narrow; it must not pass for knowledge)."""

MORE_IS_BETTER = "more is better"
LESS_IS_BETTER = "less is better"
HARDLY_MATTERS = "hardly matters to you"
NOT_LEARNED = "not learned yet"


def prior_spread(d: int) -> float:
    """Std of one component of w/|w| under the prior: w uniform in the d-ball.

    w/|w| is then uniform on the unit sphere, whose components have mean 0 and variance 1/d
    (the d squared components sum to 1 and are exchangeable).
    """
    return float(1.0 / np.sqrt(d))


def unit_weights(w: np.ndarray) -> np.ndarray:
    """(M, d) posterior samples of w -> (M, d) samples of w/|w| (the zero vector stays 0)."""
    w = np.asarray(w, dtype=np.float64)
    norms = np.linalg.norm(w, axis=1, keepdims=True)
    return w / np.where(norms > 0, norms, 1.0)


def weight_verdict(samples: np.ndarray, d: int) -> str:
    """What the posterior says about one feature's weight, in words.

    The rule, over the samples of one component of the unit weight w/|w|, with [lo, hi] their
    central 90% credible interval (`CREDIBLE`):

    - "hardly matters to you": the whole interval lies within ±0.2 (`NEAR_ZERO`) and the
      spread is at most half the prior's (`LEARNED_SPREAD` × `prior_spread(d)`): the weight
      is confidently near 0. Checked first, so a confidently tiny positive weight is
      "hardly matters", not "more is better".
    - "more is better": lo > 0, the sign is known to be positive.
    - "less is better": hi < 0, the sign is known to be negative.
    - "not learned yet": otherwise; the interval spans 0 and is too wide to call the weight
      small. This is what the prior itself (no answers) gets in every scene.

    Args:
        samples: (M,) posterior samples of one component of w/|w|.
        d: Number of features (sets the prior's spread).

    Returns:
        One of MORE_IS_BETTER, LESS_IS_BETTER, HARDLY_MATTERS, NOT_LEARNED.
    """
    samples = np.asarray(samples, dtype=np.float64)
    tail = (1.0 - CREDIBLE) / 2
    lo, hi = np.quantile(samples, [tail, 1.0 - tail])
    if max(abs(lo), abs(hi)) <= NEAR_ZERO and samples.std() <= LEARNED_SPREAD * prior_spread(d):
        return HARDLY_MATTERS
    if lo > 0:
        return MORE_IS_BETTER
    if hi < 0:
        return LESS_IS_BETTER
    return NOT_LEARNED


def weights_in_words(
    names: Sequence[str], w: np.ndarray
) -> list[tuple[str, float, float, str]]:
    """The features from most to least important, each with its weight and a verdict.

    Args:
        names: (d,) human-readable feature names.
        w: (M, d) posterior samples of the weights (any length; they are normalised).

    Returns:
        (name, mean, spread, verdict) tuples of w/|w|, sorted by |mean|, largest first;
        the verdict is `weight_verdict`'s.
    """
    unit = unit_weights(w)
    d = unit.shape[1]
    mean, std = unit.mean(axis=0), unit.std(axis=0)
    order = np.argsort(-np.abs(mean), kind="stable")
    return [
        (names[k], float(mean[k]), float(std[k]), weight_verdict(unit[:, k], d)) for k in order
    ]

"""The question: options A and B feature by feature, with the difference as a bar."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rich.table import Table
from rich.text import Text
from textual.widgets import Static

from easyq_tui.tui.text import COLOR_A, COLOR_B, diverging_bar, who_has_more

BAR_HALF = 8
"""Cells on each side of the difference bar's centre line."""


def feature_table(
    names: Sequence[str], features_a: np.ndarray, features_b: np.ndarray
) -> Table:
    """A Rich table: feature, A, B, a bar of A − B (left = A has more), and who has more.

    Args:
        names: (d,) human-readable feature names.
        features_a: (d,) normalised features of option A.
        features_b: (d,) normalised features of option B.

    Returns:
        The table; the bars share one scale, the largest |A − B| of this question.
    """
    diff = np.asarray(features_a, dtype=float) - np.asarray(features_b, dtype=float)
    scale = float(np.max(np.abs(diff))) if diff.size else 1.0
    table = Table(box=None, expand=True, padding=(0, 1), show_edge=False)
    table.add_column("feature", no_wrap=True, overflow="ellipsis", ratio=1)
    table.add_column(Text("A", style=COLOR_A), justify="right", no_wrap=True)
    table.add_column(Text("B", style=COLOR_B), justify="right", no_wrap=True)
    header = Text.assemble(("◀ A more", COLOR_A), "│", ("B more ▶", COLOR_B))
    table.add_column(header, justify="left", no_wrap=True, width=2 * BAR_HALF + 1)
    table.add_column("more", justify="left", no_wrap=True)
    for k, name in enumerate(names):
        a, b = float(features_a[k]), float(features_b[k])
        more = who_has_more(a, b)
        style = COLOR_A if more == "A" else COLOR_B if more == "B" else "dim"
        table.add_row(
            name,
            f"{a:+.2f}",
            f"{b:+.2f}",
            diverging_bar(diff[k], scale, BAR_HALF, left_style=COLOR_A, right_style=COLOR_B),
            Text("same" if more == "=" else more, style=style),
        )
    return table


class FeatureTable(Static):
    """Options A and B side by side, one row per feature.

    Its height is fixed by the screen (features + header), so a new question redraws it
    without a layout pass; measuring auto-height Rich tables cost most of a redraw.
    """

    def show(self, names: Sequence[str], features_a: np.ndarray, features_b: np.ndarray) -> None:
        """Display a question's two options.

        Args:
            names: (d,) feature names.
            features_a: (d,) normalised features of A.
            features_b: (d,) normalised features of B.
        """
        self.update(feature_table(names, features_a, features_b), layout=False)

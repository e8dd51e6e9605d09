"""The robot's belief: the posterior mean weight of each feature with its spread."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rich.console import Group
from rich.table import Table
from rich.text import Text
from textual.widgets import Static

from easyq_tui.tui.text import signed_bar

BAR_HALF = 6


def belief_table(
    names: Sequence[str],
    mean: np.ndarray,
    std: np.ndarray,
    *,
    delta: tuple[float, float] | None = None,
    previous: np.ndarray | None = None,
) -> Group:
    """A Rich table of weights: feature, weight bar (right = wants more), value ± spread.

    Args:
        names: (d,) feature names.
        mean: (d,) normalised posterior mean of w (|mean| = 1 unless all zero).
        std: (d,) posterior spread of each weight.
        delta: (mean, spread) of the learned About-Equal threshold, when it is learned.
        previous: (d,) the mean before the last answer, to show how it moved (replay).

    Returns:
        The table, followed by the delta line when `delta` is given.
    """
    table = Table(
        box=None, expand=True, padding=(0, 1), show_edge=False, pad_edge=False,
        collapse_padding=True,
    )
    table.add_column("feature", no_wrap=True, overflow="ellipsis", ratio=1)
    table.add_column(Text("less │ more", style="dim"), no_wrap=True, width=2 * BAR_HALF + 1)
    table.add_column("weight ± sd", justify="right", no_wrap=True)
    if previous is not None:
        table.add_column("moved", justify="right", no_wrap=True)
    for k, name in enumerate(names):
        row: list[str | Text] = [
            name,
            signed_bar(float(mean[k]), 1.0, BAR_HALF),
            f"{mean[k]:+.2f}±{std[k]:.2f}",
        ]
        if previous is not None:
            row.append(f"{mean[k] - previous[k]:+.2f}")
        table.add_row(*row)
    parts: list[Table | Text] = [table]
    if delta is not None:
        parts.append(Text(f"About-Equal threshold δ ≈ {delta[0]:.2f} ± {delta[1]:.2f}"))
    return Group(*parts)


class BeliefPanel(Static):
    """What the robot thinks the person wants, updated after each answer."""

    def show(
        self,
        names: Sequence[str],
        belief: object,
        *,
        previous: np.ndarray | None = None,
    ) -> None:
        """Display an `engine.Belief` (mean, std, delta_mean, delta_std).

        Args:
            names: (d,) feature names.
            belief: The belief to show.
            previous: (d,) the mean before the last answer (replay shows the move).
        """
        delta_mean = getattr(belief, "delta_mean", None)
        delta = None
        if delta_mean is not None:
            delta = (float(delta_mean), float(getattr(belief, "delta_std", 0.0) or 0.0))
        self.update(  # the panel's size is set by the layout, never by its content
            layout=False,
            content=belief_table(
                names,
                np.asarray(belief.mean),  # type: ignore[attr-defined]
                np.asarray(belief.std),  # type: ignore[attr-defined]
                delta=delta,
                previous=previous,
            ),
        )

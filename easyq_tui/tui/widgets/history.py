"""A small plot of the expected information of each answered question, against its cost."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

from textual_plotext import PlotextPlot

LEGEND = "dots: the cost"
"""The panel's subtitle: the line (and the title) is the bits of each question; the dotted line
is what a question costs, below which the stopping rule says stop."""


class InfoHistory(PlotextPlot):
    """Bits per question as a line, the cost as a dotted line: below it, stop asking."""

    def show(self, bits: Sequence[float], costs: Sequence[float]) -> None:
        """Redraw with one point per answered question.

        Args:
            bits: (n,) expected information of each answered question, bits.
            costs: (n,) the cost c(Q) of each, bits.
        """
        plt = self.plt
        plt.clear_figure()
        top = max([1.0, *bits])
        if bits:
            x = list(range(1, len(bits) + 1))
            plt.plot(x, list(bits), marker="braille", color="cyan")
            plt.scatter(x, list(bits), marker="●", color="cyan")
            if costs:
                plt.plot(x, list(costs), marker=".", color="red")
            step = max(len(x) // 5, 1)
            plt.xticks(cast("list[float]", x[::step]))  # ints: labelled "2", not "2.0"
            plt.xlim(0.5, len(x) + 0.5)
        else:
            plt.xticks([])
        plt.ylim(0, top)
        plt.yticks([0, round(top / 2, 1), round(top, 1)])
        self.refresh()

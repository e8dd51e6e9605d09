"""A small plot of the expected information of each answered question, against its cost."""

from __future__ import annotations

from collections.abc import Sequence

from textual_plotext import PlotextPlot


class InfoHistory(PlotextPlot):
    """Bits per question as bars, the cost as a line: where the bars dip below it, stop."""

    def show(self, bits: Sequence[float], costs: Sequence[float]) -> None:
        """Redraw with one bar per answered question.

        Args:
            bits: (n,) expected information of each answered question, bits.
            costs: (n,) the cost c(Q) of each, bits.
        """
        plt = self.plt
        plt.clear_figure()
        plt.xlabel("question")
        if bits:
            x = list(range(1, len(bits) + 1))
            plt.bar(x, list(bits), marker="hd", color="cyan", width=0.6)
            if costs:
                plt.plot(x, list(costs), color="red", marker="braille", label="cost")
            plt.xticks(x if len(x) <= 8 else x[:: max(len(x) // 6, 1)])
        else:
            plt.text("no answers yet", x=0.5, y=0.5, alignment="center")
            plt.xlim(0, 1)
        plt.ylim(0, max([1.0, *bits]) if bits else 1.0)
        self.refresh()

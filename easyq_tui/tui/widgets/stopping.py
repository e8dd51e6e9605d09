"""Optimal stopping (paper Sec. 6, Theorem 3): is the best question still worth its cost?"""

from __future__ import annotations

from rich.text import Text
from textual.widgets import Static


def stopping_text(info_gain: float, cost: float, stop_value: float, worth: bool) -> Text:
    """The stopping verdict in plain words.

    Args:
        info_gain: Expected information of the question on screen, bits.
        cost: Its cost c(Q), bits.
        stop_value: r* = max_Q [IG(Q) - c(Q)] over the pool, bits.
        worth: Whether r* >= 0.

    Returns:
        One or two lines.
    """
    if worth:
        return Text.assemble(
            ("Worth asking. ", "bold"),
            f"The best question gains {stop_value:+.2f} bits over its cost of {cost:.2f} bits.",
        )
    return Text.assemble(
        ("No longer worth asking. ", "bold"),
        f"The best question gains {stop_value:+.2f} bits after its cost of {cost:.2f}. "
        "Press s to finish, or keep answering if you like.",
    )


class StoppingPanel(Static):
    """The value of asking versus its cost, and the offer to finish."""

    def show(self, info_gain: float, cost: float, stop_value: float, worth: bool) -> None:
        """Display the verdict for the question on screen (see `stopping_text`)."""
        self.set_class(not worth, "not-worth")
        self.update(stopping_text(info_gain, cost, stop_value, worth), layout=False)

    def clear(self, text: str = "") -> None:
        """Show a plain line (while computing, or when finished)."""
        self.remove_class("not-worth")
        self.update(text, layout=False)

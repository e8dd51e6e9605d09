"""Optimal stopping (paper Sec. 6, Theorem 3): is the best question still worth its cost?"""

from __future__ import annotations

from rich.text import Text
from textual.widgets import Static


def signed_bits(value: float) -> str:
    """A margin in bits with its sign; never a signed zero ("+0.00", "-0.00").

    Rounding to 0.01 made a margin of +0.003 read "+0.00" beside "Worth asking" and −0.003
    read "−0.00" beside "No longer worth asking"; small margins keep one significant digit.
    """
    if value == 0:
        return "0.00"
    size = abs(value)
    text = f"{size:.2f}" if size >= 0.005 else f"{size:.1g}" if size >= 1e-4 else "<0.0001"
    return ("+" if value > 0 else "-") + text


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
            f"The best question gains {signed_bits(stop_value)} bits over its cost of {cost:.2f} bits.",
        )
    return Text.assemble(
        ("No longer worth asking. ", "bold"),
        f"The best question gains {signed_bits(stop_value)} bits after its cost of {cost:.2f}. "
        "Press s to finish, or keep answering if you like.",
    )


class StoppingPanel(Static):
    """The value of asking versus its cost, and the offer to finish."""

    def show(self, info_gain: float, cost: float, stop_value: float, worth: bool) -> None:
        """Display the verdict for the question on screen (see `stopping_text`)."""
        self.set_class(not worth, "not-worth")
        self.update(stopping_text(info_gain, cost, stop_value, worth), layout=False)

    def clear(self, text: str | Text = "") -> None:
        """Show a plain line (while computing, or when finished)."""
        self.remove_class("not-worth")
        self.update(text, layout=False)

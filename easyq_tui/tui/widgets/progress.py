"""Feedback on the question screen: progress, what a question is about, unlikely answers.

- `ProgressHeader`: one line under the status line: questions answered, the expected
  information of the best question now (bits), and the stopping rule's
  estimate of how many more are worth asking (`explain.questions_left`).
- `FocusLine`: one line in the question panel: the feature the question is mostly about
  (`explain.focus_feature`).
- `ConsistencyNote`: shown after an answer the robot found very unlikely (`explain.unlikely`),
  with the offer to undo it; hidden otherwise.

The wording is in pure functions (`progress_text`, `focus_text`, `unlikely_text`), tested
without a terminal; the widgets only display them.
"""

from __future__ import annotations

from rich.markup import escape
from textual.widgets import Static

from easyq_tui.explain import Remaining
from easyq_tui.tui.text import percent

PROGRESS_TOOLTIP = (
    "answered: the answers saved so far.\n"
    "best question: the expected information of the best question now, in bits (the one on "
    "screen when questions are chosen by information gain).\n"
    "more worth asking: the stopping rule's estimate (Theorem 3): a geometric decay is fitted to "
    "the expected information of the recent questions and followed until it falls below the "
    "cost of a question."
)

FOCUS_TOOLTIP = (
    "The feature whose term weight × (A − B) is the largest in the reward difference the robot "
    "expects between A and B: the one your answer mostly tells it about."
)


def remaining_text(remaining: Remaining) -> str:
    """The stopping rule's estimate in words: "≈5 more worth asking (fit to last 8)"."""
    n = remaining.questions
    if n is None:
        return f"more worth asking: — ({remaining.why})"
    if n == 0:
        return "no more worth asking (Theorem 3)"
    if remaining.capped:
        return f"{n} more until the session's limit"
    return f"≈{n} more worth asking (fit to last {remaining.fitted_from})"


def progress_text(answered: int, bits_now: float, remaining: Remaining, skipped: int = 0) -> str:
    """The header line: answered, the best question's information now, questions worth asking.

    Args:
        answered: Answers saved so far (not counting skipped questions).
        bits_now: Expected information of the question on screen, bits.
        remaining: `explain.questions_left`'s estimate.
        skipped: Questions the person could not tell (key x).
    """
    return (f"{_answered(answered, skipped)} · best question {bits_now:.2f} bits · "
            f"{remaining_text(remaining)}")


def waiting_text(answered: int, skipped: int = 0) -> str:
    """The header line between an answer's save and the next question: the new count, no
    numbers of a question that is no longer on screen."""
    return f"{_answered(answered, skipped)} · choosing the next question…"


def _answered(answered: int, skipped: int) -> str:
    return f"{answered} answered" + (f" ({skipped} can't tell)" if skipped else "")


def focus_text(name: str, learned: bool) -> str:
    """The line naming the feature a question is mostly about (Rich markup).

    Args:
        name: The feature's name (the scene's `feature_names[k]`).
        learned: Whether it was chosen by |weight × difference| (some answers given), or by
            the difference alone (the prior: no weights learned yet).
    """
    why = "largest |weight × difference|" if learned else "largest difference; nothing learned yet"
    return f"Mostly about: [b]{escape(name)}[/b] ({why})"


def unlikely_text(answer: str, prob: float, *, browser: bool = False) -> str:
    """What is said after an unlikely answer: Rich markup, or Markdown for the browser.

    Args:
        answer: The answer's word ("A", "B", "equal").
        prob: The probability the robot gave it just before it was given.
        browser: The viewer's words (Markdown; `u` is a key of the terminal).
    """
    said = "About equal" if answer == "equal" else answer
    if browser:
        return (f"⚠ The robot thought your answer **{said}** very unlikely ({percent(prob)}) "
                "given your earlier answers: press **u** in the terminal to undo it if it was a "
                "slip.")
    return (f"⚠ The robot thought your answer [b]{escape(said)}[/b] very unlikely "
            f"({percent(prob)}) given your earlier answers. Press [b]u[/b] to undo it if it was "
            "a slip; it is kept as given.")


class ProgressHeader(Static):
    """One line: answered, bits per question now, and how many more are worth asking."""

    def on_mount(self) -> None:
        self.tooltip = PROGRESS_TOOLTIP

    def show(self, answered: int, bits_now: float, remaining: Remaining, skipped: int = 0) -> None:
        self.update(progress_text(answered, bits_now, remaining, skipped), layout=False)

    def waiting(self, answered: int, skipped: int = 0) -> None:
        self.update(waiting_text(answered, skipped), layout=False)


class FocusLine(Static):
    """One line: the feature the question on screen is mostly about."""

    def on_mount(self) -> None:
        self.tooltip = FOCUS_TOOLTIP

    def show(self, name: str, learned: bool) -> None:
        self.update(focus_text(name, learned), layout=False)


class ConsistencyNote(Static):
    """After an unlikely answer: says so and offers `u`; hidden otherwise."""

    browser: str | None = None
    """The same note for the viewer's status line (Markdown), None while hidden."""

    def show(self, text: str | None, browser: str | None = None) -> None:
        """Show `text` (Rich markup), or hide the note when None.

        Args:
            text: The note, or None.
            browser: Its words for the viewer (kept for `feedback.viewer_status`).
        """
        self.browser = browser if text is not None else None
        if text is None and not self.display:
            return  # hidden and staying so: an update would cost a layout pass per question
        self.display = text is not None
        self.update(text or "")

"""What the user study's screens share: the 7-point scale, the pair layout, the status line.

The study (`easyq study`) goes: feature ranking (optional, `ranking.py`) → question k: A or B,
then the two items (`study_question.py`) → … → the final pair rated 1-7, then thank you
(`final.py`). The app decides the order from what the session file holds
(`study.next_step`), so a resumed study continues exactly where it stopped; a screen posts
`StepDone` (or `SessionFinished`) when its part is saved.

The participant is never told which method chose a question: the screens show the question
number, the options' features and the items, nothing of the learner. Slow work and every save
run in the learner workers (`workers.LEARNER`), never in a key handler.

These screens take the `engine.LoopSession` itself rather than a `protocols.SessionView`:
the `easyq_tui.study` functions they call (meta, items, the final pair) are typed on it.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from textual import on
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import Footer, Static

from easyq_tui.tui.messages import LearnerFailed
from easyq_tui.tui.screens.base import SessionScreen
from easyq_tui.tui.widgets import FeatureTable

if TYPE_CHECKING:
    from easyq_tui.engine import LoopSession

STOP_REASON = "study complete"
PREPARING = "The robot is now making the best trajectory it can for what it learned…"
LIKERT_KEYS = tuple(str(k) for k in range(1, 8))


def likert_scale(selected: int | None = None) -> str:
    """The 7-point scale as a line of Rich markup, the chosen point highlighted."""
    cells = []
    for k in range(1, 8):
        label = f" {k} "
        cells.append(f"[reverse b]{label}[/]" if k == selected else label)
    return "disagree  " + "".join(cells) + "  agree"


def pair_layout() -> ComposeResult:
    """A question's two options with the items below: the question and final screens."""
    yield Static(id="study-status")
    with Vertical(id="panel"):
        yield FeatureTable(id="features")
    yield Static(id="items")
    yield Footer()


def text_layout(body: str) -> ComposeResult:
    """The status line and one framed text, `#body`: the ranking and the end."""
    yield Static(id="study-status")
    with Vertical(id="panel"):
        yield Static(id=body)
    yield Footer()


class StudyScreen(SessionScreen):
    """Shared: the session, a status line, and keys ignored right after a new prompt."""

    def __init__(self, session: LoopSession) -> None:
        super().__init__()
        self.session = session
        self.names = tuple(session.scene.feature_names)
        self.prompted_at = 0.0
        self._status = ""

    def on_mount(self) -> None:
        self.watch(self.app, "viewer_url", lambda _: self.status(self._status), init=False)

    def prompt_now(self) -> None:
        self.prompted_at = time.monotonic()

    def too_soon(self) -> bool:
        return time.monotonic() - self.prompted_at < self.shell.debounce

    def show_table(self, features_a: np.ndarray, features_b: np.ndarray) -> None:
        """Show the two options' features, and lay the table out again.

        `FeatureTable.show` skips the layout pass (the question screen fixes the table's
        height for speed). Here the table's height is `auto`, and Textual caches a widget's
        box model until *that widget* asks for a layout: without this refresh the table kept
        the one-line height it had while empty, so the first question of a screen (and the
        final pair, a new screen) showed only the header until the terminal was resized.
        """
        table = self.query_one(FeatureTable)
        table.show(self.names, features_a, features_b)
        table.refresh(layout=True)

    def status(self, text: str) -> None:
        """The status line: `text`, the viewer's address once it runs, and its network warning."""
        self._status = text
        url = self.shell.viewer_url
        where = f"  ·  3D view: [u]{url}[/u]" if url else ""
        warning = self.shell.network_warning
        self.query_one("#study-status", Static).update(
            text + where + (f"\n{warning}" if warning else ""))

    @on(LearnerFailed)
    def failed(self, message: LearnerFailed) -> None:
        self.notify(message.error, title="Could not continue", severity="error", timeout=15)
        self.after_failure()
        self.saving = None

    def after_failure(self) -> None:
        """Let the participant carry on where that is possible (`saving` says what failed)."""

"""Replay: step through an answered session read-only, question by question (← / →).

Each step is a lookup of stored data; the screen tells the app (`PairShown`), which shows the
pair in the viewer with its buttons off.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from rich.markup import escape
from textual.app import ComposeResult
from textual.binding import Binding
from textual.reactive import reactive
from textual.widgets import Footer, Static

from easyq_tui.tui.messages import PairShown
from easyq_tui.tui.screens.base import SessionScreen
from easyq_tui.tui.screens.question import answer_history, question_layout, show_network_warning
from easyq_tui.tui.text import COLOR_A, COLOR_B, percent
from easyq_tui.tui.widgets import BeliefPanel, FeatureTable, InfoHistory
from easyq_tui.tui.widgets.history import LEGEND as HISTORY_LEGEND

if TYPE_CHECKING:
    from easyq_tui.session import QueryRecord
    from easyq_tui.tui.protocols import SessionView

REPLAY_HELP = """\
[b]Replay[/b]: the answered questions of a session, one at a time, read-only.
Nothing here changes the session file; to keep answering, use
easyq run --session FILE.

  [b]←[/b] [b]→[/b]    previous / next answered question
  [b]Home[/b] [b]End[/b] first / last
  [b]r[/b]      play both trajectories again in the viewer
  [b]q[/b]      quit
  [b]?[/b]      this help

Each question shows the two options' features, the answer given and how
long it took, what the robot predicted (its chance of each answer) and the
expected information of the question (bits). "Belief after this answer"
is the robot's estimate of each feature's weight once that answer was
learned; "moved" is the change that answer made.

Press escape or ? to close."""

NO_ANSWERS = "This session has no answers yet"

ANSWER_WORDS = {"A": f"[{COLOR_A}]A[/]", "B": f"[{COLOR_B}]B[/]", "equal": "About equal"}


def record_text(record: QueryRecord) -> str:
    """What was asked and answered: the expected information, predictions and the answer."""
    if len(record.options) > 2 or record.answer is None:
        return options_record_text(record)
    probs = record.probs
    predicted = f"[{COLOR_A}]A[/] {percent(probs.get('A', 0.0))}  [{COLOR_B}]B[/] {percent(probs.get('B', 0.0))}"
    if record.weak:
        predicted += f"  equal {percent(probs.get('equal', 0.0))}"
    return (
        f"Answer: [b]{ANSWER_WORDS.get(str(record.answer), record.answer)}[/b] ({record.seconds:.1f} s) · "
        f"{record.info_gain:.2f} bits · predicted {predicted}"
    )


def options_record_text(record: QueryRecord) -> str:
    """A question of K > 2 options (or a skipped one): the answer, and each option's predicted
    chance of being the best (of each answer, for a pair)."""
    from easyq_tui.tui.widgets.options_table import LETTERS, OPTION_COLORS

    k = len(record.options)
    probs = {str(word): p for word, p in record.probs.items()}
    if k > 2:
        predicted = "  ".join(f"[{OPTION_COLORS[p]}]{LETTERS[p]}[/] {percent(probs.get(LETTERS[p], 0.0))}"
                              for p in range(k))
        what = "order" if isinstance(record.answer, tuple) and len(record.answer) > 1 else "best"
        predicted = f"chance of being best {predicted}"
    else:
        predicted = "predicted " + "  ".join(f"{w} {percent(p)}" for w, p in probs.items())
        what = "answer"
    said = (f"[b]Can't tell[/b] (skipped, {record.seconds:.1f} s)" if record.answer is None
            else f"Your {what}: [b]{escape(record.word)}[/b] ({record.seconds:.1f} s)")
    return f"{said} · {record.info_gain:.2f} bits · {predicted}"


class ReplayScreen(SessionScreen):
    """One answered question at a time and how the belief moved with its answer."""

    BINDINGS = [
        Binding("left", "step(-1)", "Previous"),
        Binding("right", "step(1)", "Next"),
        Binding("home", "go(0)", "First", show=False),
        Binding("end", "go(-1)", "Last", show=False),
        Binding("r", "app.replay_viewer", "Replay"),
        Binding("question_mark", "help", "Help", key_display="?"),
    ]

    index: reactive[int] = reactive(0, init=False, repaint=False)
    """0-based index of the record on screen."""

    def __init__(self, session: SessionView) -> None:
        """Args:
        session: An `engine.LoopSession` opened read-only.
        """
        super().__init__()
        self.session = session
        self.names = tuple(session.scene.feature_names)

    def compose(self) -> ComposeResult:
        yield from question_layout()
        yield Footer()

    def on_mount(self) -> None:
        self.query_one(FeatureTable).styles.height = len(self.names) + 1
        self.query_one("#belief").border_title = "Belief after this answer"
        self.query_one("#history").border_title = "Bits per question"
        self.query_one("#history").border_subtitle = HISTORY_LEGEND
        self.watch(self.app, "viewer_url", lambda _: self._show_status(), init=False)
        self.watch(self.app, "network_warning", lambda w: show_network_warning(self, w))
        if not self.session.records:
            self._show_empty()
            return
        self._show(0)

    def action_step(self, step: int) -> None:
        self.action_go(self.index + step)

    def action_go(self, index: int) -> None:
        n = len(self.session.records)
        if n:
            self.index = min(max(index if index >= 0 else n + index, 0), n - 1)

    def watch_index(self, index: int) -> None:
        self._show(index)

    def action_help(self) -> None:
        from easyq_tui.tui.screens.help import HelpScreen

        self.app.push_screen(HelpScreen(REPLAY_HELP))

    def _show_empty(self) -> None:
        """No answers: one message instead of empty boxes."""
        panel = self.query_one("#question-panel")
        panel.border_title = NO_ANSWERS
        self.query_one(FeatureTable).display = False
        self.query_one("#lower").display = False
        self.query_one("#prediction", Static).update(
            f"{NO_ANSWERS}: nothing to replay. Answer questions with\n"
            f"easyq run --session {escape(str(self.session.path))}\nthen replay it. (q quits.)"
        )
        self._show_status()

    def _show(self, k: int) -> None:
        """Display record `k`: a lookup of stored data, nothing recomputed."""
        record = self.session.records[k]
        i, j = record.pair
        panel = self.query_one("#question-panel")
        panel.border_title = f"Question {record.number} — A: trajectory #{i} · B: trajectory #{j}"
        n_options = len(record.options)
        if n_options > 2:
            from easyq_tui.tui.widgets.options_table import LETTERS, OptionsTable

            panel.border_title = f"Question {record.number} — trajectories " + " · ".join(
                f"{LETTERS[p]} #{index}" for p, index in enumerate(record.options))
            self.query_one(FeatureTable).display = False
            table = self.query_one(OptionsTable)
            table.display = True
            table.styles.height = len(self.names) + 1
            table.show(self.names, np.asarray(record.option_features), self.session.scene)
            self.query_one("#prediction").styles.height = "auto"  # K chances may wrap at 80
        else:
            self.query_one(FeatureTable).show(
                self.names, np.asarray(record.features_a), np.asarray(record.features_b)
            )
        self.query_one("#prediction", Static).update(record_text(record))
        previous = self.session.belief_before(k).mean
        self.query_one(BeliefPanel).show(self.names, self.session.belief_after(k), previous=previous)
        bits, costs = answer_history(self.session.records[: k + 1])
        self.query_one(InfoHistory).show(bits, costs)
        self._show_status()
        self.post_message(PairShown(int(i), int(j), f"Question {record.number}: answered {record.word}",
                                    "Replay: read-only.", weak=bool(record.weak),
                                    more=tuple(int(x) for x in record.more_options)))

    def _show_status(self) -> None:
        n = len(self.session.records)
        url = self.shell.viewer_url
        parts = [
            f"[b]Replay[/b] {self.index + 1}/{n}" if n else f"[b]Replay[/b] ({NO_ANSWERS.lower()})",
            str(self.session.path),
            f"3D view: [u]{url}[/u]" if url else "no 3D view",
        ]
        self.query_one("#status", Static).update("  ·  ".join(parts))

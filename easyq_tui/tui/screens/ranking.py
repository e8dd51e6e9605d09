"""The study's optional first step: the participant orders the features by importance."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import Static

from easyq_tui import study
from easyq_tui.tui.messages import StepDone
from easyq_tui.tui.screens.study_base import StudyScreen, text_layout
from easyq_tui.tui.workers import LEARNER, guarded

if TYPE_CHECKING:
    from easyq_tui.engine import LoopSession


class RankingScreen(StudyScreen):
    """The participant orders the features by importance (kept; not used by the learner)."""

    BINDINGS = [
        *[Binding(str(k), f"pick({k})", show=False) for k in range(1, 10)],
        Binding("backspace", "unpick", "Undo pick"),
        Binding("enter", "confirm", "Confirm"),
        Binding("s", "skip", "Skip"),
    ]

    def __init__(self, session: LoopSession) -> None:
        super().__init__(session)
        self.order: list[int] = []
        self.started = time.monotonic()

    def compose(self) -> ComposeResult:
        yield from text_layout("ranking")

    def on_mount(self) -> None:
        self.query_one("#panel").border_title = "Before we start"
        self.status("[b]Which of these matter most to you?[/b]")
        self.redraw()

    def redraw(self) -> None:
        lines = ["Press the number of the feature that matters [b]most[/b] to you, then the next",
                 "one, and so on. Backspace takes back a pick, Enter confirms, s skips this step.", ""]
        for k, name in enumerate(self.names):
            if k in self.order:
                lines.append(f"  [dim]{k + 1}. {name}[/dim]  → ranked #{self.order.index(k) + 1}")
            else:
                lines.append(f"  [b]{k + 1}[/b]. {name}")
        if self.order:
            lines += ["", "Your order: " + "  >  ".join(self.names[i] for i in self.order)]
        if len(self.order) == len(self.names):
            lines += ["", "[b]Press Enter to confirm[/b] (Backspace to change)."]
        self.query_one("#ranking", Static).update("\n".join(lines))

    def action_pick(self, k: int) -> None:
        index = k - 1
        if self.saving is None and index < len(self.names) and index not in self.order:
            self.order.append(index)
            self.redraw()

    def action_unpick(self) -> None:
        if self.saving is None and self.order:
            self.order.pop()
            self.redraw()

    def action_confirm(self) -> None:
        if self.saving is not None:
            return
        if len(self.order) != len(self.names):
            self.notify("Rank every feature first (or press s to skip).", timeout=3)
            return
        self.saving = "ranking"
        self.save_ranking(
            feature_ranking=list(self.order),
            feature_ranking_names=study.ranking_order(self.names, self.order),
            ranking_seconds=round(time.monotonic() - self.started, 3),
        )

    def action_skip(self) -> None:
        if self.saving is None:
            self.saving = "ranking"
            self.save_ranking(feature_ranking=None)

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def save_ranking(self, **values: Any) -> None:
        """Save the ranking (or that it was skipped) into the study meta; then the next step."""

        def job() -> None:
            study.update_meta(self.session, **values)
            self.post_message(StepDone())

        guarded(self, job)

    @on(StepDone)
    def saved(self, message: StepDone) -> None:
        self.saving = None

"""The study's end: the final pair (one trajectory optimised for each learned reward) rated 1-7,
then thank you.

The optimisation, the rating and finishing the session are saved in learner workers; the
screen tells the app what the viewer shows (`PairShown`, `AnswersClosed`).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import Static

from easyq_tui import study
from easyq_tui.tui.messages import AnswersClosed, FinalReady, PairShown, SessionFinished
from easyq_tui.tui.screens.study_base import (
    LIKERT_KEYS,
    PREPARING,
    STOP_REASON,
    StudyScreen,
    likert_scale,
    pair_layout,
    text_layout,
)
from easyq_tui.tui.workers import LEARNER, guarded, wait_cancellable

if TYPE_CHECKING:
    from easyq_tui.engine import LoopSession


def finish(session: LoopSession) -> None:
    """Mark the study finished (saved) unless it is; runs inside a worker."""
    if not session.finished:
        session.finish(STOP_REASON)


class FinalScreen(StudyScreen):
    """One trajectory optimised for each learned reward, as A and B; rated 1-7."""

    BINDINGS = [*[Binding(k, f"rate({k})", show=False) for k in LIKERT_KEYS],
                Binding("r", "app.replay_viewer", "Replay")]

    def __init__(self, session: LoopSession, *, evaluations: int = 400) -> None:
        """Args:
        session: The study session, every question answered.
        evaluations: Simulation budget per method of the final trajectory refinement.
        """
        super().__init__(session)
        self.evaluations = evaluations
        self.ready = False
        self.preparing = True
        """True until the final pair is on screen (keys are not taken meanwhile, and it says so)."""
        self.shown_at = 0.0

    def compose(self) -> ComposeResult:
        yield from pair_layout()

    def on_mount(self) -> None:
        self.query_one("#panel").border_title = "One last question"
        self.status("[b]Thank you: every question is answered.[/b]")
        self.query_one("#items", Static).update(f"[dim]{PREPARING}[/dim]")
        self.post_message(AnswersClosed("Preparing the final comparison…"))
        self.prepare()

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def prepare(self) -> None:
        """Optimise the final pair (or record that it is not asked in this scene, and finish)."""

        def job() -> None:
            scene = self.session.scene
            if not study.final_is_tractable(scene):
                reason = (f"trajectory optimisation over {scene.z} controls is not tractable"
                          if getattr(scene, "controllable", True)
                          else "recorded trajectories have no controls to optimise")
                study.skip_final(self.session, reason)
                finish(self.session)
                self.post_message(SessionFinished(STOP_REASON))
                return
            final = wait_cancellable(lambda: study.prepare_final(
                self.session, max_evaluations=self.evaluations))
            a, b = study.final_controls(final, "A"), study.final_controls(final, "B")
            fa, fb = scene.features(np.stack([a, b]))
            self.post_message(FinalReady(final, fa, fb))

        guarded(self, job)  # quitting abandons it: the final pair is prepared again on resume

    def after_failure(self) -> None:
        self.preparing = False
        if self.saving == "rating":  # the pair is still on screen: rate it again
            self.ready = True
            self.query_one("#items", Static).update(
                f"[b]Your rating was NOT saved[/b] (see the message).\n[b]{study.FINAL_ITEM}[/b]\n"
                f"{likert_scale()}\nPress 1 (disagree) … 7 (agree).")
            return
        self.query_one("#items", Static).update(
            "Could not prepare the final comparison: press q (everything answered is saved) "
            "and resume with --session.")

    @on(FinalReady)
    def show_final(self, message: FinalReady) -> None:
        self.preparing = False
        final = message.final
        self.show_table(message.features_a, message.features_b)
        self.query_one("#items", Static).update(
            f"Watch both trajectories, then rate:\n[b]{study.FINAL_ITEM}[/b]\n{likert_scale()}\n"
            "Press 1 (disagree) … 7 (agree)."
        )
        self.post_message(PairShown(study.final_controls(final, "A"), study.final_controls(final, "B"),
                                    "Final comparison", "Watch both, then rate them in the terminal."))
        self.ready = True
        self.shown_at = time.monotonic()
        self.prompt_now()

    def action_rate(self, k: int) -> None:
        if self.preparing:
            self.query_one("#items", Static).update(
                f"[dim]{PREPARING}[/dim]\n[b]Busy[/b]: your key {k} was not taken.")
            return
        if not self.ready or self.too_soon():
            return
        self.ready = False
        self.saving = "rating"
        self.save_rating(k, time.monotonic() - self.shown_at)

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def save_rating(self, rating: int, seconds: float) -> None:
        """Save the rating, then finish the study (both saved)."""

        def job() -> None:
            if (study.study_meta(self.session).get("final") or {}).get("rating") is None:
                study.record_final(self.session, rating, seconds)  # never over a saved rating
            finish(self.session)
            self.post_message(SessionFinished(STOP_REASON))

        guarded(self, job)

    @on(SessionFinished)
    def finished(self, message: SessionFinished) -> None:
        self.saving = None  # the app shows the end (the message bubbles on to it)


class DoneScreen(StudyScreen):
    """The end: thanks, and where the answers are."""

    def compose(self) -> ComposeResult:
        yield from text_layout("done")

    def on_mount(self) -> None:
        self.query_one("#panel").border_title = "Done"
        self.status("[b]The study is complete. Thank you![/b]")
        self.query_one("#done", Static).update(
            f"{len(self.session.records)} questions answered. Your answers are saved in\n"
            f"{self.session.path}\n\nPlease tell the experimenter you are done. (q closes.)"
        )
        self.post_message(AnswersClosed("The study is complete. Thank you!"))
        if not self.session.finished:  # rated, but quit before the study was marked finished
            self.saving = "finish"
            self.finish_study()

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def finish_study(self) -> None:
        def job() -> None:
            finish(self.session)
            self.post_message(SessionFinished(STOP_REASON))

        guarded(self, job)

    @on(SessionFinished)
    def finished(self, message: SessionFinished) -> None:
        self.saving = None
        message.stop()  # already the last screen

"""The study's questions: A or B, then "easy to choose?" (1-7), then "can you tell the difference?".

The questions come from the same workers as the run's question screen (`workers.ask_next`,
`workers.guarded`, group `LEARNER`): the answer, the items and an undo are each saved in a
worker, and the next question is chosen in the same worker after the items are saved.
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
from easyq_tui.tui.messages import (
    AnswerGiven,
    AnswerRecorded,
    AnswersClosed,
    AnswerUndone,
    ItemsRecorded,
    QuestionReady,
    QuestionShown,
    StepDone,
)
from easyq_tui.tui.screens.base import AskingScreen
from easyq_tui.tui.screens.study_base import LIKERT_KEYS, StudyScreen, likert_scale, pair_layout
from easyq_tui.tui.text import COLOR_A, COLOR_B
from easyq_tui.tui.workers import LEARNER, guarded

if TYPE_CHECKING:
    from easyq_tui.engine import LoopSession, Question
    from easyq_tui.session import QueryRecord

ASK = f"Which do you prefer?  Press [{COLOR_A}]1[/] for A or [{COLOR_B}]2[/] for B."


class StudyQuestionScreen(StudyScreen, AskingScreen["LoopSession"]):
    """A or B, then "easy to choose?" (1-7), then "can you tell the difference?" (y/n)."""

    BINDINGS = [
        *[Binding(k, f"key('{k}')", show=False) for k in LIKERT_KEYS],
        Binding("y", "key('y')", "Yes", show=False),
        Binding("n", "key('n')", "No", show=False),
        Binding("r", "app.replay_viewer", "Replay"),
        Binding("u", "undo", "Undo answer"),
    ]

    def __init__(self, session: LoopSession) -> None:
        super().__init__(session)
        self.phase = "busy"  # busy | answer | easy | distinguish
        self.busy_text = ""
        self.question: Question | None = None
        self.easy: int | None = None
        self.shown_at = time.monotonic()
        self.items_at = time.monotonic()
        self.total = session.config.limit

    def compose(self) -> ComposeResult:
        yield from pair_layout()

    def on_mount(self) -> None:
        self.query_one("#panel").border_title = "Which trajectory do you prefer?"
        if study.pending_items(self.session):
            self._show_record(self.session.records[-1])
            self._ask_easy()
        else:
            self._busy("Choosing the next question…")
            self.compute_question()

    # keys ------------------------------------------------------------------------------
    def action_key(self, key: str) -> None:
        if self.phase == "busy":
            self.query_one("#items", Static).update(
                f"[dim]{self.busy_text}[/dim]\n[b]Busy[/b]: your key {key} was not taken.")
            return
        if self.too_soon():
            return
        if self.phase == "answer" and key in ("1", "2"):
            self.give_answer("A" if key == "1" else "B")
        elif self.phase == "easy" and key in LIKERT_KEYS:
            self.easy = int(key)
            self._ask_distinguish()
        elif self.phase == "distinguish" and key in ("y", "n"):
            self._save_items(key == "y")

    def give_answer(self, answer: str) -> None:
        if self.phase != "answer":
            return
        seconds = time.monotonic() - self.shown_at
        self._busy(f"Saving your answer {answer}…", saving=f"answer {answer}")
        self.record_answer(answer, seconds)

    @on(AnswerGiven)
    def from_viewer(self, message: AnswerGiven) -> None:
        """A browser button (the app hopped it onto the loop): A or B only, as the keys."""
        if message.answer in ("A", "B") and not self.too_soon():
            self.give_answer(message.answer)

    def action_undo(self) -> None:
        if self.phase == "busy" or not self.session.records:
            return
        self._busy("Taking back the last answer…", saving="undo")
        self.undo_answer()

    # workers ---------------------------------------------------------------------------
    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def record_answer(self, answer: str, seconds: float) -> None:
        def job() -> None:
            self.post_message(AnswerRecorded(self.session.answer(answer, seconds)))

        guarded(self, job)

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def save_items(self, easy: int, distinguish: bool, seconds: float) -> None:
        def job() -> None:
            study.record_items(self.session, easy, distinguish, seconds)
            self.post_message(ItemsRecorded())
            self._post_question()

        guarded(self, job)

    # messages (display only) -----------------------------------------------------------
    @on(QuestionReady)
    def show_question(self, message: QuestionReady) -> None:
        question = message.question
        if question is None:
            self.post_message(StepDone())  # every question is answered: the final pair
            return
        self.question = question
        self.show_table(question.features_a, question.features_b)
        self.query_one("#panel").border_subtitle = f"[{COLOR_A}]1 = A[/]   [{COLOR_B}]2 = B[/]"
        self.status(f"[b]Question {question.number} of {self.total}[/b]")
        self.query_one("#items", Static).update(ASK)
        self.phase = "answer"
        self.shown_at = time.monotonic()
        self.prompt_now()
        self.post_message(QuestionShown(question, f"Question {question.number} of {self.total}",
                                        "Which do you prefer? Answer here or in the terminal.",
                                        details=False))

    @on(AnswerRecorded)
    def answer_saved(self, message: AnswerRecorded) -> None:
        self.saving = None
        self._ask_easy()

    @on(AnswerUndone)
    @on(ItemsRecorded)
    def saved(self, message: AnswerUndone | ItemsRecorded) -> None:
        self.saving = None

    def after_failure(self) -> None:
        if study.pending_items(self.session):
            self._ask_easy()
        elif self.question is not None and len(self.session.records) == self.question.number - 1:
            self.phase = "answer"  # the question on screen is still the open one: answer again
            self.query_one("#items", Static).update(
                f"[b]Your answer was NOT saved[/b] (see the message), so it is not recorded.\n{ASK}")
        else:
            self._busy("Could not continue: press q (everything is saved) and resume with --session.")

    # helpers ---------------------------------------------------------------------------
    def _busy(self, text: str, *, saving: str | None = None) -> None:
        self.phase = "busy"
        self.busy_text = text
        if saving is not None:
            self.saving = saving
        self.post_message(AnswersClosed())
        self.query_one("#items", Static).update(f"[dim]{text}[/dim]")

    def _show_record(self, record: QueryRecord) -> None:
        self.show_table(np.asarray(record.features_a), np.asarray(record.features_b))
        self.status(f"[b]Question {record.number} of {self.total}[/b]  ·  you chose {record.answer}")

    def _ask_easy(self) -> None:
        record = self.session.records[-1]
        self.status(f"[b]Question {record.number} of {self.total}[/b]  ·  you chose {record.answer}")
        self.easy = None
        self.phase = "easy"
        self.items_at = time.monotonic()
        self.query_one("#panel").border_subtitle = ""
        self.post_message(AnswersClosed("Thank you. Please answer two short questions in the terminal."))
        self.query_one("#items", Static).update(
            f"[b]{study.EASY_ITEM}[/b]\n{likert_scale()}\nPress 1 (disagree) … 7 (agree)."
        )
        self.prompt_now()

    def _ask_distinguish(self) -> None:
        self.phase = "distinguish"
        self.query_one("#items", Static).update(
            f"{study.EASY_ITEM}\n{likert_scale(self.easy)}\n\n"
            f"[b]{study.DISTINGUISH_ITEM}[/b]\nPress y for Yes or n for No."
        )
        self.prompt_now()

    def _save_items(self, distinguish: bool) -> None:
        easy = self.easy
        assert easy is not None
        self._busy("Saved. Choosing the next question…", saving="items")
        self.save_items(easy, distinguish, time.monotonic() - self.items_at)

"""The Textual screens of the user study (`easyq study`).

Order, decided by `study.next_step` from what the session file holds, so a resumed study
continues exactly where it stopped: feature ranking (optional) → question k: A or B, then the
two items (7-point "easy to choose", Yes/No "can tell the difference") → … → the final pair
(optimised for each method's learned reward, random sides) rated 1-7 → thank you.

The participant is never told which method chose a question: the screens show the question
number, the options' features and the items, nothing of the learner. Slow work (posterior
updates, choosing a pair, the final trajectory optimisation) runs in one thread worker at a
time (group "study"); workers end by posting a message and handlers only display.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from textual import on, work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.message import Message
from textual.screen import Screen
from textual.widgets import Footer, Static

from easyq_tui import study
from easyq_tui.tui.text import COLOR_A, COLOR_B
from easyq_tui.tui.widgets import FeatureTable
from easyq_tui.tui.workers import (
    Abandoned,
    install_quit_signals,
    remove_quit_signals,
    wait_cancellable,
)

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


# ---- messages (past tense; posted by workers) ---------------------------------------------


@dataclass
class StudyQuestionReady(Message):
    """The next question was chosen (None when every question is answered)."""

    question: Any


@dataclass
class StudyAnswerSaved(Message):
    """The answer to the question on screen was saved; the items come next."""

    record: Any


@dataclass
class StudyFinalReady(Message):
    """The final pair is optimised and its sides fixed (None: not asked in this scene)."""

    final: dict[str, Any] | None
    features_a: np.ndarray | None
    features_b: np.ndarray | None


@dataclass
class StudyFailed(Message):
    """A worker failed; the session file holds everything saved before it."""

    error: str


# ---- the app -----------------------------------------------------------------------------


class StudyApp(App[int]):
    """One participant's study over a `LoopSession` (mode "study").

    Args:
        session: the study session (new or resumed).
        viewer: a started `viewer.Viewer`, or None to show features only.
        ranking: whether to ask the optional feature ranking first.
        debounce: seconds during which keys are ignored after the screen asks something new,
            so a double press does not answer the next item too.
        final_evaluations: simulation budget per method of the final trajectory refinement.
    """

    TITLE = "easyq study"
    BINDINGS = [Binding("q", "quit_study", "Quit (saved)"), Binding("ctrl+c", "quit_study", show=False)]
    CSS = """
    Screen { padding: 0 1; }
    #status { height: auto; margin-bottom: 1; }
    #panel { border: round $accent; height: auto; padding: 0 1; }
    #items { height: auto; margin-top: 1; }
    .prompt { margin-top: 1; }
    """

    def __init__(self, session: Any, *, viewer: Any = None, ranking: bool = True,
                 debounce: float = 0.4, final_evaluations: int = 400) -> None:
        super().__init__()
        self.session = session
        self.viewer = viewer
        self.ranking = ranking
        self.debounce = debounce
        self.final_evaluations = final_evaluations
        self.steps: list[str] = []
        """Every step shown, in order (for tests and the log)."""
        self.errors: list[str] = []
        """Every failure shown to the participant."""

    def on_mount(self) -> None:
        install_quit_signals(lambda sig: self.exit(128 + sig))
        self.advance()

    def advance(self) -> None:
        """Show the screen of the next step the session needs."""
        step = study.next_step(self.session, ranking=self.ranking).kind
        self.steps.append(step)
        screen = {
            "ranking": RankingScreen,
            "question": StudyQuestionScreen,
            "items": StudyQuestionScreen,
            "final": FinalScreen,
            "done": DoneScreen,
        }[step](self.session)
        if len(self.screen_stack) > 1:
            self.switch_screen(screen)
        else:
            self.push_screen(screen)

    def action_quit_study(self) -> None:
        """Leave; everything answered is already in the session file."""
        self.exit(0)

    def on_unmount(self) -> None:
        remove_quit_signals()
        if self.viewer is not None:
            self.viewer.set_answer_handler(None)

    # viewer helpers: the viewer is optional and never raises into the screens
    def viewer_pair(self, a: Any, b: Any, title: str, status: str) -> None:
        if self.viewer is not None:
            self.viewer.show_pair(a, b, title=title, weak=False)
            self.viewer.set_status(status)

    def viewer_status(self, text: str) -> None:
        if self.viewer is not None:
            self.viewer.set_status(text)

    @property
    def viewer_url(self) -> str:
        return "" if self.viewer is None else str(self.viewer.url)


def pair_layout() -> ComposeResult:
    """A question's two options with the items below: the question and final screens."""
    yield Static(id="status")
    with Vertical(id="panel"):
        yield FeatureTable(id="features")
    yield Static(id="items")
    yield Footer()


class _StudyScreen(Screen[None]):
    """Shared: the session, a status line, and keys ignored right after a new prompt."""

    def __init__(self, session: Any) -> None:
        super().__init__()
        self.session = session
        self.names = tuple(session.scene.feature_names)
        self.prompted_at = 0.0

    @property
    def study_app(self) -> StudyApp:
        return self.app  # type: ignore[return-value]

    def prompt_now(self) -> None:
        self.prompted_at = time.monotonic()

    def too_soon(self) -> bool:
        return time.monotonic() - self.prompted_at < self.study_app.debounce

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
        url = self.study_app.viewer_url
        where = f"  ·  3D view: [u]{url}[/u]" if url else ""
        from easyq_tui.tui.app import network_warning

        warning = network_warning(self.study_app.viewer)
        self.query_one("#status", Static).update(text + where + (f"\n{warning}" if warning else ""))

    @on(StudyFailed)
    def failed(self, message: StudyFailed) -> None:
        self.study_app.errors.append(message.error)
        self.notify(message.error, title="Could not continue", severity="error", timeout=15)
        self.after_failure()

    def after_failure(self) -> None:
        """Let the participant carry on where that is possible."""


# ---- 1. feature ranking ------------------------------------------------------------------


class RankingScreen(_StudyScreen):
    """The participant orders the features by importance (kept; not used by the learner)."""

    BINDINGS = [
        *[Binding(str(k), f"pick({k})", show=False) for k in range(1, 10)],
        Binding("backspace", "unpick", "Undo pick"),
        Binding("enter", "confirm", "Confirm"),
        Binding("s", "skip", "Skip"),
    ]

    def __init__(self, session: Any) -> None:
        super().__init__(session)
        self.order: list[int] = []
        self.started = time.monotonic()

    def compose(self) -> ComposeResult:
        yield Static(id="status")
        with Vertical(id="panel"):
            yield Static(id="ranking")
        yield Footer()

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
        if index < len(self.names) and index not in self.order:
            self.order.append(index)
            self.redraw()

    def action_unpick(self) -> None:
        if self.order:
            self.order.pop()
            self.redraw()

    def action_confirm(self) -> None:
        if len(self.order) != len(self.names):
            self.notify("Rank every feature first (or press s to skip).", timeout=3)
            return
        study.update_meta(
            self.session,
            feature_ranking=list(self.order),
            feature_ranking_names=study.ranking_order(self.names, self.order),
            ranking_seconds=round(time.monotonic() - self.started, 3),
        )
        self.study_app.advance()

    def action_skip(self) -> None:
        study.update_meta(self.session, feature_ranking=None)
        self.study_app.advance()


# ---- 2. the questions and their two items --------------------------------------------------


class StudyQuestionScreen(_StudyScreen):
    """A or B, then "easy to choose?" (1-7), then "can you tell the difference?" (y/n)."""

    BINDINGS = [
        *[Binding(k, f"key('{k}')", show=False) for k in LIKERT_KEYS],
        Binding("y", "key('y')", "Yes", show=False),
        Binding("n", "key('n')", "No", show=False),
        Binding("r", "replay", "Replay"),
        Binding("u", "undo", "Undo answer"),
    ]

    def __init__(self, session: Any) -> None:
        super().__init__(session)
        self.phase = "busy"  # busy | answer | easy | distinguish
        self.busy_text = ""
        self.question: Any = None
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
            self.give_answer("A" if key == "1" else "B", "keyboard")
        elif self.phase == "easy" and key in LIKERT_KEYS:
            self.easy = int(key)
            self._ask_distinguish()
        elif self.phase == "distinguish" and key in ("y", "n"):
            self._save_items(key == "y")

    def give_answer(self, answer: str, source: str) -> None:
        if self.phase != "answer":
            return
        seconds = time.monotonic() - self.shown_at
        self._busy(f"Saving your answer {answer}…")
        self.record_answer(answer, seconds)

    def from_viewer(self, answer: str) -> None:
        """A browser button (hopped onto the app's loop)."""
        if answer in ("A", "B") and not self.too_soon():
            self.give_answer(answer, "viewer")

    def action_replay(self) -> None:
        if self.study_app.viewer is not None:
            self.study_app.viewer.replay()

    def action_undo(self) -> None:
        if self.phase == "busy" or not self.session.records:
            return
        self._busy("Taking back the last answer…")
        self.undo_answer()

    # workers ---------------------------------------------------------------------------
    def _guarded(self, job: Any) -> None:
        try:
            job()
        except Abandoned:
            pass  # quitting: the search is dropped, everything answered is saved
        except Exception as exc:  # noqa: BLE001 - shown to the person; the file is intact
            self.post_message(StudyFailed(str(exc) or type(exc).__name__))

    def _post_question(self) -> None:
        question = wait_cancellable(self.session.next_question)
        if question is not None and self.study_app.viewer is not None:
            a, b = self.session.rollout(question.i), self.session.rollout(question.j)
            self.study_app.viewer_pair(a, b, f"Question {question.number} of {self.total}",
                                       "Which do you prefer? Answer here or in the terminal.")
        self.post_message(StudyQuestionReady(question))

    @work(thread=True, exclusive=True, group="study", exit_on_error=False)
    def compute_question(self) -> None:
        self._guarded(self._post_question)

    @work(thread=True, exclusive=True, group="study", exit_on_error=False)
    def record_answer(self, answer: str, seconds: float) -> None:
        self._guarded(lambda: self.post_message(StudyAnswerSaved(self.session.answer(answer, seconds))))

    @work(thread=True, exclusive=True, group="study", exit_on_error=False)
    def undo_answer(self) -> None:
        def job() -> None:
            self.session.undo()
            self._post_question()

        self._guarded(job)

    @work(thread=True, exclusive=True, group="study", exit_on_error=False)
    def save_items(self, easy: int, distinguish: bool, seconds: float) -> None:
        def job() -> None:
            study.record_items(self.session, easy, distinguish, seconds)
            self._post_question()

        self._guarded(job)

    # messages (display only) -----------------------------------------------------------
    @on(StudyQuestionReady)
    def show_question(self, message: StudyQuestionReady) -> None:
        question = message.question
        if question is None:
            self.study_app.advance()
            return
        self.question = question
        self.show_table(question.features_a, question.features_b)
        self.query_one("#panel").border_subtitle = f"[{COLOR_A}]1 = A[/]   [{COLOR_B}]2 = B[/]"
        self.status(f"[b]Question {question.number} of {self.total}[/b]")
        self.query_one("#items", Static).update(
            f"Which do you prefer?  Press [{COLOR_A}]1[/] for A or [{COLOR_B}]2[/] for B."
        )
        self.phase = "answer"
        self.shown_at = time.monotonic()
        self.prompt_now()
        if self.study_app.viewer is not None:
            self.study_app.viewer.set_answer_handler(
                lambda a: self.app.call_from_thread(self.from_viewer, a)
            )

    @on(StudyAnswerSaved)
    def answer_saved(self, message: StudyAnswerSaved) -> None:
        self._ask_easy()

    def after_failure(self) -> None:
        if study.pending_items(self.session):
            self._ask_easy()
        elif self.question is not None and len(self.session.records) == self.question.number - 1:
            self.phase = "answer"  # the question on screen is still the open one: answer again
            self.query_one("#items", Static).update(
                "[b]Your answer was NOT saved[/b] (see the message), so it is not recorded.\n"
                f"Which do you prefer?  Press [{COLOR_A}]1[/] for A or [{COLOR_B}]2[/] for B.")
        else:
            self._busy("Could not continue: press q (everything is saved) and resume with --session.")

    # helpers ---------------------------------------------------------------------------
    def _busy(self, text: str) -> None:
        self.phase = "busy"
        self.busy_text = text
        if self.study_app.viewer is not None:
            self.study_app.viewer.set_answer_handler(None)
        self.query_one("#items", Static).update(f"[dim]{text}[/dim]")

    def _show_record(self, record: Any) -> None:
        self.show_table(np.asarray(record.features_a), np.asarray(record.features_b))
        self.status(f"[b]Question {record.number} of {self.total}[/b]  ·  you chose {record.answer}")

    def _ask_easy(self) -> None:
        record = self.session.records[-1]
        self.status(f"[b]Question {record.number} of {self.total}[/b]  ·  you chose {record.answer}")
        self.easy = None
        self.phase = "easy"
        self.items_at = time.monotonic()
        self.query_one("#panel").border_subtitle = ""
        self.study_app.viewer_status("Thank you. Please answer two short questions in the terminal.")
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
        self._busy("Saved. Choosing the next question…")
        self.save_items(easy, distinguish, time.monotonic() - self.items_at)


# ---- 3. the final pair -------------------------------------------------------------------


class FinalScreen(_StudyScreen):
    """One trajectory optimised for each learned reward, as A and B; rated 1-7."""

    BINDINGS = [*[Binding(k, f"rate({k})", show=False) for k in LIKERT_KEYS],
                Binding("r", "replay", "Replay")]

    def __init__(self, session: Any) -> None:
        super().__init__(session)
        self.ready = False
        self.preparing = True
        """True until the final pair is on screen (keys are not taken meanwhile, and it says so)."""
        self.shown_at = time.monotonic()

    def compose(self) -> ComposeResult:
        yield from pair_layout()

    def on_mount(self) -> None:
        self.query_one("#panel").border_title = "One last question"
        self.status("[b]Thank you: every question is answered.[/b]")
        self.query_one("#items", Static).update(f"[dim]{PREPARING}[/dim]")
        self.study_app.viewer_status("Preparing the final comparison…")
        self.prepare()

    @work(thread=True, exclusive=True, group="study", exit_on_error=False)
    def prepare(self) -> None:
        try:
            scene = self.session.scene
            if not study.final_is_tractable(scene):
                study.skip_final(self.session, f"trajectory optimisation over {scene.z} controls "
                                               "is not tractable" if getattr(scene, "controllable", True)
                                 else "recorded trajectories have no controls to optimise")
                self.post_message(StudyFinalReady(None, None, None))
                return
            final = wait_cancellable(lambda: study.prepare_final(
                self.session, max_evaluations=self.study_app.final_evaluations))
            a, b = study.final_controls(final, "A"), study.final_controls(final, "B")
            if self.study_app.viewer is not None:
                self.study_app.viewer_pair(scene.rollout(a), scene.rollout(b), "Final comparison",
                                           "Watch both, then rate them in the terminal.")
            fa, fb = scene.features(np.stack([a, b]))
            self.post_message(StudyFinalReady(final, fa, fb))
        except Abandoned:
            pass  # quitting: the final pair is prepared again on resume
        except Exception as exc:  # noqa: BLE001
            self.post_message(StudyFailed(str(exc) or type(exc).__name__))

    def after_failure(self) -> None:
        self.preparing = False
        self.query_one("#items", Static).update(
            "Could not prepare the final comparison: press q (everything answered is saved) "
            "and resume with --session.")

    @on(StudyFinalReady)
    def show_final(self, message: StudyFinalReady) -> None:
        self.preparing = False
        if message.final is None:
            self.finish()
            return
        self.show_table(message.features_a, message.features_b)
        self.query_one("#items", Static).update(
            f"Watch both trajectories, then rate:\n[b]{study.FINAL_ITEM}[/b]\n{likert_scale()}\n"
            "Press 1 (disagree) … 7 (agree)."
        )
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
        study.record_final(self.session, k, time.monotonic() - self.shown_at)
        self.finish()

    def action_replay(self) -> None:
        if self.study_app.viewer is not None:
            self.study_app.viewer.replay()

    def finish(self) -> None:
        if not self.session.finished:
            self.session.finish(STOP_REASON)
        self.study_app.advance()


# ---- 4. done -------------------------------------------------------------------------------


class DoneScreen(_StudyScreen):
    """The end: thanks, and where the answers are."""

    def compose(self) -> ComposeResult:
        yield Static(id="status")
        with Vertical(id="panel"):
            yield Static(id="done")
        yield Footer()

    def on_mount(self) -> None:
        if not self.session.finished:
            self.session.finish(STOP_REASON)
        self.query_one("#panel").border_title = "Done"
        self.status("[b]The study is complete. Thank you![/b]")
        self.query_one("#done", Static).update(
            f"{len(self.session.records)} questions answered. Your answers are saved in\n"
            f"{self.session.path}\n\nPlease tell the experimenter you are done. (q closes.)"
        )
        self.study_app.viewer_status("The study is complete. Thank you!")
        if self.study_app.viewer is not None:
            self.study_app.viewer.set_answer_handler(None)

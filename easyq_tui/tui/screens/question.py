"""The question screen: A or B (or About Equal), what differs, what the robot believes.

The learner's work (posterior update, choosing the next pair) runs in one thread worker at a
time (`workers.LEARNER`); it ends by posting `QuestionReady`. Answer keys are not taken while a
question is being computed, so every answer belongs to the question the person saw; the screen
says so when a key was not taken.

Quitting never waits for a search (the choice of the next question): only for a save in
progress. The search itself runs in a daemon thread that the worker waits for in short
slices, so a cancelled worker (on quit) returns at once and the search is abandoned
(`wait_cancellable`). The screen tells the app what it shows (`QuestionShown`) and when the
session is over (`SessionFinished`); the app shows it in the viewer and switches screens.
Questions of K > 2 options and "can't tell" are answered by `options_answer.OptionsAnswering`,
which this screen mixes in; a little over 400 lines with its bindings and messages.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from rich.markup import escape
from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.reactive import reactive
from textual.screen import Screen
from textual.timer import Timer
from textual.widgets import Footer, Static

from easyq_tui.tui import feedback
from easyq_tui.tui.messages import (
    AnswerGiven,
    AnswerRecorded,
    AnswerUndone,
    LearnerFailed,
    QuestionReady,
    QuestionShown,
    SessionFinished,
)
from easyq_tui.tui.screens.options_answer import (
    SKIP_WORDS,
    OptionsAnswering,
    mode_words,
    options_keys,
    options_prediction,
    skip_words,
)
from easyq_tui.tui.text import COLOR_A, COLOR_B, percent
from easyq_tui.tui.widgets import BeliefPanel, FeatureTable, InfoHistory, StoppingPanel
from easyq_tui.tui.widgets.history import LEGEND as HISTORY_LEGEND
from easyq_tui.tui.widgets.options_table import OptionsTable, RankingLine
from easyq_tui.tui.workers import LEARNER, ask_next, guarded

if TYPE_CHECKING:
    from easyq_tui.engine import Question
    from easyq_tui.session import QueryRecord
    from easyq_tui.tui.protocols import SessionView

STOP_REASON_THEOREM = "the best question was no longer worth its cost (Theorem 3)"
STOP_REASON_PERSON = "you chose to finish"
STOP_REASON_ALL_ASKED = "every question of this session was asked"

KEY_WORDS = {"A": "1", "B": "2", "C": "3", "D": "4", "equal": "="}
"""The key that gives each answer (for "your key … was not taken")."""

STRICT_NO_EQUAL = "About Equal is not offered in strict questions: press 1 for A or 2 for B."


METHOD_WORDS = {
    "information": "information gain",
    "volume": "volume removal",
    "random": "random questions",
}


def prediction_text(question: Question) -> str:
    """The expected information of a question and the predicted chance of each answer."""
    if question.choices > 2:
        return options_prediction(question)
    probs = question.probs
    parts = [f"[{COLOR_A}]A[/] {percent(probs.get('A', 0.0))}", f"[{COLOR_B}]B[/] {percent(probs.get('B', 0.0))}"]
    if question.weak:
        parts.append(f"equal {percent(probs.get('equal', 0.0))}")
    return f"Expected information [b]{question.info_gain:.2f} bits[/b] · chance {'  '.join(parts)}"


def question_title(question: Question) -> str:
    """The question panel's title: its number (and place in its batch) and its two options."""
    if question.batch is None:
        return f"Question {question.number} — A: trajectory #{question.i} · B: trajectory #{question.j}"
    return (f"Question {question.number}, {question.batch.text()} — A: #{question.i} · "
            f"B: #{question.j}")


def answer_history(records: Sequence[QueryRecord]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(bits, costs) of each answered question, from the session's records."""
    return (
        tuple(float(r.info_gain) for r in records),
        tuple(float(r.cost) for r in records),
    )


FIRST_QUESTION = "Choosing the first question…"
LOOKAHEAD_AFTER = 0.2
"""Seconds after a question is shown before the session computes ahead (`look_ahead`)."""
BUSY_AFTER = 0.1
"""Seconds a busy line ("Saving your answer…") waits before it is drawn: an answer whose next
question is ready (the lookahead's) then asks for no frame of its own before the question's
(Pilot, Driver, pool 1000, weak, load ~3: 83 -> 22 ms from key to the question's
`call_after_refresh`; in a real terminal the gain is small: benchmarks/README.md)."""
BELIEF_AFTER = 0.02
"""Seconds after a question before its belief panel and plot of bits update: after the
question's frame (Textual draws at most every 1/60 s), so the question, which the person waits
for, is drawn without their ~30 ms of rendering (benchmarks/README.md)."""
COMPILING = "(the first run on this machine compiles the search: ~10 s, once)"


class SearchProgress:
    """The session's search_progress while this screen asks: hands (done, total) to the screen
    from the search's thread, for searches that last (from SHOW_AFTER s), at most every EVERY s."""

    SHOW_AFTER = 0.3
    EVERY = 0.25

    def __init__(self, screen: QuestionScreen) -> None:
        self.screen = screen
        self.started = self.shown = 0.0
        self.last_done = -1

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if done <= self.last_done or self.last_done < 0:  # a new search began
            self.started, self.shown = now, 0.0
        self.last_done = done if done < total else -1
        if now - self.started < self.SHOW_AFTER or now - self.shown < self.EVERY or done >= total:
            return
        self.shown = now
        try:
            self.screen.app.call_from_thread(self.screen.show_search_progress, done, total)
        except RuntimeError:
            pass  # the app is closing (or this is its own thread: nothing to show then)


def show_network_warning(screen: Screen[None], warning: str | None) -> None:
    """Show (or hide) the persistent "visible on the network" line of `question_layout`."""
    line = screen.query_one("#network", Static)
    line.display = bool(warning)
    line.update(warning or "")


def question_layout() -> ComposeResult:
    """The status line, the A/B table with the prediction, the belief and the history.

    Shared by the question screen and the replay screen, which show the same things.
    """
    yield Static(id="network")
    yield Static(id="status")
    with Vertical(id="question-panel"):
        yield FeatureTable(id="features")
        yield OptionsTable(id="options")  # questions of K > 2 options (hidden for pairs)
        yield RankingLine(id="ranking")
        yield Static(id="prediction")
    with Horizontal(id="lower"):
        yield BeliefPanel(id="belief")
        yield InfoHistory(id="history")


def viewer_keys(weak: bool, choices: int = 2, ranking: bool = False) -> str:
    """The viewer's status line while a question is open."""
    keys = "1 = A, 2 = B, = about equal" if weak else "1 = A, 2 = B"
    if choices > 2:
        keys = ", ".join(f"{n + 1} = {'ABCD'[n]}" for n in range(choices))
        if ranking:
            return f"Put the options in order: in the terminal, most preferred first ({keys})."
    return f"Answer with the buttons, or in the terminal ({keys})."


class QuestionScreen(OptionsAnswering):
    """Asks one question at a time and sends the answers to the `LoopSession`."""

    BINDINGS = [
        Binding("1", "answer('A')", "A"),
        Binding("2", "answer('B')", "B"),
        Binding("equals_sign", "answer('equal')", "About equal", key_display="="),
        Binding("0", "answer('equal')", "About equal", show=False),
        # Strict sessions: the same keys say why they do nothing (checked after the two above).
        Binding("equals_sign", "equal_not_offered", show=False),
        Binding("0", "equal_not_offered", show=False),
        # Questions of K > 2 options (`OptionsAnswering`), and "can't tell" in every mode.
        Binding("3", "answer('C')", "C", show=False),
        Binding("4", "answer('D')", "D", show=False),
        Binding("backspace", "ranking_back", "Take back", show=False),
        Binding("enter", "ranking_submit", "Submit order", show=False),
        Binding("x", "skip", "Can't tell", show=False),  # the panel says so
        Binding("r", "app.replay_viewer", "Replay"),
        Binding("u", "undo", "Undo"),
        Binding("s", "finish", "Finish"),
        Binding("question_mark", "help", "Help", key_display="?"),
    ]

    busy: reactive[bool] = reactive(True, repaint=False)
    """True while the learner computes; answer keys are not taken then. Neither a repaint nor a
    bindings reactive: repainting the whole screen, or recomposing the footer, on each change
    cost 50-60 ms of every answer's latency."""

    def __init__(self, session: SessionView) -> None:
        """Args:
        session: The `engine.LoopSession` to ask for.
        """
        super().__init__()
        self.session = session
        self.question: Question | None = None
        """The question on screen, None while none is shown."""
        self.shown_at = time.monotonic()
        self.names = tuple(session.scene.feature_names)
        self.busy_text = ""
        """What the screen is doing while busy (kept for the "key not taken" line)."""
        self._busy_draw: Timer | None = None
        self.belief_draw: Timer | None = None
        """The shown question's belief and plot, pending until its frame is drawn (BELIEF_AFTER)."""

    def compose(self) -> ComposeResult:
        yield from question_layout()
        yield StoppingPanel(id="stopping")
        yield Footer()

    def on_mount(self) -> None:
        # Fixed heights: a new question then redraws without a layout pass.
        self.query_one(FeatureTable).styles.height = len(self.names) + 1
        self.query_one("#belief").border_title = "What the robot thinks you want"
        self.query_one("#history").border_title = "Bits per question"
        self.query_one("#history").border_subtitle = HISTORY_LEGEND
        self.watch(self.app, "viewer_url", lambda _: self._show_status(), init=False)
        self.watch(self.app, "network_warning", lambda w: show_network_warning(self, w))
        feedback.mount(self)
        self.session.search_progress = SearchProgress(self)
        self._show_status()
        self._set_busy(FIRST_QUESTION, now=True)
        self.compute_question()
        self._say_if_compiling()

    @work(thread=True, group="compile-note", exit_on_error=False)
    def _say_if_compiling(self) -> None:
        """A fresh install's first search compiles its kernels (6-9 s measured): say so, so
        the empty panel isn't a mystery. Off the UI thread: it imports numba (~0.5 s)."""
        from easyq_tui.acquisition import search_compiled

        if search_compiled(bool(self.session.config.weak)) is False:
            self.app.call_from_thread(self._note_compiling)

    def _note_compiling(self) -> None:
        if self.busy and self.busy_text == FIRST_QUESTION:
            self._set_busy(f"{FIRST_QUESTION} {COMPILING}", now=True)

    def on_unmount(self) -> None:
        self.session.search_progress = None

    def show_search_progress(self, done: int, total: int) -> None:
        """How far the pool search for the next question is (only while it is running)."""
        if self.busy and 0 < done < total:
            if self._busy_draw is not None:
                self._draw_busy()
            self.query_one("#question-panel").border_subtitle = (
                f"{self.busy_text} {100 * done / total:.0f}% of {total:,} pairs searched")

    # ---- keys ---------------------------------------------------------------------------

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """Hide About Equal in a strict session; its keys then explain themselves."""
        if action == "answer" and parameters == ("equal",):
            return bool(self.session.config.weak)
        if action == "equal_not_offered":
            return not self.session.config.weak
        if action == "answer" and parameters in (("C",), ("D",)):
            return "ABCD".index(str(parameters[0])) < self.session.config.choices
        if action in ("ranking_back", "ranking_submit"):
            return bool(self.session.config.ranking)
        return True

    def action_equal_not_offered(self) -> None:
        """`=` or `0` in a strict session: say why nothing happens."""
        self.notify(STRICT_NO_EQUAL, timeout=4)

    def action_answer(self, answer: str) -> None:
        """A key answered the question on screen."""
        self.post_message(AnswerGiven(answer))

    def action_undo(self) -> None:
        """Take back the last answer and ask its question again."""
        if self.busy:
            self._not_taken("your key u was")
            return
        if not self.session.records:
            self.notify("Nothing to undo yet.", timeout=3)
            return
        self._set_busy("Undoing the last answer…", saving="undo")
        self.undo_answer()

    def action_finish(self) -> None:
        """Stop asking and show what the robot learned."""
        if self.busy:
            self._not_taken("your key s was")
            return
        worth = self.question is None or self.question.worth_asking
        self._set_busy("Finishing…", saving="finish")
        self.finish_session(STOP_REASON_PERSON if worth else STOP_REASON_THEOREM)

    def action_help(self) -> None:
        from easyq_tui.tui.screens.help import HelpScreen

        self.app.push_screen(HelpScreen())

    # ---- workers (the only place the learner runs) --------------------------------------

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def record_answer(self, answer: str, seconds: float) -> None:
        """Update the posterior with an answer (saved by the session), then choose the next."""

        def job() -> None:
            record = self.session.answer(answer, seconds)  # a pair's word
            record = feedback.judge_answer(self.session, record)
            if self.session.question_ready:
                # The lookahead's question: the saved answer and it in one message, so one
                # frame (two cost ~20 ms of the key-to-question latency: benchmarks/README.md).
                self.post_message(ask_next(self.session, saved=record))
                return
            self.post_message(AnswerRecorded(record))
            self._post_question()

        guarded(self, job)

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def finish_session(self, reason: str) -> None:
        """Mark the session finished (saved)."""

        def job() -> None:
            self.session.finish(reason)
            self.post_message(SessionFinished(reason))

        guarded(self, job)

    # ---- messages (display only) ---------------------------------------------------------

    @on(AnswerGiven)
    def send_answer(self, message: AnswerGiven) -> None:
        """Hand a valid answer to the learner; say so when it is not taken (busy, not offered)."""
        question = self.question
        given = (f"your key {KEY_WORDS.get(message.answer, message.answer)} was"
                 if message.source == "keyboard" else f"your click on {message.answer} was")
        if self.busy:
            self._not_taken(given)
            return
        if question is None:
            self.notify(f"No question is open: {given} not taken.", timeout=4)
            return
        if message.answer == "equal" and not question.weak:
            self.notify(STRICT_NO_EQUAL, timeout=4)
            return
        if question.choices > 2:
            self._option_given(message.answer, given)
            return
        seconds = time.monotonic() - self.shown_at
        self._set_busy(f"Saving your answer {message.answer}…", saving=f"answer {message.answer}")
        self.record_answer(message.answer, seconds)

    @on(QuestionReady)
    def show_question(self, message: QuestionReady) -> None:
        """Display the question the learner chose (or move on to the finish screen)."""
        question = message.question
        self._cancel_busy_draw()
        if message.saved is not None:
            self._answer_saved(message.saved)
        if question is None:
            if self.session.finished:
                self.post_message(SessionFinished(self.session.stop_reason or ""))
            else:  # every question this session may ask was answered
                self._set_busy("Finishing…")
                self.finish_session(STOP_REASON_ALL_ASKED)
            return
        self.question = question
        panel = self.query_one("#question-panel")
        panel.border_title = question_title(question)
        self._show_question_keys(question)
        if question.choices > 2:
            panel.border_title = f"Question {question.number} — trajectories " + " · ".join(
                f"{letter} #{index}"
                for letter, index in zip(question.letters, question.options, strict=True))
            self._show_options(question)
        else:
            self.query_one(FeatureTable).show(self.names, question.features_a,
                                              question.features_b)
        self.query_one("#prediction", Static).update(prediction_text(question), layout=False)
        if self.belief_draw is not None:
            self.belief_draw.stop()  # its question's belief is superseded by this one's
        self.belief_draw = self.set_timer(BELIEF_AFTER, lambda: self._show_belief(message))
        self.query_one(StoppingPanel).show(
            question.info_gain, question.cost, question.stop_value, question.worth_asking
        )
        self.query_one(StoppingPanel).remove_class("failed")
        feedback.question_shown(self, question, message.belief, self.session.records,
                                self.session.config.limit, self.names)
        self.busy = False
        self._show_status()
        self.post_message(QuestionShown(question, f"Question {question.number}: which do you prefer?",
                                        feedback.viewer_status(
                                            self, viewer_keys(question.weak, question.choices,
                                                              question.ranking))))
        self.shown_at = time.monotonic()
        # Once this question and the viewer's are drawn: the branches' searches would take
        # the cores from drawing them (measured: 405 ms from key to question instead of 257).
        self.set_timer(LOOKAHEAD_AFTER, self.session.look_ahead)

    def _show_belief(self, message: QuestionReady) -> None:
        """The belief and the plot of bits, drawn in the frame after the question's (until
        then the panel shows the belief before the answer, titled with its answer count)."""
        self.belief_draw = None
        question = message.question
        self.query_one(BeliefPanel).show(self.names, message.belief)
        n = message.belief.n_answers
        self.query_one("#belief").border_subtitle = (
            f"after {n} answer{'s' if n != 1 else ''}" if n else "prior: no answers yet"
        ) + (", updated once per batch" if question is not None and question.batch is not None
             else "")
        self.query_one(InfoHistory).show(message.history, message.costs)

    @on(AnswerRecorded)
    def answer_saved(self, message: AnswerRecorded) -> None:
        """The answer is on disk: say so (the next question follows from the same worker)."""
        self._answer_saved(message.record)
        place = self.question.batch if self.question is not None else None
        following = ("Next: the batch's next question (no update until its last answer)"
                     if place is not None and not place.last else "Choosing the next question")
        self._set_busy(f"Saved {_said(message.record)}. {following}…")
        feedback.choosing_next(self, self.session.records)
        self._show_status()

    @on(AnswerUndone)
    def answer_undone(self, message: AnswerUndone) -> None:
        self.saving = None
        feedback.answer_undone(self)
        if message.record is not None:
            self.notify(f"Took back answer {message.record.number} ({_said(message.record)}).",
                        timeout=3)

    @on(SessionFinished)
    def session_finished(self, message: SessionFinished) -> None:
        """Saved; the app puts the finish screen up (the message bubbles on to it)."""
        self.saving = None

    @on(LearnerFailed)
    def learner_failed(self, message: LearnerFailed) -> None:
        """Say what failed and what is saved; the file holds every answer up to the last saved."""
        saving, self.saving = self.saving, None
        self.busy = False
        self._cancel_busy_draw()
        if saving is not None and self.question is not None:
            # The engine raises before it keeps anything: the question on screen is still open.
            what = {"undo": "The undo was NOT saved: your last answer stays recorded.",
                    "finish": "Finishing was NOT saved: the session stays open."}.get(
                saving, f"Your {saving} was NOT saved, so it is not recorded: answer again.")
            self._show_question_keys(self.question)
            self._stopping_line(f"[b]Could not save.[/b] {what}\n{escape(message.error)}",
                                failed=True)
        else:
            # Saved, but choosing the next question failed: the old question is answered.
            self.question = None
            self.query_one("#question-panel").border_subtitle = "no question open"
            self._stopping_line("[b]Could not choose the next question.[/b] Every answer given "
                                f"is saved; press q and resume with --session.\n{escape(message.error)}",
                                failed=True)
        self._show_status()
        self.notify(message.error, title="Could not continue", severity="error", timeout=10)

    # ---- helpers -----------------------------------------------------------------------

    def _answer_saved(self, record: QueryRecord) -> None:
        self.saving = None
        feedback.answer_saved(self, record)

    def _set_busy(self, text: str, *, saving: str | None = None, now: bool = False) -> None:
        """Busy at once (keys are not taken); the words are drawn after BUSY_AFTER s, or `now`.

        Words, not a spinner or a tint: an animation would take the CPU from the learner's
        worker, and restyling the panel twice per answer cost ~10 ms of the latency.
        """
        self.busy = True
        if saving is not None:
            self.saving = saving
        self.busy_text = text
        self._cancel_busy_draw()
        if now:
            self._draw_busy()
        else:
            self._busy_draw = self.set_timer(BUSY_AFTER, self._draw_busy)

    def _draw_busy(self) -> None:
        self._busy_draw = None
        if self.busy:
            self.query_one("#question-panel").border_subtitle = self.busy_text
            self._stopping_line(self.busy_text)

    def _cancel_busy_draw(self) -> None:
        if self._busy_draw is not None:
            self._busy_draw.stop()
            self._busy_draw = None

    def _not_taken(self, given: str) -> None:
        """A key (or click) came while busy: it is dropped, and the screen says so."""
        self._cancel_busy_draw()
        self.query_one("#question-panel").border_subtitle = self.busy_text
        self._stopping_line(f"{self.busy_text}\n[b]Busy[/b]: {given} not taken — "
                            "wait for the next question.")

    def _stopping_line(self, text: str, *, failed: bool = False) -> None:
        """The one place that writes a plain line into the stopping panel (besides `show`).

        Both run on the event loop, and a frame draws whole lines, so one frame cannot splice
        two texts. The spliced line once seen in tmux ("Worth asking. Theing the next
        question…": the verdict's first 17 cells over the busy text's rest) is the pane read
        mid-frame: tmux 3.3 has no synchronized output (DEC mode 2026, which Textual uses when
        a terminal offers it), so `capture-pane` can read the grid between two chunks of one
        frame's bytes. 4,600 captures taken during 300 answers showed no such line.
        """
        panel = self.query_one(StoppingPanel)
        panel.clear(Text.from_markup(text))
        panel.set_class(failed, "failed")

    def _show_question_keys(self, question: Question) -> None:
        if question.choices > 2:
            self.query_one("#question-panel").border_subtitle = options_keys(question)
            self.partial = []  # a ranking is typed anew (after a failed save too)
            if question.ranking:
                self.query_one(RankingLine).show(self.partial, question.choices)
            return
        self.query_one("#question-panel").border_subtitle = (
            "1 = A   2 = B" + ("   = About equal" if question.weak else "") + "   x = can't tell")

    def _show_status(self) -> None:
        """One line, most important first: the viewer's address survives a narrow terminal."""
        config = self.session.config
        url = self.shell.viewer_url
        weak = self.question.weak if self.question is not None else config.query_type == "weak"
        method = self.question.method if self.question is not None else config.methods[0]
        skips = sum(1 for r in self.session.records if r.answer is None)
        parts = [
            f"[b]easyq[/b] {self.session.scene.name}",  # a plug-in's locator is a long path
            f"3D view: [u]{url}[/u]" if url else _no_view(self.session.scene),
            f"{len(self.session.records)} saved" + (f" ({skip_words(skips)})" if skips else ""),
            mode_words(config.choices, config.ranking, weak),
            METHOD_WORDS.get(method, method),
        ]
        self.query_one("#status", Static).update("  ·  ".join(parts), layout=False)


def _said(record: QueryRecord) -> str:
    """An answer as the screen says it ("B", "C > A > B", "can't tell")."""
    return SKIP_WORDS if record.answer is None else record.word


def _no_view(scene: object) -> str:
    """"no 3D view", with the reason when the scene has none to show (recorded, no model)."""
    why = getattr(scene, "view_unavailable", None)
    return f"no 3D view ({escape(why)})" if why else "no 3D view"

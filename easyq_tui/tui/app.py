"""The easyq Textual app: one session, its screens and (optionally) the 3D viewer.

One app serves `easyq run` (questions, then the finish screen), `easyq replay` and
`easyq study` (ranking, questions with their items, the final pair, thank you). The app owns
the viewer and the order of the screens; the screens own the learner workers. A screen never
calls the app: it posts messages that bubble up to it — what it shows (`QuestionShown`,
`PairShown`, `BestShown`, `AnswersClosed`), that its part is over (`SessionFinished`,
`StepDone`) — and reads the app's state through `protocols.AppView`. The TUI and the viewer
never call each other directly: the app drives the `Viewer` facade from its own thread
(`ViewerLink`) and hops the viewer's button clicks onto the event loop.
"""

from __future__ import annotations

import asyncio
import os
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from textual import on
from textual.app import App
from textual.binding import Binding
from textual.reactive import reactive

from easyq_tui.explain import focus_feature, option_spread
from easyq_tui.tui.messages import (
    AnswerGiven,
    AnswersClosed,
    BestShown,
    LearnerFailed,
    PairShown,
    QuestionShown,
    SessionFinished,
    StepDone,
    ViewerFailed,
    ViewerStarted,
)
from easyq_tui.tui.screens.base import SessionScreen
from easyq_tui.tui.screens.finish import FinishScreen
from easyq_tui.tui.screens.question import QuestionScreen
from easyq_tui.tui.screens.replay import ReplayScreen
from easyq_tui.tui.viewer_link import ViewerLink
from easyq_tui.tui.workers import LEARNER, install_quit_signals, remove_quit_signals

if TYPE_CHECKING:
    from easyq_tui.engine import LoopSession, Question
    from easyq_tui.rollout import Rollout
    from easyq_tui.session.records import ProbWord
    from easyq_tui.tui.protocols import SessionView, ViewerFacade
    from easyq_tui.vocab import AnswerWord


EXIT_STUCK_S = 5.0
"""Seconds a signal's quit may take before the process ends without it (`_exit_if_stuck`)."""


@dataclass(frozen=True)
class StudyPlan:
    """What `easyq study` adds to a session: its steps come from `study.next_step`."""

    session: LoopSession
    """The study session (mode "study"); the `easyq_tui.study` functions are typed on it."""
    ranking: bool = True
    """Whether the optional feature ranking is asked first."""
    final_evaluations: int = 400
    """Simulation budget per method of the final trajectory refinement."""


class EasyqApp(App[int]):
    """Asks questions (or replays them, or runs the study) for one session; every answer is
    saved as it is given."""

    CSS_PATH = "app.tcss"
    TITLE = "easyq"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [
        Binding("q", "quit", "Quit (saved)"),
        Binding("ctrl+c", "quit", "Quit", show=False, priority=True),
    ]

    viewer_url: reactive[str | None] = reactive(None, repaint=False)
    """The 3D viewer's address once it runs, exactly as the viewer gives it."""

    network_warning: reactive[str | None] = reactive(None, repaint=False)
    """Set when the viewer listens on an address other machines can reach (`--host`)."""

    def __init__(self, session: SessionView | None, *, viewer: ViewerFacade | None = None,
                 replay: bool = False, study: StudyPlan | None = None,
                 debounce: float = 0.0) -> None:
        """Args:
        session: The open `engine.LoopSession` (read-only for replay); None only in the
            snapshot harness, which pushes its own screens.
        viewer: A `viewer.Viewer` (started or not; the app starts it), or None for no 3D view.
        replay: Step through the answered questions instead of asking.
        study: Run the user study over `study.session` (then `session` is the same object).
        debounce: Seconds during which the study's screens ignore keys after a new prompt,
            so a double press does not answer the next item too.
        """
        super().__init__()
        self.session = session
        self.viewer = viewer
        self.replay_mode = replay
        self.study = study
        self.debounce = debounce
        if study is not None:
            self.title = "easyq study"
        self.link: ViewerLink | None = None
        self.steps: list[str] = []
        """The study's steps shown, in order (for tests and the log)."""
        self.errors: list[str] = []
        """Every failure of a worker shown to the person."""

    @property
    def has_viewer(self) -> bool:
        return self.viewer is not None

    def on_mount(self) -> None:
        install_quit_signals(self._on_signal)
        if self.session is None:
            return
        if self.viewer is not None:
            self.link = ViewerLink(self)
            self.link.call(self._start_viewer)
        if self.study is not None:
            self.advance()
        elif self.replay_mode:
            self.push_screen(ReplayScreen(self.session))
        elif self.session.finished:
            self.push_screen(FinishScreen(self.session))
        else:
            self.push_screen(QuestionScreen(self.session))

    def on_unmount(self) -> None:
        remove_quit_signals()
        if self.link is not None:
            self.link.close()
        if self.viewer is not None:
            try:
                self.viewer.stop()
            except Exception:  # noqa: BLE001 - shutting down; nothing to save here
                pass

    async def action_quit(self) -> None:
        """Quit at once, or once an answer being saved is on disk; the session resumes from the file.

        A search for the next question is not waited for (it can take minutes on a large
        pool): the exit cancels its worker, which abandons the search (`wait_cancellable`).
        """
        await self._quit(0)

    async def _quit(self, code: int) -> None:
        screen = self.screen
        running = [w for w in self.workers if w.group == LEARNER and w.is_running]
        if running and isinstance(screen, SessionScreen) and screen.saving is not None:
            self.notify("Saving…", timeout=2)
            for _ in range(200):  # a save is milliseconds; the posterior update before it too
                if screen.saving is None or not any(w.is_running for w in running):
                    break
                await asyncio.sleep(0.01)
        if code > 128:  # a signal's
            threading.Thread(target=self._exit_if_stuck, args=(code,), name="easyq-exit",
                             daemon=True).start()
        self.exit(code)

    def _on_signal(self, sig: int) -> None:
        """SIGTERM / SIGHUP: quit as `q` does (the terminal is restored), exit code 128 + sig."""
        self.run_worker(self._quit(128 + int(sig)), group="quit", exclusive=True)

    def _exit_if_stuck(self, code: int) -> None:
        """End the process if quitting has not, EXIT_STUCK_S after a signal asked it to.

        When the terminal itself is gone (its tmux server killed, an ssh connection dropped:
        SIGHUP), Textual's shutdown blocks for ever writing the terminal's restore to it, and
        the process stayed, with its threads (seen: a dozen left by a benchmark). Every answer
        is on disk by now (`_quit` waits for a save under way), so the session is closed as a
        normal exit closes it and the process ends.
        """
        time.sleep(EXIT_STUCK_S)
        if self.session is not None:
            # not for ever either: a search under way holds the session's lock (the file's
            # lock goes with the process anyway)
            closer = threading.Thread(target=self.session.close, daemon=True)
            closer.start()
            closer.join(2.0)
        os._exit(code)

    # ---- screens -----------------------------------------------------------------------

    def advance(self) -> None:
        """The study: show the screen of the next step its session needs."""
        from easyq_tui import study
        from easyq_tui.tui.screens.final import DoneScreen, FinalScreen
        from easyq_tui.tui.screens.ranking import RankingScreen
        from easyq_tui.tui.screens.study_question import StudyQuestionScreen

        plan = self.study
        assert plan is not None
        step = study.next_step(plan.session, ranking=plan.ranking).kind
        self.steps.append(step)
        session = plan.session
        screen: SessionScreen
        if step == "ranking":
            screen = RankingScreen(session)
        elif step in ("question", "items"):
            screen = StudyQuestionScreen(session)
        elif step == "final":
            screen = FinalScreen(session, evaluations=plan.final_evaluations)
        else:
            screen = DoneScreen(session)
        if len(self.screen_stack) > 1:
            self.switch_screen(screen)
        else:
            self.push_screen(screen)

    @on(SessionFinished)
    def _session_finished(self, message: SessionFinished) -> None:
        if self.study is not None:
            self.advance()
        elif self.session is not None:
            self.switch_screen(FinishScreen(self.session))

    @on(StepDone)
    def _step_done(self, message: StepDone) -> None:
        self.advance()

    @on(LearnerFailed)
    def _learner_failed(self, message: LearnerFailed) -> None:
        """The screen said what failed; the app keeps the list (tests, the log)."""
        self.errors.append(message.error)

    @on(AnswerGiven)
    def _stray_answer(self, message: AnswerGiven) -> None:
        """An answer that reached the app (no question screen took it) is dropped."""

    # ---- the viewer (every call on the link's thread) -----------------------------------

    def _start_viewer(self) -> None:
        """Start the viser server (on the link's thread) and say where it runs."""
        viewer = self.viewer
        if viewer is None:
            return
        try:
            url = viewer.start()
        except Exception as exc:  # noqa: BLE001 - the terminal works without the 3D view
            self.post_message(ViewerFailed(str(exc) or type(exc).__name__, fatal=True))
            return
        self.post_message(ViewerStarted(url, network_warning(viewer)))

    @on(ViewerStarted)
    def _viewer_started(self, message: ViewerStarted) -> None:
        self.network_warning = message.warning
        self.viewer_url = message.url

    @on(ViewerFailed)
    def _viewer_failed(self, message: ViewerFailed) -> None:
        if message.fatal:
            self.viewer = None
            self.notify(f"3D viewer unavailable: {message.error}", severity="warning", timeout=8)
        else:
            self.notify(f"3D viewer: {message.error}", severity="warning")

    def _answer_from_viewer(self, answer: str) -> None:
        """Runs on viser's thread: hand the click to the screen on top, on Textual's loop."""
        try:
            self.call_from_thread(self._deliver_answer, answer)
        except RuntimeError:
            pass  # the app is shutting down

    def _deliver_answer(self, answer: str) -> None:
        self.screen.post_message(AnswerGiven(answer, source="viewer"))

    def action_replay_viewer(self) -> None:
        """Key `r`: play what is shown in the viewer again from the start."""
        if self.viewer is None or self.viewer_url is None:
            if self.study is None:  # the participant is not told about options of the command
                self.notify("No 3D viewer is running (it was started with --no-viewer?).", timeout=3)
            return
        self._to_viewer(lambda viewer: viewer.replay())

    def _to_viewer(self, job: Callable[[ViewerFacade], None]) -> None:
        """Run `job(viewer)` on the viewer's thread, after the calls before it; none without one.

        Queued once the terminal has drawn its next frame (every job alike, so they keep their
        order): a question's job (rollouts, tracks, key moments) holds the GIL in stretches
        that delayed the terminal's frame (Driver, 2 s reading: 157 -> 122 ms, tmux).
        """
        viewer, link = self.viewer, self.link
        if viewer is not None and link is not None:
            self.call_after_refresh(link.call, lambda: job(viewer))

    def _rollout(self, option: int | np.ndarray) -> Rollout:
        """A pool trajectory's poses (cached by the session), or those of (z,) controls."""
        assert self.session is not None
        if isinstance(option, np.ndarray):
            return self.session.scene.rollout(option)
        return self.session.rollout(int(option))

    def _focus(self, question: Question) -> int:
        """The feature the question is mostly about: the same as the terminal's "Mostly about"
        line (`explain.focus_feature` of the learner's mean weights), so both name one feature."""
        assert self.session is not None
        belief = self.session.belief(question.learner)
        psi = np.subtract(question.features_a, question.features_b, dtype=np.float64)
        mean = np.asarray(belief.mean) if belief.n_answers > 0 else np.zeros_like(psi)
        return focus_feature(mean, psi)

    @on(QuestionShown)
    def _question_shown(self, message: QuestionShown) -> None:
        question = message.question
        if question.choices > 2:
            self._options_shown(message)
            return
        focus = self._focus(question) if message.details else None
        assert self.session is not None
        controls = self.session.pool.controls

        def job(viewer: ViewerFacade) -> None:
            a, b = self._rollout(question.i), self._rollout(question.j)
            viewer.set_answer_handler(self._answer_from_viewer)
            if message.details:
                # the options' controls let the viewer mark the key moments of the focus feature
                viewer.show_pair(a, b, title=message.title, weak=bool(question.weak),
                                 features=(question.features_a, question.features_b),
                                 probs=answer_probs(question.probs), focus=focus,
                                 controls=(controls[question.i], controls[question.j]))
            else:
                viewer.show_pair(a, b, title=message.title, weak=bool(question.weak))
            viewer.set_status(message.status)

        self._to_viewer(job)

    def _options_shown(self, message: QuestionShown) -> None:
        """A question of K > 2 options: the viewer's `show_options` plays them side by side,
        when the viewer has it; else the viewer shows nothing new and says so."""
        question = message.question

        assert self.session is not None
        controls = self.session.pool.controls
        phi = np.asarray(question.option_features, dtype=np.float64)
        focus = None
        if message.details:
            belief = self.session.belief(question.learner)
            spread = option_spread(phi)
            mean = np.asarray(belief.mean) if belief.n_answers > 0 else np.zeros_like(spread)
            focus = focus_feature(mean, spread)

        def job(viewer: ViewerFacade) -> None:
            rollouts = [self._rollout(index) for index in question.options]
            # a ranking is typed in the terminal: the browser's buttons pick one best option
            viewer.set_answer_handler(None if question.ranking else self._answer_from_viewer)
            if message.details:
                viewer.show_options(rollouts, title=message.title, labels=tuple(question.letters),
                                    features=phi, probs=dict(question.probs), focus=focus,
                                    controls=[controls[i] for i in question.options])
            else:
                viewer.show_options(rollouts, title=message.title, labels=tuple(question.letters))
            status = message.status
            if question.ranking:
                status = ("Put the options in order in the terminal (keys in order of "
                          "preference). " + status)
            viewer.set_status(status)

        self._to_viewer(job)

    @on(PairShown)
    def _pair_shown(self, message: PairShown) -> None:
        def job(viewer: ViewerFacade) -> None:
            a, b = self._rollout(message.a), self._rollout(message.b)
            viewer.set_answer_handler(None)
            if message.more:  # a question of K > 2 options (replay): all of them, side by side
                viewer.show_options([a, b, *(self._rollout(x) for x in message.more)],
                                    title=message.title)
            else:
                viewer.show_pair(a, b, title=message.title, weak=message.weak)
            viewer.set_status(message.status)

        self._to_viewer(job)

    @on(BestShown)
    def _best_shown(self, message: BestShown) -> None:
        def job(viewer: ViewerFacade) -> None:
            viewer.set_answer_handler(None)
            viewer.show_single(self._rollout(message.index), title=message.title)
            viewer.set_status(message.status)

        self._to_viewer(job)

    @on(AnswersClosed)
    def _answers_closed(self, message: AnswersClosed) -> None:
        def job(viewer: ViewerFacade) -> None:
            viewer.set_answer_handler(None)
            if message.status is not None:
                viewer.set_status(message.status)

        self._to_viewer(job)


def answer_probs(probs: Mapping[ProbWord, float]) -> dict[AnswerWord, float]:
    """A pair's predicted chances by answer word (what `show_pair` takes)."""
    words: tuple[AnswerWord, ...] = ("A", "B", "equal")
    return {word: float(probs[word]) for word in words if word in probs}


def network_warning(viewer: ViewerFacade | None) -> str | None:
    """The header's warning when a started viewer can be reached from other machines, else None.

    Args:
        viewer: A started `viewer.Viewer` (its `host` is the address it listens on), or None.

    Returns:
        One line of Rich markup, or None on a loopback address.
    """
    if viewer is None:
        return None
    from easyq_tui.viewer import host_warning  # already imported: the viewer object exists

    host = str(getattr(viewer, "host", "127.0.0.1"))
    if host_warning(host) is None:
        return None
    from rich.markup import escape

    shown = escape(f"[{host}]" if ":" in host else host or "0.0.0.0")  # "[fe80::1]" is no tag
    where = " (every address of this machine)" if host in ("", "0.0.0.0", "::") else ""
    return (f"⚠ [b]Visible on the network[/b]: the 3D view listens on {shown}:{viewer.port}"
            f"{where}; anyone who can reach it there can watch and answer this session.")


def make_app(session: SessionView | None, *, viewer: ViewerFacade | None = None,
             replay: bool = False) -> EasyqApp:
    """The app for a session: used by `easyq run`, `easyq replay`, the tests and the benchmark.

    Args:
        session: An open `engine.LoopSession` (None only in the snapshot harness).
        viewer: An unstarted `viewer.Viewer`, or None for no 3D view.
        replay: Step through the answered questions read-only.

    Returns:
        The app; `app.run()` returns the exit code.
    """
    return EasyqApp(session, viewer=viewer, replay=replay)


def make_study_app(session: LoopSession, *, viewer: ViewerFacade | None = None,
                   ranking: bool = True, debounce: float = 0.4,
                   final_evaluations: int = 400) -> EasyqApp:
    """The app of one participant's study (`easyq study`) over a session of mode "study".

    Args:
        session: The study session (new or resumed).
        viewer: A `viewer.Viewer` (the app starts it), or None to show features only.
        ranking: Whether to ask the optional feature ranking first.
        debounce: Seconds during which keys are ignored after the screen asks something new.
        final_evaluations: Simulation budget per method of the final trajectory refinement.
    """
    return EasyqApp(session, viewer=viewer, debounce=debounce,
                    study=StudyPlan(session, ranking=ranking, final_evaluations=final_evaluations))

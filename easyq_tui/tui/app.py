"""The easyq Textual app: one `LoopSession`, its screens and (optionally) the 3D viewer.

The app owns the viewer's lifecycle and routes the viewer's buttons to the question screen;
the screens own the learner workers. The TUI and the viewer never call each other directly:
the app drives the `Viewer` facade and hops its callbacks onto the event loop.
"""

from __future__ import annotations

import asyncio
from typing import Any

from textual import on, work
from textual.app import App
from textual.binding import Binding
from textual.reactive import reactive

from easyq_tui.tui.messages import AnswerGiven
from easyq_tui.tui.screens.finish import FinishScreen
from easyq_tui.tui.screens.question import QuestionScreen
from easyq_tui.tui.screens.replay import ReplayScreen
from easyq_tui.tui.workers import install_quit_signals, remove_quit_signals


class EasyqApp(App[int]):
    """Asks questions (or replays them) for one session; every answer is saved as it is given."""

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

    def __init__(self, session: Any, *, viewer: Any = None, replay: bool = False) -> None:
        """Args:
        session: The open `engine.LoopSession` (read-only for replay).
        viewer: An unstarted `viewer.Viewer`, or None to run without the 3D view.
        replay: Step through the answered questions instead of asking.
        """
        super().__init__()
        self.session = session
        self.viewer = viewer
        self.replay_mode = replay

    def on_mount(self) -> None:
        install_quit_signals(self._on_signal)
        if self.session is None:
            return  # the snapshot harness pushes its own screens
        if self.viewer is not None:
            self.start_viewer()
        if self.replay_mode:
            self.push_screen(ReplayScreen(self.session))
        elif self.session.finished:
            self.push_screen(FinishScreen(self.session))
        else:
            self.push_screen(QuestionScreen(self.session))

    def on_unmount(self) -> None:
        remove_quit_signals()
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
        running = [w for w in self.workers if w.group == "learner" and w.is_running]
        if running and isinstance(screen, QuestionScreen) and screen.saving is not None:
            self.notify("Saving…", timeout=2)
            for _ in range(200):  # a save is milliseconds; the posterior update before it too
                if screen.saving is None or not any(w.is_running for w in running):
                    break
                await asyncio.sleep(0.01)
        self.exit(code)

    def _on_signal(self, sig: int) -> None:
        """SIGTERM / SIGHUP: quit as `q` does (the terminal is restored), exit code 128 + sig."""
        self.run_worker(self._quit(128 + int(sig)), group="quit", exclusive=True)

    # ---- screens -----------------------------------------------------------------------

    def show_finish(self) -> None:
        """Replace the question screen by the finish screen."""
        self.switch_screen(FinishScreen(self.session))

    # ---- the viewer --------------------------------------------------------------------

    @work(thread=True, exclusive=True, group="viewer", exit_on_error=False)
    def start_viewer(self) -> None:
        """Start the viser server (off the event loop) and connect its buttons."""
        try:
            url = self.viewer.start()
        except Exception as exc:  # noqa: BLE001 - the terminal works without the 3D view
            self.call_from_thread(self._viewer_failed, str(exc) or type(exc).__name__)
            return
        warning = network_warning(self.viewer)
        self.call_from_thread(setattr, self, "network_warning", warning)
        self.call_from_thread(setattr, self, "viewer_url", url)

    def _viewer_failed(self, error: str) -> None:
        self.viewer = None
        self.notify(f"3D viewer unavailable: {error}", severity="warning", timeout=8)

    def _answer_from_viewer(self, answer: str) -> None:
        """Runs on viser's thread: hand the click to the question screen on Textual's loop."""
        try:
            self.call_from_thread(self._deliver_answer, answer)
        except RuntimeError:
            pass  # the app is shutting down

    def _deliver_answer(self, answer: str) -> None:
        if isinstance(self.screen, QuestionScreen):
            self.screen.post_message(AnswerGiven(answer, source="viewer"))

    def replay_in_viewer(self) -> None:
        """Key `r`: play what is shown in the viewer again from the start."""
        if self.viewer is None or self.viewer_url is None:
            self.notify("No 3D viewer is running (it was started with --no-viewer?).", timeout=3)
            return
        self.viewer.replay()

    def show_question_in_viewer(self, question: Any) -> None:
        """Show a question's two options side by side in the viewer (if it runs)."""
        if self.viewer is not None:
            title = f"Question {question.number}: which do you prefer?"
            self._show_pair(question.i, question.j, title, bool(question.weak), True,
                            features=(question.features_a, question.features_b), probs=question.probs)

    def show_record_in_viewer(self, record: Any) -> None:
        """Replay: show an answered question again, buttons off."""
        if self.viewer is not None:
            i, j = record.pair
            title = f"Question {record.number}: answered {record.answer}"
            self._show_pair(int(i), int(j), title, bool(record.weak), False)

    def show_best_in_viewer(self, index: int) -> None:
        """Finish screen: the pool trajectory best under the learned reward."""
        if self.viewer is not None:
            self._show_single(index)

    @work(thread=True, exclusive=True, group="viewer", exit_on_error=False)
    def _show_pair(self, i: int, j: int, title: str, weak: bool, answering: bool, **panel: Any) -> None:
        try:
            a, b = self.session.rollout(i), self.session.rollout(j)
            self.viewer.set_answer_handler(self._answer_from_viewer if answering else None)
            self.viewer.show_pair(a, b, title=title, weak=weak, **panel)
            keys = "1 = A, 2 = B, = about equal" if weak else "1 = A, 2 = B"
            self.viewer.set_status(f"Answer with the buttons, or in the terminal ({keys})."
                                   if answering else "Replay: read-only.")
        except Exception as exc:  # noqa: BLE001
            self.call_from_thread(self.notify, f"3D viewer: {exc}", severity="warning")

    @work(thread=True, exclusive=True, group="viewer", exit_on_error=False)
    def _show_single(self, index: int) -> None:
        try:
            self.viewer.set_answer_handler(None)
            title = f"The best trajectory under what you taught it (#{index})"
            self.viewer.show_single(self.session.rollout(index), title=title)
            self.viewer.set_status("The session is finished; its answers are saved.")
        except Exception as exc:  # noqa: BLE001
            self.call_from_thread(self.notify, f"3D viewer: {exc}", severity="warning")

    @on(AnswerGiven)
    def _stray_answer(self, message: AnswerGiven) -> None:
        """An answer that reached the app (no question screen on top) is dropped."""


def network_warning(viewer: Any) -> str | None:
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


def make_app(session: Any, *, viewer: Any = None, replay: bool = False) -> EasyqApp:
    """The app for a session: used by `easyq run`, `easyq replay`, the tests and the benchmark.

    Args:
        session: An open `engine.LoopSession` (None only in the snapshot harness).
        viewer: An unstarted `viewer.Viewer`, or None for no 3D view.
        replay: Step through the answered questions read-only.

    Returns:
        The app; `app.run()` returns the exit code.
    """
    return EasyqApp(session, viewer=viewer, replay=replay)

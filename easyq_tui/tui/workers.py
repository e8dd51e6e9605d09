"""Running the learner off Textual's loop so that quitting never waits for a search, and
quitting cleanly on SIGTERM / SIGHUP.

Every screen that computes or saves (the question screen, the study's screens, the finish
screen) runs that work in thread workers of one group, `LEARNER`, one at a time
(`exclusive`), wrapped in `guarded`: a worker ends by posting a message, and a failure
becomes `LearnerFailed` instead of killing the app. The app waits for a save in progress
(the screen's `saving`) on quit, never for a search.
"""

from __future__ import annotations

import asyncio
import signal
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar, cast

from textual.message_pump import MessagePump
from textual.worker import get_current_worker

from easyq_tui.tui.messages import LearnerFailed, QuestionReady

if TYPE_CHECKING:
    from easyq_tui.engine import Belief, Question
    from easyq_tui.session import QueryRecord
    from easyq_tui.tui.protocols import SessionView

T = TypeVar("T")

LEARNER = "learner"
"""The worker group of everything that computes or saves (one worker at a time)."""

QUIT_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


class Abandoned(Exception):
    """The worker waiting for a computation was cancelled (the app is quitting)."""


def wait_cancellable(job: Callable[[], T], *, poll: float = 0.05) -> T:
    """Run `job` in a daemon thread; return its result, or raise `Abandoned` on cancel.

    Called inside a Textual thread worker. Textual's thread workers run in the event loop's
    executor, whose threads the interpreter joins at exit: a worker stuck in a minutes-long
    search kept `q` and Ctrl-C from closing the app. Waiting here in `poll`-second slices
    lets the cancelled worker return at once; the daemon thread does not hold up the exit
    (the numba search releases the GIL, so the event loop keeps running meanwhile).

    Args:
        job: The computation (it must not touch widgets).
        poll: Seconds between checks of the worker's cancellation.

    Returns:
        What `job` returned.

    Raises:
        Abandoned: the worker was cancelled before `job` finished.
        Exception: whatever `job` raised.
    """
    worker = get_current_worker()
    done = threading.Event()
    result: list[tuple[bool, object]] = []

    def run() -> None:
        try:
            result.append((True, job()))
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting worker
            result.append((False, exc))
        finally:
            done.set()

    threading.Thread(target=run, name="easyq-search", daemon=True).start()
    while not done.wait(poll):
        if worker.is_cancelled:
            raise Abandoned
    ok, value = result[0]
    if not ok:
        raise cast(BaseException, value)
    return cast(T, value)


def guarded(node: MessagePump, job: Callable[[], None]) -> None:
    """Run `job` (inside a worker); a failure is posted to `node` as `LearnerFailed`.

    `Abandoned` (the app is quitting) is dropped: nothing was left unsaved. Whatever else
    `job` raises is shown to the person; the session file holds everything saved before it.
    """
    try:
        job()
    except Abandoned:
        pass
    except Exception as exc:  # noqa: BLE001 - shown to the person, the file is intact
        node.post_message(LearnerFailed(str(exc) or type(exc).__name__))


def ask_next(session: SessionView, saved: QueryRecord | None = None) -> QuestionReady:
    """Choose the question to ask now (cancellable) and the belief of its learner; `saved`:
    the answer just saved, shown with it (`QuestionReady.saved`).

    Runs inside a worker; the question is the session's cached one, so a resumed session
    asks the same question it would have asked.

    Raises:
        Abandoned: the worker was cancelled (the app is quitting).
    """

    def search() -> tuple[Question | None, Belief]:
        question = session.next_question()
        return question, session.belief(question.learner if question is not None else None)

    question, belief = wait_cancellable(search)
    records = session.records
    return QuestionReady(question, belief, tuple(float(r.info_gain) for r in records),
                         tuple(float(r.cost) for r in records), saved)


_warming = threading.Lock()
_warmed = False


def warm_up_sampler() -> None:
    """Compile the posterior sampler in a daemon thread, once per process, while the person
    reads the first question: on a fresh install numba otherwise compiles it inside the first
    answer (4.3 s -> 0.1 s from that answer to the next question, measured)."""
    global _warmed
    with _warming:
        if _warmed:
            return
        _warmed = True
    from easyq_tui import posterior

    threading.Thread(target=posterior.warm_up, name="easyq-warm-up", daemon=True).start()


def install_quit_signals(on_signal: Callable[[int], None]) -> None:
    """Call `on_signal(signum)` on the running loop on SIGTERM and SIGHUP.

    Without a handler their default action killed the process inside the app's alternate
    screen, leaving the terminal in raw mode with the app's last frame on it. A no-op when
    the loop cannot take signal handlers (not the main thread).
    """
    loop = asyncio.get_running_loop()
    for sig in QUIT_SIGNALS:
        try:
            loop.add_signal_handler(sig, on_signal, int(sig))
        except (NotImplementedError, RuntimeError, ValueError):
            pass


def remove_quit_signals() -> None:
    """Undo `install_quit_signals` (the default actions come back)."""
    loop = asyncio.get_running_loop()
    for sig in QUIT_SIGNALS:
        try:
            loop.remove_signal_handler(sig)
        except (NotImplementedError, RuntimeError, ValueError):
            pass

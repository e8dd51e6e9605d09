"""Running the learner off Textual's loop so that quitting never waits for a search, and
quitting cleanly on SIGTERM / SIGHUP."""

from __future__ import annotations

import asyncio
import signal
import threading
from collections.abc import Callable
from typing import Any, TypeVar

from textual.worker import get_current_worker

T = TypeVar("T")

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
    result: list[Any] = []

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
        raise value
    return value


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

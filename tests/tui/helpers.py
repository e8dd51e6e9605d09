"""Driving the app under Pilot without sleeps: wait for the learner, read the screen."""

from __future__ import annotations

from typing import Any

from textual.pilot import Pilot

TINY = dict(scene="lds", pool_size=40, seed=0)
"""The tiny session every TUI test uses: the pool builds in well under a second."""


async def settle(pilot: Pilot[Any]) -> None:
    """Wait until every worker finished and the messages they posted were handled."""
    app = pilot.app
    for _ in range(50):
        await pilot.pause()
        await app.workers.wait_for_complete()
        await pilot.pause()
        if not any(w.is_running for w in app.workers):
            # the belief panel follows its question's frame (question.BELIEF_AFTER)
            while getattr(app.screen, "belief_draw", None) is not None:
                await pilot.pause(0.01)
            return
    raise AssertionError("workers never settled")


async def until(pilot: Pilot[Any], condition: Any, seconds: float = 0.8) -> bool:
    """Let the app run until `condition()` holds, at most `seconds`; whether it held."""
    for _ in range(int(seconds / 0.01)):
        if condition():
            return True
        await pilot.pause(0.01)
    return bool(condition())


def text_of(pilot: Pilot[Any], selector: str) -> str:
    """The plain text a widget of the current screen shows, as drawn (lines joined by newlines)."""
    region = pilot.app.screen.query_one(selector).region
    lines = screen_text(pilot).split("\n")[region.y : region.bottom]
    return "\n".join(line[region.x : region.right].rstrip() for line in lines)


def screen_text(pilot: Pilot[Any]) -> str:
    """The whole screen as plain text, as a terminal would show it."""
    strips = pilot.app.screen._compositor.render_strips()
    return "\n".join(strip.text.rstrip() for strip in strips)


def footer_keys(pilot: Pilot[Any]) -> dict[str, bool]:
    """Description -> enabled, of the keys the footer shows."""
    from textual.widgets._footer import FooterKey

    return {key.description: not key.has_class("-disabled") for key in pilot.app.screen.query(FooterKey)}


SAVING_CALLS = ("answer", "undo", "finish", "annotate_last", "set_meta")
"""The session's calls that write its file."""


def save_threads(session: Any) -> list[str]:
    """Wrap the session's saving calls: the list gets the name of the thread each one ran on.

    The app runs on the main thread; a save there would be a save inside a key handler (or
    another handler), which a slow disk turns into keys that do nothing.
    """
    import threading

    threads: list[str] = []
    for name in SAVING_CALLS:
        original = getattr(session, name)

        def wrapper(*args: Any, _original: Any = original, **kwargs: Any) -> Any:
            threads.append(threading.current_thread().name)
            return _original(*args, **kwargs)

        setattr(session, name, wrapper)
    return threads

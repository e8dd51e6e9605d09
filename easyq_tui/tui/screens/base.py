"""The base of every screen that shows a session: what a save in progress is, and the app's state."""

from __future__ import annotations

from textual.screen import Screen

from easyq_tui.tui.protocols import AppView


class SessionScreen(Screen[None]):
    """A screen over a session; it reads the app through `AppView` and posts messages to it."""

    saving: str | None = None
    """What a running worker is saving ("answer B", "undo", "finish", "items", ...), None when
    no save is pending: the app waits for it on quit (never for a search), and a failure before
    it is confirmed means that nothing was recorded."""

    @property
    def shell(self) -> AppView:
        """The app, as far as a screen may know it (the viewer's address, the debounce)."""
        app = self.app
        if not isinstance(app, AppView):  # pragma: no cover - every easyq screen runs in EasyqApp
            raise TypeError(f"{type(self).__name__} needs the easyq app, not {type(app).__name__}")
        return app

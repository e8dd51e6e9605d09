"""The animation clock: a daemon thread that plays the shown rollouts at real time, looping.

The clock only owns time (play / pause / speed / seek); what a time means for the scene
is the `render(t)` callback the viewer gives it, so the thread never sees viser handles.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class Playback:
    """A looping clock that calls `render(t)` at a fixed rate from its own daemon thread.

    Args:
        render: called with the playback time in seconds, 0 <= t <= duration. It runs on
            the playback thread; it must be thread-safe with respect to the caller.
        rate: render calls per second while playing (the rollouts' fps).
    """

    def __init__(self, render: Callable[[float], None], *, rate: float = 30.0) -> None:
        self._render = render
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._rate = float(rate)
        self._duration = 0.0
        self._t = 0.0
        self._speed = 1.0
        self._playing = True
        self._dirty = True
        self._thread: threading.Thread | None = None

    # -- state, safe from any thread -------------------------------------------------
    @property
    def t(self) -> float:
        """Current playback time, seconds."""
        return self._t

    @property
    def duration(self) -> float:
        """Loop length, seconds."""
        return self._duration

    @property
    def playing(self) -> bool:
        """Whether time advances."""
        return self._playing

    @property
    def speed(self) -> float:
        """Playback speed, 1.0 = real time."""
        return self._speed

    def configure(self, *, duration: float, rate: float) -> None:
        """Set a new loop (a new pair) and restart from t = 0."""
        with self._lock:
            self._duration = max(float(duration), 0.0)
            self._rate = max(float(rate), 1.0)
            self._t = 0.0
            self._dirty = True
        self._wake.set()

    def set_playing(self, playing: bool) -> None:
        """Play or pause."""
        with self._lock:
            self._playing = bool(playing)
            self._dirty = True
        self._wake.set()

    def set_speed(self, speed: float) -> None:
        """Change the speed (0 < speed); keeps the current time."""
        with self._lock:
            self._speed = max(float(speed), 0.0)
        self._wake.set()

    def seek(self, t: float) -> None:
        """Jump to time t (clipped to the loop) and render it even while paused."""
        with self._lock:
            self._t = min(max(float(t), 0.0), self._duration)
            self._dirty = True
        self._wake.set()

    def restart(self) -> None:
        """Back to t = 0 (and keep playing or paused as before)."""
        self.seek(0.0)

    # -- thread ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the daemon thread (idempotent)."""
        if self._thread is not None:
            return
        self._stop.clear()  # a stopped clock can be started again
        self._thread = threading.Thread(target=self._run, name="easyq-viewer-playback", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread and wait for it (idempotent)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def alive(self) -> bool:
        """Whether the thread is running."""
        return self._thread is not None and self._thread.is_alive()

    def _advance(self, elapsed: float) -> tuple[float, bool]:
        with self._lock:
            render = self._dirty
            if self._playing and self._duration > 0.0 and self._speed > 0.0:
                t = self._t + elapsed * self._speed
                if t > self._duration:
                    # Loop; hold the last frame for one tick so the end is seen.
                    t = 0.0 if self._t >= self._duration else self._duration
                self._t = t
                render = True
            self._dirty = False
            return self._t, render

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            # Clear before reading the state, so a seek/pause arriving after this line
            # either is seen by _advance or makes the wait below return at once.
            self._wake.clear()
            now = time.monotonic()
            t, render = self._advance(now - last)
            last = now
            if render:
                try:
                    self._render(t)
                except Exception:  # a failing frame must not kill the clock
                    import traceback

                    traceback.print_exc()
            period = 1.0 / self._rate
            self._wake.wait(max(period - (time.monotonic() - now), 0.0) if self._playing else None)

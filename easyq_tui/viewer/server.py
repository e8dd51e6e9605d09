"""The browser view of a question: options A and B side by side, played from MuJoCo poses.

`Viewer` is the one object the TUI, replay, the study and `easyq view` use (the facade in
docs/architecture.md). It owns a viser server guarded by the network policy (network.py,
inbound.py), builds the scene graph of both copies once per scene (tracks.py stages the
scene, nodes.py draws it) and the side panel (panel.py), and afterwards only swaps pose arrays
and trace points: a new question costs a few hundred small messages, never a rebuild. A daemon
thread (playback.py) plays both rollouts in sync; each frame assigns body-frame poses of the
bodies that move, inside `server.atomic()`.

Lifecycle, the same for every command: make the Viewer (cheap: no server yet), `start()` it
(any thread; idempotent; returns the URL with the key), route answers with
`set_answer_handler` for the questions that take answers (None hides the buttons), add a
command's own controls with `add_panel`, and `stop()` it (idempotent), or use
`with Viewer(...) as viewer:`. Everything but start() may also be called before start(): the
state is applied when the server starts.

Threads: the public methods may be called from any thread (they take one lock). The answer
handler is called on viser's callback thread, outside the viewer's lock; the Textual app must
hop into its loop (`App.call_from_thread`). Buttons answer once per shown question: a click
disables them until the next show_pair or set_answer_handler. stop() joins the playback
thread; viser's own threads are daemons, so an unstopped viewer does not keep the process
alive.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from easyq_tui.viewer import network
from easyq_tui.viewer.nodes import COPIES, CopyNodes, PoseWriter, build_scene, show_track
from easyq_tui.viewer.panel import QuestionPanel, answer_probs, question_focus
from easyq_tui.viewer.playback import Playback
from easyq_tui.viewer.tracks import Stage, Track
from easyq_tui.vocab import Answer, answers_of

if TYPE_CHECKING:  # the viewer needs only the arrays of these
    from easyq_tui.rollout import Rollout
    from easyq_tui.scenes.base import Scene

# The time slider is moved from the playback thread; 10 Hz is smooth enough for a slider
# and keeps GUI messages out of the per-frame budget.
_SLIDER_PERIOD = 0.1
STOP_TIMEOUT = 5.0
"""Seconds `Viewer.stop` waits for viser's server to shut down."""


class Viewer:
    """Options A and B of the current question, side by side in the browser.

    Args:
        scene: the scene to draw (see tracks.Stage for the attributes read), and for the panel
            `feature_names`, `feature_phrase(k)` / `feature_units`, `raw_from_normalised`,
            `view_legend`, `view_note`.
        host: address to listen on; loopback by default (see network.host_warning).
        port: port to try; 0 picks a free one. viser moves to port+1 when it is busy, so
            read `port` / `url` after start().
    """

    def __init__(self, scene: Scene | Any, *, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.scene = scene
        self.host = host
        self._requested_port = int(port)
        self._stage = Stage(scene)
        self._lock = threading.RLock()
        self._server: Any = None
        self._copies: dict[str, CopyNodes] = {}
        self._panel: QuestionPanel | None = None
        self._panels: list[tuple[str, Callable[[Any], None]]] = []
        self._tracks: dict[str, Track] = {}
        self._writers: dict[str, tuple[PoseWriter, np.ndarray]] = {}
        self._mode = "rest"  # "rest" (no question yet) | "pair" | "single"
        self._title = ""
        self._status = ""
        self._weak = False
        self._features: tuple[np.ndarray, np.ndarray] | None = None
        self._focus: int | None = None
        self._probs: dict[Answer, float] | None = None
        self._handler: Callable[[str], None] | None = None
        self._answered = False
        self._last_slider = 0.0
        self._playback = Playback(self._render, rate=30.0)
        self._policy = network.NetworkPolicy(host)
        self._rest = self._stage.rest()
        self.url = ""
        self.port = 0
        self.last_switch_seconds: float | None = None
        """Wall time of the last show_pair / show_single: call to new poses and traces set."""

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> str:
        """Start the viser server, build the scene graph, the panels and the playback thread.

        Returns:
            The URL to open, with the port viser really bound and the viewer's key (the
            key is what lets a browser connect: show it only to the person answering).

        Raises:
            EasyqError: the host cannot be listened on (not an address of this machine).
        """
        with self._lock:
            if self._server is not None:
                return self.url
            network.check_bindable(self.host)
            # Origin and key checks at the handshake, and only page-like messages (network.py).
            server = network.open_server(self._policy, host=self.host, port=self._requested_port)
            self._server = server
            self.port = int(server.get_port())
            shown_host = self.host if self.host not in ("", "0.0.0.0", "::") else "127.0.0.1"
            if ":" in shown_host:
                shown_host = f"[{shown_host}]"
            self.url = f"http://{shown_host}:{self.port}/?{network.KEY_PARAM}={self._policy.key}"
            self._copies = build_scene(server, self._stage)
            self._panel = QuestionPanel(
                server.gui,
                self.scene,
                on_answer=self._on_answer,
                on_play=self._playback.set_playing,
                on_seek=self._on_seek,
                on_speed=self._playback.set_speed,
                on_replay=self.replay,
                playing=self._playback.playing,
                speed=self._playback.speed,
                status=self._status,
            )
            for title, build in self._panels:
                _build_panel(server.gui, title, build)
            server.on_client_connect(self._on_client_connect)
            self._apply()
        self._playback.start()
        return self.url

    def stop(self) -> None:
        """Stop the playback thread and the server (idempotent; safe from any thread)."""
        self._playback.stop()
        with self._lock:
            server, self._server = self._server, None
        if server is not None:
            # viser's stop joins its event loop, which can wait on a half-closed client for a
            # long time on a loaded machine; its threads are daemons, so never wait past a bound.
            stopper = threading.Thread(target=_quiet_stop, args=(server,), daemon=True)
            stopper.start()
            stopper.join(STOP_TIMEOUT)

    def __enter__(self) -> Viewer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def add_panel(self, title: str, build: Callable[[Any], None]) -> None:
        """Add a folder of a command's own controls to the side panel, below the viewer's.

        The extension point for commands (`easyq view` adds its pool browser): `build(gui)`
        is called with viser's `GuiApi` while the folder is open, so what it adds
        (`gui.add_markdown`, `add_number`, `add_button`, ...) lands in the folder. It runs
        now, on the calling thread, if the server runs, else in start(); once per server.
        The handles it makes are the caller's; their callbacks run on viser's threads. A
        browser may set only the value of a visible, enabled input, as for the viewer's own
        inputs (inbound.py).

        Args:
            title: the folder's title.
            build: adds the folder's contents.
        """
        with self._lock:
            self._panels.append((title, build))
            if self._server is not None:
                _build_panel(self._server.gui, title, build)

    @property
    def playback(self) -> Playback:
        """The animation clock (play / pause / speed / seek)."""
        return self._playback

    @property
    def camera_fov(self) -> float:
        """The scene's vertical field of view, radians."""
        return self._stage.camera_fov

    # -- the facade ------------------------------------------------------------------------
    def show_pair(
        self,
        a: Rollout | Any,
        b: Rollout | Any,
        *,
        title: str,
        weak: bool,
        features: tuple[np.ndarray, np.ndarray] | None = None,
        weights: np.ndarray | None = None,
        probs: Mapping[Any, float] | None = None,
        focus: int | None = None,
    ) -> None:
        """Show a question: A on the left, B on the right, both played from t = 0.

        Returns once the nodes hold the new poses and traces (clients get them on the next
        flush). Re-enables the answer buttons (one answer per shown question).

        Args:
            a: option A's poses, (T, nbody, 3) / (T, nbody, 4) over the scene's model.
            b: option B's poses.
            title: shown above the buttons, e.g. "Question 3".
            weak: whether "About equal" is offered.
            features: (d,) normalised features of A and of B: the panel shows each one's
                values and highlights the one the question is mostly about.
            weights: (d,) the robot's mean weights, to pick that feature by its share of
                the reward difference (question_focus); None: by the largest difference.
            probs: predicted chance of each answer (keys: `vocab.Answer` or its word "A",
                "B", "equal"), shown in the panel.
            focus: the feature to highlight, overriding the choice from features/weights.
        """
        t0 = time.perf_counter()
        tracks = {"a": self._stage.track(a), "b": self._stage.track(b)}
        d = len(getattr(self.scene, "feature_names", ()))
        if features is not None:
            features = tuple(np.asarray(f, dtype=float).reshape(-1) for f in features)
            if len(features) != 2 or any(f.shape != (d,) for f in features):
                raise ValueError(f"features must be two ({d},) arrays (A, B)")
            if focus is None:
                focus = question_focus(features[0], features[1], weights)
        if focus is not None and not 0 <= int(focus) < d:
            raise ValueError(f"focus {focus} is not a feature index")
        chances = answer_probs(probs)
        with self._lock:
            self._tracks = tracks
            self._mode = "pair"
            self._title = title
            self._weak = bool(weak)
            self._features = features
            self._focus = None if focus is None else int(focus)
            self._probs = chances
            self._answered = False
            self._apply()
            self.last_switch_seconds = time.perf_counter() - t0

    def show_single(self, r: Rollout | Any, *, title: str) -> None:
        """Show one trajectory in the middle (e.g. the best one); answer buttons hidden.

        Args:
            r: the poses to play.
            title: shown in the GUI, e.g. "Best under the learned reward".
        """
        t0 = time.perf_counter()
        track = self._stage.track(r)
        with self._lock:
            self._tracks = {"a": track}
            self._mode = "single"
            self._title = title
            self._apply()
            self.last_switch_seconds = time.perf_counter() - t0

    def replay(self) -> None:
        """Restart playback from t = 0 (and play)."""
        self._playback.restart()
        self.set_playing(True)

    def set_playing(self, playing: bool) -> None:
        """Play or pause both options (the browser's Play checkbox follows)."""
        self._playback.set_playing(playing)
        with self._lock:
            if self._panel is not None:
                self._panel.set_playing(playing)

    def set_answer_handler(self, handler: Callable[[str], None] | None) -> None:
        """Route browser answers to `handler(word)`, on viser's thread; None hides the buttons.

        The handler gets the answer's word (`vocab.Answer.word`: "A", "B" or "equal"), the
        spelling of the TUI's answer messages and the session file.
        """
        with self._lock:
            self._handler = handler
            self._answered = False
            self._apply_buttons()

    def set_status(self, text: str) -> None:
        """One line of text under the question title in the browser."""
        with self._lock:
            self._status = text
            if self._panel is not None:
                self._panel.set_status(text)

    # -- state -> nodes --------------------------------------------------------------------
    def _on_client_connect(self, client: Any) -> None:
        # initial_camera covers new tabs; setting it per client also fixes a tab that
        # reconnects after the question (and thus nothing else) changed.
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = self._stage.camera_position
        client.camera.look_at = self._stage.camera_look_at
        client.camera.fov = self._stage.camera_fov

    def _apply(self) -> None:
        """Push the current mode, tracks and panel state to the nodes (lock held)."""
        server = self._server
        if server is None or self._panel is None:
            return
        shown = {"a": self._rest, "b": self._rest} if self._mode == "rest" else self._tracks
        single = self._mode == "single"
        duration = max((t.duration for t in self._tracks.values()), default=0.0)
        with server.atomic():
            self._writers = {}
            for key, side, _, _ in COPIES:
                track = shown.get(key)
                position = np.zeros(3) if single else side * self._stage.offset
                writer = show_track(
                    server.scene, self._copies[key], track, position, label=not single
                )
                if writer is not None and track is not None:
                    self._writers[key] = (writer, np.array(track.moving, dtype=int))
            self._panel.show(
                self._mode,
                title=self._title,
                weak=self._weak,
                features=self._features,
                focus=self._focus,
                probs=self._probs,
                duration=duration,
            )
            self._apply_buttons()
        if self._mode != "rest":
            fps = max(t.fps for t in self._tracks.values())
            self._playback.configure(duration=duration, rate=fps)
        server.flush()

    def _apply_buttons(self) -> None:
        if self._panel is not None:
            show = self._handler is not None and self._mode == "pair"
            self._panel.buttons(show=show, weak=self._weak, answered=self._answered)

    def _render(self, t: float) -> None:
        """One animation frame: pose the moving bodies of both copies at time t."""
        with self._lock:
            server = self._server
            if server is None or self._mode == "rest":
                return
            with server.atomic():
                for key, track in self._tracks.items():
                    writer, moving = self._writers[key]
                    k = track.frame(t)
                    writer.write(track.xpos[k, moving], track.xquat[k, moving])
                now = time.monotonic()
                due = now - self._last_slider >= _SLIDER_PERIOD or not self._playback.playing
                if due and self._panel is not None:
                    self._last_slider = now
                    self._panel.set_time(t)
        # No flush: leaving atomic() wakes viser's sender, which batches within 1/60 s.

    def _on_seek(self, t: float) -> None:
        if not math.isfinite(t):  # inbound.py drops these; a NaN clock would stop playback
            return
        self._playback.seek(t)

    def _on_answer(self, answer: Answer) -> None:
        with self._lock:
            handler = self._handler
            if handler is None or self._answered or self._mode != "pair":
                return
            if answer not in answers_of(self._weak):
                return
            self._answered = True
            self._apply_buttons()
        handler(answer.word)

    # -- for tests and the benchmarks --------------------------------------------------------
    def node(self, name: str) -> Any:
        """The scene handle called `name` (e.g. "/cand_a/link1"), or None."""
        return self._server.scene.get_handle_by_name(name) if self._server else None

    @property
    def body_nodes(self) -> dict[str, dict[int, Any]]:
        """Body id -> body frame handle, per copy ("a", "b")."""
        return {k: c.bodies for k, c in self._copies.items()}

    @property
    def gui(self) -> dict[str, Any]:
        """The viewer's own GUI handles: "A", "B", "equal", "play", "time", "speed", ..."""
        return {} if self._panel is None else self._panel.handles

    def render_frame(self, t: float) -> None:
        """Render time t now, on the calling thread (what the playback thread does)."""
        self._render(t)


def _build_panel(gui: Any, title: str, build: Callable[[Any], None]) -> None:
    with gui.add_folder(title):
        build(gui)


def _quiet_stop(server: Any) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()

"""The browser view of a question: options A and B side by side, played from MuJoCo poses.

`Viewer` is the one object the TUI, replay, the study and `easyq view` use (the facade in
docs/architecture.md). It owns a viser server, builds the scene graph of both copies once
per scene (nodes.py), and afterwards only swaps pose arrays and trace points: a new
question costs a few hundred small messages, never a rebuild. A daemon thread
(playback.py) plays both rollouts in sync; each frame assigns body-frame poses of the
bodies that move, inside `server.atomic()`.

Threads: the public methods may be called from any thread (they take one lock), also
before start() (the state is applied when the server starts). The answer handler is
called on viser's callback thread, outside the viewer's lock; the Textual app must hop
into its loop (`App.call_from_thread`). Buttons answer once per shown question: a click
disables them until the next show_pair or set_answer_handler. stop() is idempotent and
joins the playback thread; viser's own threads are daemons, so an unstopped viewer does
not keep the process alive.
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from easyq_tui.viewer import network
from easyq_tui.viewer.nodes import (
    CopyNodes,
    ModelVisuals,
    PoseWriter,
    build_copy,
    model_visuals,
    place_copy,
)
from easyq_tui.viewer.playback import Playback

if TYPE_CHECKING:  # the viewer needs only the arrays of these
    from easyq_tui.rollout import Rollout
    from easyq_tui.scenes.base import Scene

ANSWERS = ("A", "B", "equal")
TINT_A = (31, 119, 180)  # blue
TINT_B = (255, 127, 14)  # orange
LEGEND = "**A** (blue) is on the left, **B** (orange) on the right."
NEUTRAL_FOR = {TINT_A: (150, 150, 160), TINT_B: (120, 110, 100)}
"""Greys drawn instead of scene colours that would pass for an option's colour."""
_CLASH = 70  # max |RGB difference| at which a scene colour passes for an option's colour
_DARK = 80  # geoms of a tinted body darker than this (a car's cabin) get a darker tint
DEFAULT_FOV_DEG = 75.0  # viser's own default, what Fetch was framed with
SPEEDS = (0.25, 0.5, 1.0, 2.0)
# The time slider is moved from the playback thread; 10 Hz is smooth enough for a slider
# and keeps GUI messages out of the per-frame budget.
_SLIDER_PERIOD = 0.1
_POSE_EPS = 1e-7
_MAX_TRACE_POINTS = 300

HOST_WARNING = (
    "warning: the viewer listens on {host}: anyone on that network who has its URL (sent "
    "unencrypted, key included) can watch the questions and answer them"
)


def check_bindable(host: str) -> None:
    """Fail fast on an address this machine cannot listen on.

    viser retries port+1 a thousand times on any OSError and then waits forever, so an
    address that is not this machine's would hang start().

    Raises:
        EasyqError: the host does not resolve or cannot be bound.
    """
    import socket

    from easyq_tui.errors import EasyqError

    try:
        infos = socket.getaddrinfo(
            host or None, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )
    except OSError as exc:
        raise EasyqError(f"cannot listen on {host!r}: {exc.strerror or exc}") from exc
    error: OSError | None = None
    for family, kind, proto, _, address in infos:
        try:
            with socket.socket(family, kind, proto) as sock:
                sock.bind(address)
            return
        except OSError as exc:
            error = exc
    raise EasyqError(f"cannot listen on {host!r}: {getattr(error, 'strerror', None) or error}")


def host_warning(host: str) -> str | None:
    """The warning to print before listening on a non-loopback address, else None.

    Args:
        host: the address the server binds to ("127.0.0.1", "0.0.0.0", "::1", a name).
    """
    if host == "localhost":
        return None
    if host in ("", "0.0.0.0", "::"):
        return HOST_WARNING.format(host=f"{host or '0.0.0.0'} (every address of this machine)")
    try:
        if ipaddress.ip_address(host).is_loopback:
            return None
    except ValueError:
        pass
    return HOST_WARNING.format(host=host)


@dataclass(frozen=True)
class _Track:
    """One rollout prepared for playback in one copy.

    Attributes:
        fps: frames per second.
        xpos: (T, nbody, 3) world positions.
        xquat: (T, nbody, 4) world orientations, wxyz.
        moving: ids of drawn bodies whose pose changes during the rollout (updated per frame).
        still: ids of drawn bodies whose pose is constant (set once per question).
        traces: one (P, 3) polyline per traced body.
    """

    fps: float
    xpos: np.ndarray
    xquat: np.ndarray
    moving: tuple[int, ...]
    still: tuple[int, ...]
    traces: tuple[np.ndarray, ...]

    @property
    def duration(self) -> float:
        return (self.xpos.shape[0] - 1) / self.fps

    def frame(self, t: float) -> int:
        return min(int(t * self.fps + 1e-9), self.xpos.shape[0] - 1)


def _dedupe(points: np.ndarray) -> np.ndarray:
    """Drop repeated points (a resting body) and thin to at most _MAX_TRACE_POINTS.

    A Catmull-Rom spline through coincident points has zero-length segments.
    """
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-6
    points = points[keep]
    if len(points) > _MAX_TRACE_POINTS:
        idx = np.linspace(0, len(points) - 1, _MAX_TRACE_POINTS).round().astype(int)
        points = points[idx]
    return points


def _luminance(rgb: tuple[int, int, int]) -> float:
    return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]


def _clashes(rgb: tuple[int, int, int], tint: tuple[int, int, int]) -> bool:
    return max(abs(int(c) - int(t)) for c, t in zip(rgb, tint, strict=True)) <= _CLASH


def option_colors(
    visuals: ModelVisuals,
    tinted: tuple[int, ...],
    tint: tuple[int, int, int],
    fixed: dict[int, tuple[int, int, int]] | None = None,
) -> dict[int, tuple[int, int, int]]:
    """The colours one copy draws instead of the model's.

    The moving body of an option (`tinted` bodies) takes the option's tint (a darker shade
    for its dark details); any other geom whose colour would pass for A's or B's tint turns grey, so blue
    and orange always mean "option A" and "option B".

    Args:
        visuals: the model's drawable geoms.
        tinted: body ids drawn in the option's colour.
        tint: the option's RGB.
        fixed: geom id -> RGB the scene picked for its view (wins over the grey).

    Returns:
        geom id -> RGB, only for the geoms that change.
    """
    out: dict[int, tuple[int, int, int]] = {}
    for v in visuals.geoms:
        if v.body in tinted and v.kind != "plane":
            # Dark details (a car's cabin) take a darker shade, so the shape still reads.
            dark = _luminance(v.rgb) < _DARK
            out[v.geom] = tuple(int(0.6 * c) for c in tint) if dark else tint
            continue
        if fixed and v.geom in fixed:
            out[v.geom] = fixed[v.geom]
            continue
        for option, grey in NEUTRAL_FOR.items():
            if _clashes(v.rgb, option):
                out[v.geom] = grey
    return out


def question_focus(
    features_a: np.ndarray, features_b: np.ndarray, weights: np.ndarray | None = None
) -> int:
    """The feature a question is mostly about.

    With the robot's mean weights, the feature whose term |w_k (phi_A,k - phi_B,k)| of the
    reward difference is largest; without, the largest normalised |phi_A,k - phi_B,k|.

    Args:
        features_a: (d,) normalised features of A.
        features_b: (d,) normalised features of B.
        weights: (d,) posterior mean weights, or None.

    Returns:
        The feature index.
    """
    diff = np.asarray(features_a, dtype=float) - np.asarray(features_b, dtype=float)
    if weights is not None:
        term = np.abs(np.asarray(weights, dtype=float) * diff)
        if np.max(term) > 0.0:  # the prior's mean can be exactly 0
            return int(np.argmax(term))
    return int(np.argmax(np.abs(diff)))


def _number(x: float) -> str:
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.1e}"


def feature_panel(
    scene: Any,
    features: tuple[np.ndarray, np.ndarray] | None,
    focus: int | None,
) -> str:
    """Markdown: one line per feature with what it measures and its unit, A's and B's values.

    The raw values are shown when the scene can undo the normalisation (`raw_from_normalised`)
    and names each raw quantity with its unit (`feature_phrase(k)`, or `feature_units`);
    otherwise the normalised values, said to be so.

    Args:
        scene: the Scene (feature_names; optional feature_phrase, feature_units,
            raw_from_normalised).
        features: (d,) normalised features of A and of B, or None for names only.
        focus: index of the feature the question is mostly about, or None.
    """
    names = tuple(getattr(scene, "feature_names", ()))
    phrase = getattr(scene, "feature_phrase", None)
    units = getattr(scene, "feature_units", None)
    values = None
    raw = False
    if features is not None:
        a, b = (np.asarray(f, dtype=float) for f in features)
        to_raw = getattr(scene, "raw_from_normalised", None)
        if callable(to_raw) and (callable(phrase) or units is not None):
            a, b = np.asarray(to_raw(a), dtype=float), np.asarray(to_raw(b), dtype=float)
            raw = True
        values = (a, b)
    lines = []
    if focus is not None:
        lines.append(f"This question is mostly about **{names[focus]}** (▶).")
        lines.append("")
    for k, name in enumerate(names):
        what = ""
        if callable(phrase):
            what = str(phrase(k))
        elif units is not None and units[k]:
            what = f"in {units[k]}"
        head = f"▶ **{name}**" if k == focus else f"**{name}**"
        line = f"{head}: {what}" if what else head
        if values is not None:
            a, b = values
            line += f" · A {_number(a[k])} · B {_number(b[k])}"
        lines.append(f"- {line}")
    if values is not None and not raw:
        lines.append("")
        lines.append("Values are divided by each feature's spread over random trajectories.")
    return "\n".join(lines)


def chance_text(probs: dict[str, float] | None, weak: bool) -> str:
    """'Predicted answer: A 62 % · B 30 % · about equal 8 %' (the robot's current guess)."""
    if not probs:
        return ""
    parts = [f"A {100 * probs.get('A', 0.0):.0f} %", f"B {100 * probs.get('B', 0.0):.0f} %"]
    if weak or "equal" in probs:
        parts.append(f"about equal {100 * probs.get('equal', 0.0):.0f} %")
    return "The robot's guess of your answer: " + " · ".join(parts)


class Viewer:
    """Options A and B of the current question, side by side in the browser.

    Args:
        scene: the scene whose `model` is drawn (`trace_bodies`, `camera_position`,
            `camera_look_at`, `side_offset` are used too). Optional view attributes:
            `camera_fov` (degrees), `tint_bodies` (drawn blue in A, orange in B),
            `view_colors` (geom name -> RGB), `view_hidden_geoms`, `label_position`,
            `view_marks()` (easyq_tui.scenes.marks), `view_legend`, `view_note`, and for the
            panel `feature_names`, `feature_phrase(k)` / `feature_units`, `raw_from_normalised`.
        host: address to listen on; loopback by default (see host_warning).
        port: port to try; 0 picks a free one. viser moves to port+1 when it is busy, so
            read `port` / `url` after start().
    """

    def __init__(self, scene: Scene, *, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.scene = scene
        self.host = host
        self._requested_port = int(port)
        self._model: mujoco.MjModel = scene.model
        self._trace_ids = tuple(
            mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_BODY, name)
            for name in scene.trace_bodies
        )
        if any(b < 0 for b in self._trace_ids):
            missing = [n for n, b in zip(scene.trace_bodies, self._trace_ids, strict=True) if b < 0]
            raise ValueError(f"trace bodies not in the model: {missing}")
        self._visuals = model_visuals(
            self._model,
            extra_bodies=self._trace_ids,
            hidden=tuple(getattr(scene, "view_hidden_geoms", ())),
        )
        tinted = tuple(getattr(scene, "tint_bodies", ()))
        self._tint_ids = tuple(
            mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_BODY, name) for name in tinted
        )
        if any(b < 0 for b in self._tint_ids):
            raise ValueError(f"tint bodies not in the model: {tinted}")
        self._lock = threading.RLock()
        self._server: Any = None
        self._copies: dict[str, CopyNodes] = {}
        self._gui: dict[str, Any] = {}
        self._tracks: dict[str, _Track] = {}
        self._writers: dict[str, tuple[PoseWriter, np.ndarray]] = {}
        self._mode = "rest"  # "rest" (no question yet) | "pair" | "single"
        self._title = ""
        self._status = ""
        self._weak = False
        self._features: tuple[np.ndarray, np.ndarray] | None = None
        self._focus: int | None = None
        self._probs: dict[str, float] | None = None
        self._handler: Callable[[str], None] | None = None
        self._answered = False
        self._last_slider = 0.0
        self._playback = Playback(self._render, rate=30.0)
        self._policy = network.NetworkPolicy(host)
        self.url = ""
        self.port = 0
        self.last_switch_seconds: float | None = None
        """Wall time of the last show_pair / show_single: call to new poses and traces set."""
        self._rest = self._rest_track()

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> str:
        """Start the viser server, build the scene graph and the playback thread.

        Returns:
            The URL to open, with the port viser really bound and the viewer's key (the
            key is what lets a browser connect: show it only to the person answering).

        Raises:
            EasyqError: the host cannot be listened on (not an address of this machine).
        """
        with self._lock:
            if self._server is not None:
                return self.url
            check_bindable(self.host)
            # Origin and key checks at the handshake, and only page-like messages (network.py).
            server = network.open_server(self._policy, host=self.host, port=self._requested_port)
            self._server = server
            self.port = int(server.get_port())
            shown_host = self.host if self.host not in ("", "0.0.0.0", "::") else "127.0.0.1"
            if ":" in shown_host:
                shown_host = f"[{shown_host}]"
            self.url = f"http://{shown_host}:{self.port}/?{network.KEY_PARAM}={self._policy.key}"
            self._build_scene(server)
            self._build_gui(server)
            server.on_client_connect(self._on_client_connect)
            self._apply_mode()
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

    @property
    def server(self) -> Any:
        """The viser server (None before start), for commands that add their own GUI."""
        return self._server

    @property
    def playback(self) -> Playback:
        """The animation clock (play / pause / speed / seek)."""
        return self._playback

    # -- the facade ------------------------------------------------------------------------
    def show_pair(
        self,
        a: Rollout,
        b: Rollout,
        *,
        title: str,
        weak: bool,
        features: tuple[np.ndarray, np.ndarray] | None = None,
        weights: np.ndarray | None = None,
        probs: dict[str, float] | None = None,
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
            probs: predicted chance of each answer ("A", "B", "equal"), shown in the panel.
            focus: the feature to highlight, overriding the choice from features/weights.
        """
        t0 = time.perf_counter()
        tracks = {"a": self._track(a), "b": self._track(b)}
        if features is not None:
            features = tuple(np.asarray(f, dtype=float).reshape(-1) for f in features)
            d = len(getattr(self.scene, "feature_names", ()))
            if len(features) != 2 or any(f.shape != (d,) for f in features):
                raise ValueError(f"features must be two ({d},) arrays (A, B)")
            if focus is None:
                focus = question_focus(features[0], features[1], weights)
        if focus is not None and not 0 <= int(focus) < len(
            getattr(self.scene, "feature_names", ())
        ):
            raise ValueError(f"focus {focus} is not a feature index")
        with self._lock:
            self._tracks = tracks
            self._mode = "pair"
            self._title = title
            self._weak = bool(weak)
            self._features = features
            self._focus = None if focus is None else int(focus)
            self._probs = None if probs is None else {k: float(v) for k, v in probs.items()}
            self._answered = False
            self._apply_mode()
            self.last_switch_seconds = time.perf_counter() - t0

    def show_single(self, r: Rollout, *, title: str) -> None:
        """Show one trajectory in the middle (e.g. the best one); answer buttons hidden.

        Args:
            r: the poses to play.
            title: shown in the GUI, e.g. "Best under the learned reward".
        """
        t0 = time.perf_counter()
        track = self._track(r)
        with self._lock:
            self._tracks = {"a": track}
            self._mode = "single"
            self._title = title
            self._apply_mode()
            self.last_switch_seconds = time.perf_counter() - t0

    def replay(self) -> None:
        """Restart playback from t = 0 (and play)."""
        self._playback.restart()
        self.set_playing(True)

    def set_playing(self, playing: bool) -> None:
        """Play or pause both options (the browser's Play checkbox follows)."""
        self._playback.set_playing(playing)
        with self._lock:
            if "play" in self._gui:
                self._gui["play"].value = bool(playing)

    def set_answer_handler(self, handler: Callable[[str], None] | None) -> None:
        """Route browser answers to `handler("A" | "B" | "equal")`, on viser's thread.

        None hides the answer buttons.
        """
        with self._lock:
            self._handler = handler
            self._answered = False
            self._apply_buttons()

    def set_status(self, text: str) -> None:
        """One line of text under the question title in the browser."""
        with self._lock:
            self._status = text
            if "status" in self._gui:
                self._gui["status"].content = text

    # -- building --------------------------------------------------------------------------
    def _rest_track(self) -> _Track:
        data = mujoco.MjData(self._model)
        mujoco.mj_kinematics(self._model, data)
        xpos = np.array(data.xpos)[None]
        xquat = np.array(data.xquat)[None]
        return _Track(30.0, xpos, xquat, (), tuple(self._visuals.bodies), ())

    def _label_and_markers(self) -> tuple[np.ndarray, dict[int, float]]:
        """Where the A / B label floats (copy frame) and each traced body's marker radius.

        The label goes above the parts that can move (the robot, the cars, the beads), not
        above the middle of the static scenery, which may be a long road.
        """
        model = self._model
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        geoms = [v.geom for v in self._visuals.geoms if v.kind != "plane"]
        movable = [
            g
            for g in geoms
            if int(model.body_weldid[model.geom_bodyid[g]]) != 0
            or int(model.body_mocapid[model.geom_bodyid[g]]) >= 0
        ]
        chosen = movable or geoms
        if not chosen:
            return np.array([0.0, 0.0, 1.0]), {b: 0.02 for b in self._trace_ids}
        pts = np.array(data.geom_xpos)[chosen]
        rb = np.array(model.geom_rbound)[chosen]
        lo = (pts - rb[:, None]).min(axis=0)
        hi = (pts + rb[:, None]).max(axis=0)
        size = float(np.max(hi - lo)) or 1.0
        # ...but above everything (LDS rails stand higher than the beads on them).
        every = np.array(data.geom_xpos)[geoms] + np.array(model.geom_rbound)[geoms][:, None]
        top = max(float(hi[2]), float(every[:, 2].max()))
        label = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, top + 0.15 * size])
        fixed = getattr(self.scene, "label_position", None)
        if fixed is not None:  # the scene knows a spot that stays clear of the motion
            label = np.asarray(fixed, dtype=float)
        radii = {}
        for b in self._trace_ids:
            own = [model.geom_rbound[g] for g in geoms if model.geom_bodyid[g] == b]
            radii[b] = 0.25 * float(max(own)) if own else 0.02 * size
        return label, radii

    @property
    def camera_fov(self) -> float:
        """The scene's vertical field of view, radians (`camera_fov` in degrees, else 75)."""
        return float(np.deg2rad(getattr(self.scene, "camera_fov", None) or DEFAULT_FOV_DEG))

    def _trace_colors(
        self, tint: tuple[int, int, int], fixed: dict[int, tuple[int, int, int]]
    ) -> dict[int, tuple[int, int, int]]:
        """Trace colour per traced body: the option's tint for its own moving body; a body
        that is not the option's (Driver's other car) is traced in its own colour."""
        if not self._tint_ids:
            return {}
        out: dict[int, tuple[int, int, int]] = {}
        for b in self._trace_ids:
            if b in self._tint_ids:
                out[b] = tint
                continue
            own = [fixed.get(v.geom, v.rgb) for v in self._visuals.geoms if v.body == b]
            bright = max(own, key=_luminance) if own else (90, 90, 90)
            out[b] = (90, 90, 90) if any(_clashes(bright, t) for t in NEUTRAL_FOR) else bright
        return out

    def _build_scene(self, server: Any) -> None:
        server.scene.set_up_direction("+z")
        # The initial camera reaches every client from its first message on (it is part of
        # the persistent state), so a new tab never draws a frame from viser's default pose.
        server.initial_camera.position = tuple(map(float, self.scene.camera_position))
        server.initial_camera.look_at = tuple(map(float, self.scene.camera_look_at))
        server.initial_camera.fov = self.camera_fov
        offset = np.asarray(self.scene.side_offset, dtype=float)
        top, radii = self._label_and_markers()
        fixed = {}
        for name, rgb in dict(getattr(self.scene, "view_colors", {}) or {}).items():
            g = mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if g < 0:
                raise ValueError(f"view colour for a geom not in the model: {name!r}")
            fixed[g] = tuple(int(c) for c in rgb)
        marks_of = getattr(self.scene, "view_marks", None)
        marks = tuple(marks_of()) if callable(marks_of) else ()
        for key, sign, text, tint in (("a", -0.5, "A", TINT_A), ("b", 0.5, "B", TINT_B)):
            self._copies[key] = build_copy(
                server.scene,
                f"/cand_{key}",
                self._visuals,
                offset=sign * offset,
                label=text,
                label_position=top,
                tint=tint,
                trace_bodies=self._trace_ids,
                marker_radius=radii,
                trace_thickness=4.0,
                colors=option_colors(self._visuals, self._tint_ids, tint, fixed),
                trace_colors=self._trace_colors(tint, fixed),
                marks=marks,
            )
        # Plain lights instead of viser's HDRI environment map and shadows: on software
        # WebGL (no GPU, e.g. headless chromium) the map's prefiltering stalls the first
        # frame by ~20 s and shadow maps double every render pass.
        server.scene.configure_environment_map(None)
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        server.scene.add_light_hemisphere(
            "/fill", sky_color=(255, 255, 255), ground_color=(90, 90, 100), intensity=1.2
        )

    def _build_gui(self, server: Any) -> None:
        gui = server.gui
        # A fixed side panel keeps the 3D view (framed by the scene's camera) uncovered;
        # no share button: it would open a public tunnel to this machine.
        gui.configure_theme(control_width="small", show_share_button=False)
        gui.main_panel.dock_right()
        g = self._gui
        with gui.add_folder("Question"):
            g["title"] = gui.add_markdown("**Waiting for the first question...**")
            g["legend"] = gui.add_markdown(getattr(self.scene, "view_legend", None) or LEGEND)
            g["chance"] = gui.add_markdown("", visible=False)
            g["status"] = gui.add_markdown(self._status)
            g["A"] = gui.add_button("Prefer A", color="blue", visible=False)
            g["B"] = gui.add_button("Prefer B", color="orange", visible=False)
            g["equal"] = gui.add_button("About equal", color="gray", visible=False)
        for answer in ANSWERS:
            g[answer].on_click(lambda _event, answer=answer: self._on_answer(answer))
        with gui.add_folder("Playback"):
            g["play"] = gui.add_checkbox("Play", initial_value=self._playback.playing)
            g["time"] = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            g["speed"] = gui.add_dropdown(
                "Speed", [f"{s:g}x" for s in SPEEDS], initial_value=f"{self._playback.speed:g}x"
            )
            g["replay"] = gui.add_button("Replay from start")
        g["play"].on_update(
            lambda e: e.client is not None and self._playback.set_playing(e.target.value)
        )
        g["time"].on_update(lambda e: e.client is not None and self._on_seek(e.target.value))
        g["speed"].on_update(
            lambda e: e.client is not None and self._playback.set_speed(float(e.target.value[:-1]))
        )
        g["replay"].on_click(lambda _e: self.replay())
        with gui.add_folder("What the features measure"):
            note = getattr(self.scene, "view_note", None)
            if note:
                g["note"] = gui.add_markdown(note)
            g["features"] = gui.add_markdown(feature_panel(self.scene, None, None))
            g["features"].visible = bool(getattr(self.scene, "feature_names", ()))

    def _on_client_connect(self, client: Any) -> None:
        # initial_camera covers new tabs; setting it per client also fixes a tab that
        # reconnects after the question (and thus nothing else) changed.
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = tuple(map(float, self.scene.camera_position))
        client.camera.look_at = tuple(map(float, self.scene.camera_look_at))
        client.camera.fov = self.camera_fov

    # -- state -> nodes --------------------------------------------------------------------
    def _track(self, r: Rollout) -> _Track:
        xpos = np.asarray(r.xpos, dtype=np.float64)
        xquat = np.asarray(r.xquat, dtype=np.float64)
        nbody = self._model.nbody
        if xpos.ndim != 3 or xpos.shape[1:] != (nbody, 3) or xquat.shape != (*xpos.shape[:2], 4):
            raise ValueError(
                f"rollout poses {xpos.shape} / {xquat.shape} do not match the scene's "
                f"{nbody} bodies: expected (T, {nbody}, 3) / (T, {nbody}, 4)"
            )
        drawn = np.array(self._visuals.bodies, dtype=int)
        change = np.abs(xpos[:, drawn] - xpos[:1, drawn]).max(axis=(0, 2))
        change = np.maximum(change, np.abs(xquat[:, drawn] - xquat[:1, drawn]).max(axis=(0, 2)))
        moving = tuple(int(b) for b, c in zip(drawn, change, strict=True) if c > _POSE_EPS)
        still = tuple(int(b) for b, c in zip(drawn, change, strict=True) if c <= _POSE_EPS)
        traces = tuple(_dedupe(xpos[:, b]) for b in self._trace_ids)
        return _Track(float(r.fps), xpos, xquat, moving, still, traces)

    def _apply_mode(self) -> None:
        """Push the current mode, tracks and GUI state to the nodes (lock held)."""
        if self._server is None:
            return
        server = self._server
        offset = np.asarray(self.scene.side_offset, dtype=float)
        with server.atomic():
            if self._mode == "rest":
                shown = {"a": self._rest, "b": self._rest}
            else:
                shown = self._tracks
            for key, copy in self._copies.items():
                track = shown.get(key)
                copy.root.visible = track is not None
                # The labels are world nodes, not under root: hide them with their copy,
                # and hide A's "A" when it is shown alone (there is nothing to tell apart).
                for handle, _ in copy.texts:
                    handle.visible = track is not None
                copy.label.visible = track is not None and self._mode != "single"
                if track is None:
                    continue
                if self._mode == "single":
                    place_copy(copy, np.zeros(3))
                else:
                    place_copy(copy, (-0.5 if key == "a" else 0.5) * offset)
                for b in (*track.still, *track.moving):
                    copy.bodies[b].position = track.xpos[0, b]
                    copy.bodies[b].wxyz = track.xquat[0, b]
                moving = np.array(track.moving, dtype=int)
                writer = PoseWriter(server.scene, [copy.bodies[b] for b in track.moving])
                self._writers[key] = (writer, moving)
                for handle, points in zip(
                    copy.traces, track.traces or [None] * len(copy.traces), strict=True
                ):
                    if points is None or len(points) < 2:
                        handle.visible = False
                    else:
                        handle.points = points
                        handle.visible = True
            if self._gui:
                if self._mode == "rest":
                    self._gui["title"].content = "**Waiting for the first question...**"
                else:
                    self._gui["title"].content = f"**{self._title}**"
                self._gui["legend"].visible = self._mode == "pair"
                pair = self._mode == "pair"
                self._gui["chance"].content = chance_text(self._probs, self._weak) if pair else ""
                self._gui["chance"].visible = pair and bool(self._probs)
                self._gui["features"].content = feature_panel(
                    self.scene,
                    self._features if pair else None,
                    self._focus if pair else None,
                )
                duration = max((t.duration for t in self._tracks.values()), default=0.0)
                self._gui["time"].value = 0.0
                self._gui["time"].max = max(round(duration, 2), 0.01)
                self._apply_buttons()
        if self._mode != "rest":
            duration = max(t.duration for t in self._tracks.values())
            fps = max(t.fps for t in self._tracks.values())
            self._playback.configure(duration=duration, rate=fps)
        server.flush()

    def _apply_buttons(self) -> None:
        if not self._gui:
            return
        show = self._handler is not None and self._mode == "pair"
        for answer in ANSWERS:
            button = self._gui[answer]
            button.visible = show and (answer != "equal" or self._weak)
            button.disabled = self._answered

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
                if due and "time" in self._gui:
                    self._last_slider = now
                    self._gui["time"].value = round(t, 2)
        # No flush: leaving atomic() wakes viser's sender, which batches within 1/60 s.

    def _on_seek(self, t: float) -> None:
        if not math.isfinite(t):  # network.py drops these; a NaN clock would stop playback
            return
        self._playback.seek(t)

    def _on_answer(self, answer: str) -> None:
        with self._lock:
            handler = self._handler
            if handler is None or self._answered or self._mode != "pair":
                return
            if answer == "equal" and not self._weak:
                return
            self._answered = True
            self._apply_buttons()
        handler(answer)

    # -- for tests and the bench -------------------------------------------------------------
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
        return self._gui

    def render_frame(self, t: float) -> None:
        """Render time t now, on the calling thread (what the playback thread does)."""
        self._render(t)


STOP_TIMEOUT = 5.0
"""Seconds `Viewer.stop` waits for viser's server to shut down."""


def _quiet_stop(server: Any) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()

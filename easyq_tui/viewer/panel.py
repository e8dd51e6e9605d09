"""The viewer's side panel: the question, its answer buttons, playback, and what the features mean.

`QuestionPanel` builds viser's GUI once per server (three folders: "Question", "Playback",
"What the features measure") and afterwards only sets contents, visibility and values. The text
of the panel comes from pure functions (`feature_panel`, `chance_text`, `question_focus`).
Commands add their own folders below it through `Viewer.add_panel`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from easyq_tui.vocab import Answer, answers_of

LEGEND = "**A** (blue) is on the left, **B** (orange) on the right."
WAITING = "**Waiting for the first question...**"
SPEEDS = (0.25, 0.5, 1.0, 2.0)
BUTTONS = {
    Answer.A: ("Prefer A", "blue"),
    Answer.B: ("Prefer B", "orange"),
    Answer.EQUAL: ("About equal", "gray"),
}
"""Answer -> (button label, colour)."""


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


def answer_probs(probs: Mapping[Any, float] | None) -> dict[Answer, float] | None:
    """Predicted answer chances keyed by Answer; keys may be Answers or their words."""
    if probs is None:
        return None
    return {k if isinstance(k, Answer) else Answer.from_word(k): float(v) for k, v in probs.items()}


def chance_text(probs: Mapping[Any, float] | None, weak: bool) -> str:
    """'Predicted answer: A 62 % · B 30 % · about equal 8 %' (the robot's current guess).

    Args:
        probs: chance of each answer (keys: Answer or "A" / "B" / "equal"), or None.
        weak: whether About Equal is offered (then its chance is shown even if absent).
    """
    p = answer_probs(probs)
    if not p:
        return ""
    parts = [f"A {100 * p.get(Answer.A, 0.0):.0f} %", f"B {100 * p.get(Answer.B, 0.0):.0f} %"]
    if weak or Answer.EQUAL in p:
        parts.append(f"about equal {100 * p.get(Answer.EQUAL, 0.0):.0f} %")
    return "The robot's guess of your answer: " + " · ".join(parts)


class QuestionPanel:
    """The viewer's own GUI folders on one server; every callback runs on viser's threads.

    Args:
        gui: the server's `viser.GuiApi`.
        scene: read for `view_legend`, `view_note` and the feature panel.
        on_answer: a button was pressed.
        on_play: the Play checkbox was set by a browser.
        on_seek: the time slider was moved by a browser (seconds).
        on_speed: a speed was picked by a browser (1.0 = real time).
        on_replay: "Replay from start" was pressed.
        playing: the checkbox's first value.
        speed: the dropdown's first value, one of SPEEDS.
        status: the status line's first text.
    """

    def __init__(
        self,
        gui: Any,
        scene: Any,
        *,
        on_answer: Callable[[Answer], None],
        on_play: Callable[[bool], None],
        on_seek: Callable[[float], None],
        on_speed: Callable[[float], None],
        on_replay: Callable[[], None],
        playing: bool,
        speed: float,
        status: str,
    ) -> None:
        self.scene = scene
        # A fixed side panel keeps the 3D view (framed by the scene's camera) uncovered;
        # no share button: it would open a public tunnel to this machine.
        gui.configure_theme(control_width="small", show_share_button=False)
        gui.main_panel.dock_right()
        g: dict[str, Any] = {}
        self.handles = g
        """The panel's handles: "title", "legend", "chance", "status", "A", "B", "equal",
        "play", "time", "speed", "replay", "features" (and "note")."""
        with gui.add_folder("Question"):
            g["title"] = gui.add_markdown(WAITING)
            g["legend"] = gui.add_markdown(getattr(scene, "view_legend", None) or LEGEND)
            g["chance"] = gui.add_markdown("", visible=False)
            g["status"] = gui.add_markdown(status)
            for answer, (label, color) in BUTTONS.items():
                g[answer.word] = gui.add_button(label, color=color, visible=False)
        for answer in BUTTONS:
            g[answer.word].on_click(lambda _event, answer=answer: on_answer(answer))
        with gui.add_folder("Playback"):
            g["play"] = gui.add_checkbox("Play", initial_value=playing)
            g["time"] = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            g["speed"] = gui.add_dropdown(
                "Speed", [f"{s:g}x" for s in SPEEDS], initial_value=f"{speed:g}x"
            )
            g["replay"] = gui.add_button("Replay from start")
        # Only a browser's changes are reported: the viewer's own assignments come back too.
        g["play"].on_update(lambda e: e.client is not None and on_play(bool(e.target.value)))
        g["time"].on_update(lambda e: e.client is not None and on_seek(e.target.value))
        g["speed"].on_update(
            lambda e: e.client is not None and on_speed(float(e.target.value[:-1]))
        )
        g["replay"].on_click(lambda _e: on_replay())
        with gui.add_folder("What the features measure"):
            note = getattr(scene, "view_note", None)
            if note:
                g["note"] = gui.add_markdown(note)
            g["features"] = gui.add_markdown(feature_panel(scene, None, None))
            g["features"].visible = bool(getattr(scene, "feature_names", ()))

    def show(
        self,
        mode: str,
        *,
        title: str,
        weak: bool,
        features: tuple[np.ndarray, np.ndarray] | None,
        focus: int | None,
        probs: Mapping[Answer, float] | None,
        duration: float,
    ) -> None:
        """What is shown: "rest" (no question yet), "pair" (a question) or "single"."""
        g = self.handles
        pair = mode == "pair"
        g["title"].content = WAITING if mode == "rest" else f"**{title}**"
        g["legend"].visible = pair
        g["chance"].content = chance_text(probs, weak) if pair else ""
        g["chance"].visible = pair and bool(probs)
        g["features"].content = feature_panel(
            self.scene, features if pair else None, focus if pair else None
        )
        g["time"].value = 0.0
        g["time"].max = max(round(duration, 2), 0.01)

    def buttons(self, *, show: bool, weak: bool, answered: bool) -> None:
        """Show the answers a question offers (About Equal only when weak); disabled once answered."""
        offered = answers_of(weak)
        for answer in BUTTONS:
            button = self.handles[answer.word]
            button.visible = show and answer in offered
            button.disabled = answered

    def set_status(self, text: str) -> None:
        self.handles["status"].content = text

    def set_time(self, t: float) -> None:
        self.handles["time"].value = round(t, 2)

    def set_playing(self, playing: bool) -> None:
        self.handles["play"].value = bool(playing)
